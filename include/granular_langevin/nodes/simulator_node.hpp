// The simulator node: glue between ROS and three ROS-free parts. core::ReplicaSet streams the
// scene's K replicas (core::replica_seed), each engine on its own thread; core::Pacer says what
// simulated time is due (real_time_factor or the physics pace); core::PhysicsKnobs maps the
// knobs onto the scene. This class moves their output onto topics (replica 0 on the plain names,
// replica k under replica<k>/, /status merged over all), publishes /clock in simulated time,
// particle states and RViz markers (only while someone subscribes), records bags, and answers
// pause / resume / reset and the knobs.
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
#include "granular_langevin/SceneInfo.h"
#include "granular_langevin/WallKnobsConfig.h"
#include "granular_langevin/core/live/pacer.hpp"
#include "granular_langevin/core/live/replica_set.hpp"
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
  // The node's parameters, validated in the constructor (the pace is the pacer's).
  struct Params {
    std::size_t samples_per_message = 0;
    double status_period = 0.05;  // between status messages [wall s]
    double states_period = 0.1;   // between particle-state messages [wall s]
    int wait_subscribers = 0;     // wait for this many telemetry subscribers before streaming
    double wait_timeout = 30.0;   // [wall s]
    std::string summary_file;     // the final summary JSON goes here (optional)
    double linger = 0.2;          // stay up after the last sample, so that consumers drain [wall s]
    bool end_launch = false;      // the stream's end ends the roslaunch that started the node
    int replicas = 1;             // independent replicas streamed
    std::string bag;              // record every sample here (optional; replica k: OUT_r<k>.bag)
    bool overwrite = false;       // a bag may replace an existing file
  };
  // Where one replica's stream goes: its topics, its bag and the pipe that publishes its batches
  // (the ReplicaSet's threads hand their batches to the pipe; its thread builds the messages).
  struct Outlet {
    int index = 0;
    ros::Publisher com, horizontal, plate, scene_info, stream_end;
    std::string bag_path;                  // the current bag (none: empty)
    std::vector<std::string> bags_closed;  // bags of streams before resets, whole and closed
    std::unique_ptr<TelemetryBag> bag;     // before pipe: the pipe's thread writes into it
    std::atomic<bool> bag_failed{false};
    std::atomic<std::uint64_t> messages{0};  // telemetry batches published (pipe thread)
    std::unique_ptr<core::BatchPipe> pipe;   // after the bag and publishers: its thread stops first
    bool error_said = false;                 // its engine's thread stopped with an error, and the log said so
    bool recording() const { return bag && !bag_failed.load(); }  // a bag, and no write failed
  };
  // A new segment (a reset, new physics) warming up on its own thread while run() goes on
  // answering services and knobs: the old stream has ended, the new one starts when it is in.
  struct Segment {
    core::Scene scene;
    bool new_scene = false;           // new physics (false: a reset)
    std::atomic<bool> cancel{false};  // superseded or stopped: its warm-up ends early
    std::atomic<bool> ready{false};
    core::ReplicaSet::Streams streams;
    std::string error;  // why it could not be built (memory, ...)
    Clock::time_point started;
    std::thread thread;
  };
  // Segments: the clock goes on across them (stamps = the stream's time + the offset).
  struct Segments {
    std::atomic<double> clock_offset{0.0};  // [time]; read by the pipes' threads
    double last_clock = 0.0;                // the newest /clock published [time]
    std::uint32_t count = 1;                // segments streamed, this one included
    bool closed = false;                    // the current segment's end is published
    bool changed = false;                   // a reset or new physics asked for: an early end holds the node
    std::optional<std::pair<core::Scene, bool>> pending;  // a segment asked for: (scene, new physics)
    std::unique_ptr<Segment> warming;                     // the segment warming up, if any
  };
  // The node's own topics, services and knob servers.
  struct Interfaces {
    ros::Publisher status, plate_status, particles, markers, clock, tf_static;
    ros::ServiceServer pause, resume, reset;
    boost::recursive_mutex knobs_mutex;  // the servers' own
    std::unique_ptr<dynamic_reconfigure::Server<PlateKnobsConfig>> plate_knobs;
    std::unique_ptr<dynamic_reconfigure::Server<WallKnobsConfig>> wall_knobs;
    std::unique_ptr<dynamic_reconfigure::Server<FloorKnobsConfig>> floor_knobs;
  };
  // Wall times of the last periodic outputs.
  struct Ticks {
    Clock::time_point clock, status, states, console;
  };

  core::SampleStream& lead() const { return fleet_->stream(0); }  // replica 0 (only while stopped)
  void adopt(core::ReplicaSet::Streams streams);                  // a new fleet over the outlets
  void begin_segment();   // ends the stream, starts the pending segment's warm-up
  void finish_segment();  // the warm-up done: its streams in, the clock going on from where it was
  // A segment made by a knob or a reset that has ended (collapse): said once, and the node
  // stays up for the next change.
  void close_segment();
  void follow_gas();          // the physics pace from the lead's E_K now, said on the console
  double clock_time() const;  // the stamps' time [time]
  void advertise(Outlet& r);  // replica 0 on the plain names, replica k under replica<k>/
  // Its stream's SceneInfo, stamped on the clock; while the replicas' threads are stopped.
  SceneInfo scene_info(const Outlet& r) const;
  void publish_scene(Outlet& r);  // its SceneInfo, latched
  void open_bag(Outlet& r);       // the `bag` parameter (replica k: OUT_r<k>.bag); throws core::ConfigError
  // After a reset: closes the bag (whole and readable) and opens the next, OUT_reset<k>.bag,
  // for the new stream. A failure stops recording, not the run.
  void roll_bag(Outlet& r);
  TelemetryBag::Topics bag_topics() const;  // replica 0's names: every replica's bag reads as one run
  // Runs one write into the bag; a failure (disk full) stops recording, not the run.
  template <class Write>
  void record(Outlet& r, const Write& write);
  void start_pipe(Outlet& r);
  void stop_fleet();                                 // every replica's thread joined and its batches published
  std::string replica_label(const Outlet& r) const;  // "replica k: " when there are several
  void wait_for_subscribers();
  void publish_clock(bool force);  // clock_time(), never below the last tick
  void publish_status(bool force);
  // How r's current stream ended, latched and into its bag; `cut_off` as core::stream_end's.
  void publish_stream_end(Outlet& r, const std::string& cut_off);
  void publish_states();
  void say_errors();  // a replica whose thread an exception stopped, said once
  // The particles, the bottom and a scale note as RViz markers (frame granular_view).
  visualization_msgs::MarkerArray marker_array(const core::ParticleStates& p, const ros::Time& stamp);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  std::string summary_json() const;
  bool pause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool resume(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool reset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  // dynamic_reconfigure: one set of knobs per kind of scene (no plate terms at a wall).
  void serve_knobs();
  template <class Config>
  void on_knobs(Config& config, uint32_t level);
  template <class Config>
  void fill_knobs(Config& config) const;  // the values in force
  double wall_since(Clock::time_point t0) const;

  ros::NodeHandle nh_, pnh_;
  core::Scene scene_;  // replica 0's; replica k runs it with core::replica_seed(seed, k)
  Params params_;
  core::Pacer pacer_;
  Interfaces io_;
  diagnostic_updater::Updater updater_;
  Ticks last_;
  long long events_start_ = 0;  // engine events before streaming (the warm-up's)
  std::atomic<bool> paused_{false};
  double view_height_ = 0.0;  // the markers' height unit H = k T / (m g), set at the first frame [length]
  Segments segments_;
  std::vector<std::unique_ptr<Outlet>> outlets_;  // one per replica
  std::unique_ptr<core::ReplicaSet> fleet_;       // last member: its threads, which feed the outlets, stop first
};

}  // namespace granular_langevin::ros_wrappers
