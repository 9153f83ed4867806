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
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <visualization_msgs/MarkerArray.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "granular_langevin/FloorKnobsConfig.h"
#include "granular_langevin/PlateKnobsConfig.h"
#include "granular_langevin/WallKnobsConfig.h"
#include "granular_langevin/core/measure/sample_stream.hpp"
#include "granular_langevin/core/platform/batch_pipe.hpp"
#include "granular_langevin/core/platform/thread_usage.hpp"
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
  using Streams = std::vector<std::unique_ptr<core::SampleStream>>;
  // Replica k's stream of `scene` from its warm-up, built for all k at once on the usable
  // cores; `stop` turning true ends the warm-ups (the streams are then done, with no samples).
  Streams make_streams(const core::Scene& scene, const std::atomic<bool>* stop) const;
  void adopt_streams(Streams streams);  // into the replicas, their counts snapshot
  // A new segment (a reset, new physics) warming up on its own thread while run() goes on
  // answering services and knobs: the old stream has ended, the new one starts when it is in.
  struct Segment {
    core::Scene scene;
    bool new_scene = false;           // new physics (false: a reset)
    std::atomic<bool> cancel{false};  // superseded or stopped: its warm-up ends early
    std::atomic<bool> ready{false};
    Streams streams;
    std::string error;  // why it could not be built (memory, ...)
    Clock::time_point started;
    std::thread thread;
  };
  void begin_segment();   // ends the stream, starts the pending segment's warm-up
  void finish_segment();  // the warm-up done: its streams in, the clock going on from where it was
  // A segment made by a knob or a reset that has ended (collapse): said once, and the node
  // stays up for the next change.
  void close_segment();
  // real_time_factor_ from the physics pace: wall seconds per c/g of the gas now.
  void pace_by_physics();
  double clock_time() const { return lead().time() + clock_offset_; }  // the stamps' time [time]
  void advertise(Replica& r);      // replica 0 on the plain names, replica k under replica<k>/
  void publish_scene(Replica& r);  // its SceneInfo, latched
  void open_bag(Replica& r);       // the `bag` parameter (replica k: OUT_r<k>.bag); throws core::ConfigError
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
  void drive(Replica& r);     // replica k >= 1's thread: step until done, stopped or asked to stop
  void snapshot(Replica& r);  // its counts into its atomics, from the thread that drives it
  void start_workers();
  void stop_workers();  // asks, then joins
  bool all_done() const;
  long long total_events() const;                     // every replica's engine events so far
  std::uint64_t total_samples() const;                // every replica's samples made so far
  std::string replica_label(const Replica& r) const;  // "replica k: " when there are several
  void wait_for_subscribers();
  void publish_batch(Replica& r);
  void publish_clock(bool force);  // clock_time(), never below the last tick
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
  double real_time_factor_;      // simulated time per wall second; 0 = as fast as possible
  double seconds_per_cg_ = 0.0;  // the physics pace [wall s per c/g]; 0: real_time_factor_ as given
  std::size_t samples_per_message_;
  double status_period_;      // wall seconds between status messages
  double clock_period_;       // wall seconds between /clock ticks
  double states_period_;      // wall seconds between particle-state messages
  int wait_subscribers_;      // wait for this many telemetry subscribers before streaming
  double wait_timeout_;       // [wall s]
  std::string summary_file_;  // write the final summary JSON here (optional)
  double linger_;             // wall seconds to stay up after the last sample (consumers drain)
  bool end_launch_ = false;   // the stream's end ends the roslaunch that started the node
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
  double pace_sim_ = 0.0;               // pacing's origin: simulated time [time] ...
  Clock::time_point pace_wall_;         // ... at this wall time

  std::atomic<bool> paused_{false};
  // Pacing for the replicas' threads: the simulated time due now, and whether there is one.
  std::atomic<double> due_{0.0};
  std::atomic<bool> paced_{false};
  std::atomic<bool> workers_stop_{false};
  Clock::time_point wall_start_, last_clock_wall_, last_status_, last_states_, last_console_;
  double sim_start_ = 0.0;         // simulated time when streaming (re)started [time]
  long long events_start_ = 0;     // engine events before streaming (the warm-up's)
  core::ThreadUsage usage_start_;  // the engine thread's CPU and switches when streaming began
  double paused_wall_ = 0.0;       // wall seconds spent paused (excluded from pacing)
  // Segments: the clock goes on across them (stamps = the stream's time + the offset).
  std::atomic<double> clock_offset_{0.0};  // [time]; read by the pipes' threads
  double last_clock_ = 0.0;                // the newest /clock published [time]
  std::uint32_t segment_ = 1;              // segments streamed, this one included
  bool segment_closed_ = false;            // the current segment's end is published
  bool changed_ = false;                   // a reset or new physics asked for: an early end holds the node
  std::optional<std::pair<core::Scene, bool>> pending_;  // a segment asked for: (scene, new physics)
  std::unique_ptr<Segment> warming_;                     // the segment warming up, if any
  std::vector<std::unique_ptr<Replica>> replicas_;       // last member: their threads stop first
};

}  // namespace granular_langevin::ros_wrappers
