// Sample stream <-> ROS messages, and the topic names, shared by the simulator node, the rosbag
// writer of `simulate --bag` and the analyzer: one conversion, so live, recorded and replayed
// data are the same bytes.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include "granular_langevin/ComTelemetry.h"
#include "granular_langevin/HorizontalTelemetry.h"
#include "granular_langevin/PlateTelemetry.h"
#include "granular_langevin/SceneInfo.h"
#include "granular_langevin/StreamEnd.h"
#include "granular_langevin/analysis/record_analysis.hpp"
#include "granular_langevin/core/measure/sample_stream.hpp"

namespace granular_langevin::ros_wrappers {

// Relative names: they resolve in the simulator's namespace ("/telemetry/com" at the root).
inline constexpr const char* kSceneTopic = "scene";  // latched
inline constexpr const char* kComTopic = "telemetry/com";
inline constexpr const char* kHorizontalTopic = "telemetry/horizontal";  // 2D scenes only
inline constexpr const char* kPlateTopic = "telemetry/plate";            // plate scenes only
inline constexpr const char* kStatusTopic = "status";
inline constexpr const char* kPlateStatusTopic = "plate_status";     // plate scenes only
inline constexpr const char* kChecksumTopic = "telemetry/checksum";  // in bags only
inline constexpr const char* kStreamEndTopic = "stream_end";         // latched
inline constexpr const char* kParticlesTopic = "particles";
inline constexpr const char* kMarkersTopic = "markers";
// Replica k >= 1 of a run with several: its scene, telemetry and stream end under replica<k>/
// (replica0 is the plain names; no topic is a prefix of another).
inline constexpr const char* kReplicaPrefix = "replica";
inline constexpr long long kMaxReplicas = 256;  // replicas one simulator or analyzer runs

// Samples per telemetry message, for the node and `simulate --bag` alike: large, because each
// message costs the engine a few wake-ups on its CPU (the pipe, roscpp's poll thread and the
// subscribers' receive threads; docs/performance.md has the figures). The node still sends a
// partial batch after 50 wall ms, so slow or paced runs keep their latency.
inline constexpr std::size_t kDefaultSamplesPerMessage = 65536;

// One batch of samples as the messages of its scene's channels (stamps: simulated time of the
// last sample). `first` is the stream index of samples[0].
struct TelemetryBatch {
  ComTelemetry com;
  std::optional<HorizontalTelemetry> horizontal;
  std::optional<PlateTelemetry> plate;
};
TelemetryBatch to_messages(const std::vector<core::Sample>& samples, std::uint64_t first, double interval,
                           core::SampleChannels channels);

// ROS time stamps hold up to 2^32 s: a stream (bag or topics) of a scene that runs past it is
// refused (core::SceneError naming warmup + duration) before any engine is built.
inline constexpr double kMaxRosTime = 4294967295.0;  // [time]
void require_ros_time(const core::Scene& scene);

SceneInfo scene_message(const core::Scene& scene, double sample_interval);
// The scene back from its message (validated like a scene file); throws core::SceneError.
core::Scene scene_from_message(const SceneInfo& msg);

// How a stream ended, both ways (stamp: the time the engine reached).
StreamEnd stream_end_message(const core::StreamEnd& end);
core::StreamEnd stream_end_from_message(const StreamEnd& msg);

// Telemetry messages into a record (the analyzer node and analyze_bag share these). A bad
// batch throws std::invalid_argument naming the field: NaN or Inf, mismatched lengths, and,
// once the record has its scene, indices, times and values no sample of that scene can have
// (a COM below the bottom + d/2, E_K below m V_z^2 / 2, a plate phase off omega t).
void feed(analysis::SampleRecord& record, const ComTelemetry& msg);
void feed(analysis::SampleRecord& record, const PlateTelemetry& msg);
void feed(analysis::SampleRecord& record, const HorizontalTelemetry& msg);

}  // namespace granular_langevin::ros_wrappers
