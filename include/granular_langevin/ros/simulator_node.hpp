// The simulator node: streams a scene's sample stream as ROS messages, with /clock in
// simulated time, pacing (real_time_factor), status and diagnostics, particle states and RViz
// markers (only while someone subscribes), and pause / resume / reset services. With
// `replicas` K > 1 it streams K independent replicas of the scene (core::replica_seed), each
// engine on its own thread: replica 0 on the plain topics, replica k under replica<k>/, and
// /status merged over all. The physics is the core library's; this class only moves its output
// onto topics.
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
#include <thread>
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
  // Reads and validates every parameter; throws core::ConfigError (a bad scene: core::SceneError) naming the bad one.
  SimulatorNode(ros::NodeHandle nh, ros::NodeHandle private_nh);
  // Streams until the scene's end, Ctrl-C or a stop of the engine; returns the exit status.
  int run();
  ~SimulatorNode();  // the replicas' threads stopped and joined

 private:
  using Clock = std::chrono::steady_clock;
  // One replica's stream and all that carries it: its topics, its bag, the pipe that publishes
  // its batches and, for k >= 1, the thread that drives its engine. What the node's thread
  // reads while that thread runs is in atomics.
  struct Replica {
    int index = 0;
    core::Scene scene;  // the node's scene with this replica's seed
    std::unique_ptr<core::SampleStream> stream;
    ros::Publisher com, horizontal, plate, scene_info, stream_end;
    std::string bag_path;                  // the current bag (none: empty)
    std::vector<std::string> bags_closed;  // bags of streams before resets, whole and closed
    std::unique_ptr<TelemetryBag> bag;     // before pipe: the pipe's thread writes into it
    std::atomic<bool> bag_failed{false};
    std::atomic<std::uint64_t> messages{0};  // telemetry batches published (pipe thread)
    std::vector<core::Sample> batch;
    std::uint64_t batch_first = 0;
    core::Sample last_sample;
    std::size_t loop_chunk = 1;  // samples per loop, from the last loop's rate
    Clock::time_point last_telemetry;
    // k >= 1: copied by snapshot() for the node's thread (replica 0 is read directly).
    std::atomic<std::uint64_t> samples{0};  // made so far (the stream's next index)
    std::atomic<long long> events{0};
    std::atomic<bool> done{false}, collapsed{false};
    std::atomic<double> energy_residual{0.0};
    std::unique_ptr<core::BatchPipe> pipe;  // after the bag and publishers: its thread stops first
    std::thread worker;                     // k >= 1: drives the engine
    bool recording() const { return bag && !bag_failed.load(); }  // a bag, and no write failed
  };
  core::SampleStream& lead() const { return *replicas_.front()->stream; }  // replica 0: /clock, states
  // Replica k's stream of `scene` from its warm-up, built for all k at once on the usable cores.
  void build_streams(const core::Scene& scene);
  void advertise(Replica& r);  // replica 0 on the plain names, replica k under replica<k>/
  void publish_scene(Replica& r);  // its SceneInfo, latched
  void open_bag(Replica& r);  // the `bag` parameter (replica k: OUT_r<k>.bag); throws core::ConfigError
  // After a reset: closes the bag (whole and readable) and opens the next, OUT_reset<k>.bag,
  // for the new stream. A failure stops recording, not the run.
  void roll_bag(Replica& r);
  TelemetryBag::Topics bag_topics() const;  // replica 0's names: every replica's bag reads as one run
  // Runs one write into the bag; a failure (disk full) stops recording, not the run.
  template <class Write>
  void record(Replica& r, const Write& write);
  void start_pipe(Replica& r);
  // One loop's worth of samples of r (paced: those due by `due`), the batch out when full or
  // late; true when a paced stream has caught up with `due`.
  bool step(Replica& r, double due, bool paced);
  void drive(Replica& r);  // replica k >= 1's thread: step until done, stopped or asked to stop
  void snapshot(Replica& r);  // its counts into its atomics, from the thread that drives it
  void start_workers();
  void stop_workers();     // asks, then joins
  bool all_done() const;
  long long total_events() const;       // every replica's engine events so far
  std::uint64_t total_samples() const;  // every replica's samples made so far
  std::string replica_label(const Replica& r) const;  // "replica k: " when there are several
  void wait_for_subscribers();
  void publish_batch(Replica& r);
  void publish_clock(double t, bool force);
  void publish_status(bool force);
  // How r's current stream ended, latched and into its bag; `cut_off` as core::stream_end's.
  void publish_stream_end(Replica& r, const std::string& cut_off);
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
  core::Scene scene_;  // replica 0's; replica k runs it with core::replica_seed(seed, k)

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
  int replica_count_ = 1;     // independent replicas streamed
  std::string bag_param_;     // record every sample here (optional; replica k: OUT_r<k>.bag)
  bool overwrite_ = false;    // a bag may replace an existing file
  double view_height_ = 0.0;  // the markers' height unit H = k T / (m g), set at the first frame [length]

  ros::Publisher status_pub_, plate_status_pub_;
  ros::Publisher particles_pub_, markers_pub_, clock_pub_, tf_static_pub_;
  ros::ServiceServer pause_srv_, resume_srv_, reset_srv_;
  diagnostic_updater::Updater updater_;
  std::unique_ptr<dynamic_reconfigure::Server<PlateKnobsConfig>> plate_knobs_;
  std::unique_ptr<dynamic_reconfigure::Server<WallKnobsConfig>> wall_knobs_;
  std::unique_ptr<dynamic_reconfigure::Server<FloorKnobsConfig>> floor_knobs_;
  boost::recursive_mutex knobs_mutex_;  // the servers' own
  double pace_sim_ = 0.0;           // pacing's origin: simulated time [time] ...
  Clock::time_point pace_wall_;     // ... at this wall time

  std::atomic<bool> paused_{false};
  // Pacing for the replicas' threads: the simulated time due now, and whether there is one.
  std::atomic<double> due_{0.0};
  std::atomic<bool> paced_{false};
  std::atomic<bool> workers_stop_{false};
  Clock::time_point wall_start_, last_clock_, last_status_, last_states_, last_console_;
  double sim_start_ = 0.0;       // simulated time when streaming (re)started [time]
  long long events_start_ = 0;   // engine events before streaming (the warm-up's)
  core::ThreadUsage usage_start_;  // the engine thread's CPU and switches when streaming began
  double paused_wall_ = 0.0;     // wall seconds spent paused (excluded from pacing)
  std::vector<std::unique_ptr<Replica>> replicas_;  // last member: their threads stop first
};

}  // namespace granular_langevin::ros_wrappers
