// Bags in and out. `simulate SCENE --bag OUT.bag`: the scene's sample stream written straight
// into a bag through the rosbag C++ API, with no master and no loss, as the same messages and
// topics the simulator node publishes (message time = simulated time). `analyze_bag`: a bag's
// scene and telemetry read back into a record, fed exactly as the analyzer node feeds it.
#pragma once

#include <atomic>
#include <string>

#include <nlohmann/json.hpp>

#include "granular_langevin/analysis/record_analysis.hpp"
#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::ros_wrappers {

// Streams the whole scene (or until `stop` turns true: the bag is closed and stays readable).
// Returns the stream summary plus "bag" and "messages"; `early_stop`, if given, gets
// core::early_stop_note of the stream (empty unless the engine stopped before the end).
// Throws std::invalid_argument naming the path if no bag can be written there.
nlohmann::json write_bag(const core::Scene& scene, const std::string& path,
                         std::size_t samples_per_message, const std::atomic<bool>& stop,
                         std::string* early_stop = nullptr);

// Throws std::runtime_error with a clear message: unreadable bag, no scene, no telemetry, a
// wrong message type on a telemetry topic, or a non-finite sample.
analysis::SampleRecord read_bag(const std::string& path);
// Several bags of one scene merged as replicas (analysis::analyze_replicas over a visitor), one
// record in memory at a time (plus one periodogram per bag): each bag is read twice, once for
// the common length and once for its analysis; a single bag is analysed as it is.
analysis::RecordAnalysis analyze_bags(const std::vector<std::string>& paths,
                                      const analysis::AnalysisOptions& options);

}  // namespace granular_langevin::ros_wrappers
