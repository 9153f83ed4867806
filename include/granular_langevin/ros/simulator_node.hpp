// The simulator node: streams a scene's sample stream as ROS messages, with /clock in
// simulated time, pacing (real_time_factor), status and diagnostics, particle states and RViz
// markers (only while someone subscribes), and pause / resume / reset services. The physics is
// the core library's; this class only moves its output onto topics.
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <visualization_msgs/MarkerArray.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "granular_langevin/FloorKnobsConfig.h"
#include "granular_langevin/PlateKnobsConfig.h"
#include "granular_langevin/WallKnobsConfig.h"
#include "granular_langevin/core/batch_pipe.hpp"
#include "granular_langevin/core/sample_stream.hpp"
#include "granular_langevin/core/thread_usage.hpp"
#include "granular_langevin/ros/bag_io.hpp"

namespace granular_langevin::ros_wrappers {

class SimulatorNode {
 public:
  // Reads and validates every parameter; throws core::SceneError naming the bad one.
  SimulatorNode(ros::NodeHandle nh, ros::NodeHandle private_nh);
  // Streams until the scene's end, Ctrl-C or a stop of the engine; returns the exit status.
  int run();

 private:
  using Clock = std::chrono::steady_clock;
  void open_bag(const SceneInfo& scene);  // the `bag` parameter; throws core::SceneError
  // After a reset: closes the bag (whole and readable) and opens the next, OUT_reset<k>.bag,
  // for the new stream. A failure stops recording, not the run.
  void roll_bag();
  TelemetryBag::Topics bag_topics() const;
  // Runs one write into the bag; a failure (disk full) stops recording, not the run.
  template <class Write>
  void record(const Write& write);
  bool recording() const { return bag_ && !bag_failed_.load(); }  // a bag, and no write failed
  void wait_for_subscribers();
  void publish_batch();
  void publish_clock(double t, bool force);
  void publish_status(bool force);
  // How the current stream ended, latched and into its bag; `cut_off` as core::stream_end's.
  void publish_stream_end(const std::string& cut_off);
  void publish_states();
  // The particles, the bottom and a scale note as RViz markers (frame granular_view).
  visualization_msgs::MarkerArray marker_array(const core::ParticleStates& p, const ros::Time& stamp) const;
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  std::string summary_json() const;
  bool pause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool resume(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool reset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  // A new stream of `scene` from its warm-up (reset, or a physics knob): the old stream's
  // samples leave first, a `new_scene` is published on /scene, and a recording rolls to the
  // next bag.
  void start_stream(const core::Scene& scene, bool new_scene);
  void pace_from_here();  // pacing counts from the engine's time now and the wall clock now
  // dynamic_reconfigure: one set of knobs per kind of scene (no plate terms at a wall).
  void serve_knobs();
  template <class Config>
  void on_knobs(Config& config, uint32_t level);
  template <class Config>
  void fill_knobs(Config& config) const;  // the values in force
  // The scene with the knobs' physics; throws core::SceneError naming a bad value.
  core::Scene scene_with(const PlateKnobsConfig& c) const;
  core::Scene scene_with(const WallKnobsConfig& c) const;
  core::Scene scene_with(const FloorKnobsConfig& c) const;
  double wall_since(Clock::time_point t0) const;

  ros::NodeHandle nh_, pnh_;
  core::Scene scene_;
  std::unique_ptr<core::SampleStream> stream_;

  // Node parameters (validated in the constructor).
  double real_time_factor_;   // simulated seconds per wall second; 0 = as fast as possible
  std::size_t samples_per_message_;
  double status_period_;      // wall seconds between status messages
  double clock_period_;       // wall seconds between /clock ticks
  double states_period_;      // wall seconds between particle-state messages
  int wait_subscribers_;      // wait for this many telemetry subscribers before streaming
  double wait_timeout_;       // [wall s]
  std::string summary_file_;  // write the final summary JSON here (optional)
  double linger_;             // wall seconds to stay up after the last sample (consumers drain)
  std::string bag_path_;      // record every sample and status here (optional); the current bag
  bool overwrite_ = false;    // a bag may replace an existing file
  double view_height_ = 0.0;  // the markers' height unit H = k T / (m g), set at the first frame [length]
  std::vector<std::string> bags_closed_;  // bags of streams before resets, whole and closed

  ros::Publisher com_pub_, horizontal_pub_, plate_pub_, status_pub_, plate_status_pub_;
  ros::Publisher particles_pub_, markers_pub_, clock_pub_, scene_pub_, tf_static_pub_, stream_end_pub_;
  ros::ServiceServer pause_srv_, resume_srv_, reset_srv_;
  diagnostic_updater::Updater updater_;
  std::unique_ptr<dynamic_reconfigure::Server<PlateKnobsConfig>> plate_knobs_;
  std::unique_ptr<dynamic_reconfigure::Server<WallKnobsConfig>> wall_knobs_;
  std::unique_ptr<dynamic_reconfigure::Server<FloorKnobsConfig>> floor_knobs_;
  boost::recursive_mutex knobs_mutex_;  // the servers' own
  double pace_sim_ = 0.0;           // pacing's origin: simulated time [time] ...
  Clock::time_point pace_wall_;     // ... at this wall time

  std::vector<core::Sample> batch_;
  std::size_t loop_chunk_ = 1;   // samples per loop, from the last loop's rate
  std::uint64_t batch_first_ = 0;
  core::Sample last_sample_;
  bool paused_ = false;
  Clock::time_point wall_start_, last_clock_, last_status_, last_states_, last_telemetry_, last_console_;
  double sim_start_ = 0.0;       // simulated time when streaming (re)started [time]
  long long events_start_ = 0;   // engine events before streaming (the warm-up's)
  core::ThreadUsage usage_start_;  // the engine thread's CPU and switches when streaming began
  double paused_wall_ = 0.0;     // wall seconds spent paused (excluded from pacing)
  std::atomic<std::uint64_t> messages_{0};  // telemetry batches published (pipe thread)
  std::unique_ptr<TelemetryBag> bag_;        // before pipe_: the pipe's thread writes into it
  std::atomic<bool> bag_failed_{false};
  std::unique_ptr<core::BatchPipe> pipe_;    // last member: its thread stops before the rest goes
};

}  // namespace granular_langevin::ros_wrappers
