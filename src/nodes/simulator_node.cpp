#include "granular_langevin/nodes/simulator_node.hpp"

#include <rosgraph_msgs/Clock.h>
#include <tf2_msgs/TFMessage.h>
#include <visualization_msgs/MarkerArray.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <sstream>
#include <thread>
#include <type_traits>

#include "granular_langevin/ParticleStates1D.h"
#include "granular_langevin/ParticleStates2D.h"
#include "granular_langevin/ParticleStates3D.h"
#include "granular_langevin/PlateStatus.h"
#include "granular_langevin/SimStatus.h"
#include "granular_langevin/core/live/knobs.hpp"
#include "granular_langevin/core/measure/replicas.hpp"
#include "granular_langevin/core/platform/output_file.hpp"
#include "granular_langevin/core/platform/stop_signal.hpp"
#include "granular_langevin/core/platform/thread_usage.hpp"
#include "granular_langevin/nodes/graceful_stop.hpp"
#include "granular_langevin/ros/scene_params.hpp"
#include "granular_langevin/ros/telemetry.hpp"

namespace granular_langevin::ros_wrappers {

namespace {
constexpr double kTelemetryLatency = 0.05;                  // a partial batch goes out after 50 wall ms
constexpr std::size_t kSamplesInFlight = 4000000;           // publisher queue depth in samples
constexpr auto kIdleSleep = std::chrono::milliseconds(10);  // the node thread's loop while nothing streams
constexpr double kConsoleSeconds = 5.0;                     // between the simulator's progress lines [wall s]
constexpr const char* kViewFrame = "granular_view";         // the markers' frame (scaled, see marker_array)
constexpr double kMarkerSize = 0.03;                        // the least marker size [units of the scale height H]
const std::set<std::string> kNodeKeys = {"real_time_factor",
                                         "seconds_per_c_over_g",
                                         "samples_per_message",
                                         "status_rate",
                                         "states_rate",
                                         "wait_for_subscribers",
                                         "wait_timeout",
                                         "summary_file",
                                         "diagnostic_period",
                                         "linger",
                                         "bag",
                                         "record",
                                         "overwrite",
                                         "knobs",
                                         "replicas",
                                         "end_launch"};
constexpr double kMaxRealTimeFactor = core::Pacer::kMaxRealTimeFactor;
constexpr double kMaxSecondsPerCg = core::Pacer::kMaxSecondsPerCg;
constexpr double kEndLaunchWait = 15.0;  // [wall s] for roslaunch's stop after end_parent_launch
constexpr const char* kOverwriteOption = "~overwrite = true; launch arg overwrite:=true";
// A recording with no path named: a new file in the working directory ($ROS_HOME under
// roslaunch), named by the wall time, so that no earlier recording is in the way.
std::string default_bag_path() {
  const std::time_t now = std::time(nullptr);
  char name[64];
  std::strftime(name, sizeof name, "granular_langevin_%Y%m%d_%H%M%S.bag", std::localtime(&now));
  return name;
}
}  // namespace

SimulatorNode::SimulatorNode(ros::NodeHandle nh, ros::NodeHandle private_nh)
    : nh_(nh), pnh_(private_nh), scene_(load_scene_from_params(private_nh, kNodeKeys)), updater_(nh, private_nh) {
  // A stop request ends the stream: run() then publishes what was made, writes the summary and
  // lingers before roscpp shuts down. First, before any topic has a connection.
  stop_gracefully();
  const bool rtf_given = pnh_.hasParam("real_time_factor");
  pacer_.set_real_time_factor(number_param(pnh_, "real_time_factor", 0.0, 0.0, kMaxRealTimeFactor));
  const double seconds_per_cg = number_param(pnh_, "seconds_per_c_over_g", 0.0, 0.0, kMaxSecondsPerCg);
  if (rtf_given && seconds_per_cg > 0.0)
    throw core::ConfigError(pnh_.getNamespace() + "/real_time_factor and " + pnh_.getNamespace() +
                            "/seconds_per_c_over_g: give one pace, not both (launch: real_time_factor:=X alone)");
  if (seconds_per_cg > 0.0) pacer_.set_physics_pace(seconds_per_cg);
  Params& p = params_;
  p.samples_per_message = static_cast<std::size_t>(
      integer_param(pnh_, "samples_per_message", static_cast<long long>(kDefaultSamplesPerMessage), 1, 1000000));
  p.status_period = 1.0 / number_param(pnh_, "status_rate", 20.0, 10.0, 100.0);
  p.states_period = 1.0 / number_param(pnh_, "states_rate", 10.0, 0.01, 1000.0);
  p.wait_subscribers = static_cast<int>(integer_param(pnh_, "wait_for_subscribers", 0, 0, 1000));
  p.wait_timeout = number_param(pnh_, "wait_timeout", 30.0, 0.0, 3600.0);
  p.summary_file = output_file_param(pnh_, "summary_file");
  p.linger = number_param(pnh_, "linger", 0.2, 0.0, 3600.0);
  p.end_launch = bool_param(pnh_, "end_launch", false);
  p.replicas = static_cast<int>(integer_param(pnh_, "replicas", 1, 1, kMaxReplicas));

  require_ros_time(scene_);
  core::SampleStream::require_memory(scene_, p.replicas);  // all replicas' engines live at once
  for (int k = 0; k < p.replicas; ++k) {
    outlets_.push_back(std::make_unique<Outlet>());
    outlets_.back()->index = k;
  }
  adopt(core::ReplicaSet::warm_up(scene_, p.replicas, &core::stop_requested()));
  follow_gas();
  for (auto& r : outlets_) advertise(*r);
  io_.status = nh_.advertise<SimStatus>(kStatusTopic, 10);
  if (lead().channels().plate) io_.plate_status = nh_.advertise<PlateStatus>(kPlateStatusTopic, 10);
  if (scene_.dimension == 3)
    io_.particles = nh_.advertise<ParticleStates3D>(kParticlesTopic, 2);
  else if (scene_.dimension == 2)
    io_.particles = nh_.advertise<ParticleStates2D>(kParticlesTopic, 2);
  else
    io_.particles = nh_.advertise<ParticleStates1D>(kParticlesTopic, 2);
  io_.markers = nh_.advertise<visualization_msgs::MarkerArray>(kMarkersTopic, 2);
  // The markers' frame, fixed in the world: RViz's fixed frame then exists without other TF.
  io_.tf_static = nh_.advertise<tf2_msgs::TFMessage>("/tf_static", 1, /*latch=*/true);
  {
    geometry_msgs::TransformStamped tf;
    tf.header.frame_id = "world";
    tf.child_frame_id = kViewFrame;
    tf.transform.rotation.w = 1.0;
    tf2_msgs::TFMessage msg;
    msg.transforms.push_back(tf);
    io_.tf_static.publish(msg);
  }
  io_.clock = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
  p.bag = output_file_param(pnh_, "bag", /*summary=*/false);  // TelemetryBag judges what is there
  p.overwrite = bool_param(pnh_, "overwrite", false);
  if (p.bag.empty() && bool_param(pnh_, "record", false)) p.bag = default_bag_path();
  // Every replica's bag judged before any is made: a refusal leaves no bag behind.
  for (auto& r : outlets_) {
    if (p.bag.empty()) break;
    const std::string path = p.replicas == 1 ? p.bag : core::replica_path(p.bag, r->index);
    try {
      core::check_new_file(path, p.overwrite, kOverwriteOption);
    } catch (const std::invalid_argument& e) {
      throw core::ConfigError(pnh_.getNamespace() + "/bag = " + e.what());
    }
  }
  for (auto& r : outlets_) {
    publish_scene(*r);
    open_bag(*r);
  }
  io_.pause = pnh_.advertiseService("pause", &SimulatorNode::pause, this);
  io_.resume = pnh_.advertiseService("resume", &SimulatorNode::resume, this);
  io_.reset = pnh_.advertiseService("reset", &SimulatorNode::reset, this);
  serve_knobs();
  updater_.setHardwareID("granular_langevin " + std::string(core::to_string(scene_.boundary.type)));
  updater_.add("simulator", this, &SimulatorNode::diagnose);
}

SimulatorNode::~SimulatorNode() {
  if (fleet_) fleet_->stop();
}

void SimulatorNode::adopt(core::ReplicaSet::Streams streams) {
  core::ReplicaSet::Batching batching;
  batching.samples = params_.samples_per_message;
  batching.latency = kTelemetryLatency;
  // On each replica's thread: its batch into its pipe, whose thread builds and publishes it.
  fleet_ = std::make_unique<core::ReplicaSet>(
      std::move(streams), batching,
      [this](int k, std::vector<core::Sample>& batch, std::uint64_t first) {
        outlets_[std::size_t(k)]->pipe->push(batch, first);
      },
      &core::stop_requested());
}

void SimulatorNode::follow_gas() {
  // c = sqrt(2 E_K / m) of the gas as its warm-up left it: the COM's oscillation, which the
  // analyzer fits, lasts a few c/g, so a pace in wall seconds per c/g is one a person watches
  // whatever the scene's units.
  if (!(pacer_.seconds_per_c_over_g() > 0.0)) return;
  const double E_K = fleet_->snapshot(0).last.E_K;  // the lead's newest state, its thread running or not
  if (!pacer_.follow_gas(E_K, scene_.mass, scene_.gravity)) {
    ROS_WARN("simulator: the gas has no kinetic energy to pace by (E_K = %g): running as fast as possible", E_K);
    return;
  }
  ROS_INFO("simulator: paced at %g wall s per c/g (c/g = %.4g time units from the gas's E_K): real_time_factor %.4g",
           pacer_.seconds_per_c_over_g(), std::sqrt(2.0 * E_K / scene_.mass) / scene_.gravity,
           pacer_.real_time_factor());
}

double SimulatorNode::clock_time() const { return fleet_->time(0) + segments_.clock_offset; }

void SimulatorNode::advertise(Outlet& r) {
  ros::NodeHandle nh = r.index == 0 ? nh_ : ros::NodeHandle(nh_, kReplicaPrefix + std::to_string(r.index));
  const core::SampleChannels ch = fleet_->stream(r.index).channels();
  // Publisher queues hold ~4e6 samples, whatever the batch size: a consumer at full speed loses
  // nothing (at 5e5, 1000 batches of 512, rosbag record dropped ~3 % of the plate batches).
  const auto queue =
      static_cast<uint32_t>(std::max<std::size_t>(16, kSamplesInFlight / params_.samples_per_message + 1));
  r.com = nh.advertise<ComTelemetry>(kComTopic, queue);
  if (ch.horizontal) r.horizontal = nh.advertise<HorizontalTelemetry>(kHorizontalTopic, queue);
  if (ch.plate) r.plate = nh.advertise<PlateTelemetry>(kPlateTopic, queue);
  r.scene_info = nh.advertise<SceneInfo>(kSceneTopic, 1, /*latch=*/true);
  r.stream_end = nh.advertise<StreamEnd>(kStreamEndTopic, 1, /*latch=*/true);
}

SceneInfo SimulatorNode::scene_info(const Outlet& r) const {
  const core::SampleStream& stream = fleet_->stream(r.index);
  SceneInfo info = scene_message(stream.scene(), stream.interval());
  info.header.stamp = ros::Time(stream.time() + segments_.clock_offset);
  return info;
}

void SimulatorNode::publish_scene(Outlet& r) { r.scene_info.publish(scene_info(r)); }

template <class Write>
void SimulatorNode::record(Outlet& r, const Write& write) {
  if (!r.recording()) return;
  try {
    write();
  } catch (const rosbag::BagException& e) {
    // Disk full or the like: the run goes on, streaming; the bag keeps what was written.
    if (!r.bag_failed.exchange(true))
      ROS_ERROR(
          "simulator: bag %s: %s; recording stopped, the run goes on. The bag holds %llu whole "
          "batches (%llu samples): `rosbag reindex %s` makes them readable",
          r.bag_path.c_str(), e.what(), static_cast<unsigned long long>(r.bag->telemetry_messages()),
          static_cast<unsigned long long>(r.bag->written_samples()), r.bag_path.c_str());
  }
}

TelemetryBag::Topics SimulatorNode::bag_topics() const {
  const Outlet& r = *outlets_.front();
  const auto topic = [](const ros::Publisher& p) { return p ? p.getTopic() : std::string(); };
  const std::string com = topic(r.com);  // .../telemetry/com: the checksums beside it
  return TelemetryBag::Topics{topic(r.scene_info),
                              com,
                              topic(r.horizontal),
                              topic(r.plate),
                              topic(io_.status),
                              topic(io_.plate_status),
                              com.substr(0, com.rfind('/') + 1) + "checksum",
                              topic(r.stream_end)};
}

void SimulatorNode::open_bag(Outlet& r) {
  if (params_.bag.empty()) return;
  r.bag_path = params_.replicas == 1 ? params_.bag : core::replica_path(params_.bag, r.index);
  if (core::same_file_path(r.bag_path, params_.summary_file))
    throw core::ConfigError(pnh_.getNamespace() + "/bag and " + pnh_.getNamespace() + "/summary_file both name " +
                            r.bag_path + ": give each output its own file");
  try {
    r.bag = std::make_unique<TelemetryBag>(r.bag_path, bag_topics(), fleet_->stream(r.index).scene(), params_.overwrite,
                                           kOverwriteOption);
  } catch (const std::invalid_argument& e) {
    throw core::ConfigError(pnh_.getNamespace() + "/bag = " + e.what());
  }
  ROS_INFO("simulator: recording to %s", std::filesystem::absolute(r.bag_path).c_str());
  record(r, [&] { r.bag->write(scene_info(r)); });
}

void SimulatorNode::roll_bag(Outlet& r) {
  // One stream per bag: the new stream restarts at index 0, and in the same bag analyze_bag
  // would take the restart for a gap and keep only the stream after it.
  record(r, [&] { r.bag->close(); });
  if (r.bag_failed) return;
  const std::string first = r.bags_closed.empty() ? r.bag_path : r.bags_closed.front();
  const std::string stem =
      first.size() > 4 && first.compare(first.size() - 4, 4, ".bag") == 0 ? first.substr(0, first.size() - 4) : first;
  r.bags_closed.push_back(r.bag_path);
  r.bag_path = stem + "_reset" + std::to_string(r.bags_closed.size()) + ".bag";
  try {
    r.bag = std::make_unique<TelemetryBag>(r.bag_path, bag_topics(), fleet_->stream(r.index).scene(), params_.overwrite,
                                           kOverwriteOption);
  } catch (const std::exception& e) {
    r.bag_failed = true;
    ROS_ERROR("simulator: after the reset: %s; recording stopped, the run goes on", e.what());
    return;
  }
  record(r, [&] { r.bag->write(scene_info(r)); });
  ROS_INFO("simulator: reset: the stream so far is in %s, the new one goes to %s", r.bags_closed.back().c_str(),
           r.bag_path.c_str());
}

double SimulatorNode::wall_since(Clock::time_point t0) const {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void SimulatorNode::wait_for_subscribers() {
  if (params_.wait_subscribers <= 0) return;
  const auto t0 = Clock::now();
  const auto ready = [&] {
    const auto n = static_cast<uint32_t>(params_.wait_subscribers);
    for (const auto& r : outlets_)
      if (r->com.getNumSubscribers() < n || (r->horizontal && r->horizontal.getNumSubscribers() < n) ||
          (r->plate && r->plate.getNumSubscribers() < n))
        return false;
    return true;
  };
  while (ros::ok() && !core::stop_requested() && !ready() && wall_since(t0) < params_.wait_timeout) {
    publish_clock(true);
    ros::spinOnce();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!ready() && !core::stop_requested())
    ROS_WARN("simulator: starting without %d telemetry subscriber(s) after %.0f s", params_.wait_subscribers,
             params_.wait_timeout);
}

void SimulatorNode::start_pipe(Outlet& r) {
  // Messages are built and published on the pipe's thread: the engine does not wait for them.
  const double interval = fleet_->stream(r.index).interval();
  const core::SampleChannels channels = fleet_->stream(r.index).channels();
  r.pipe = std::make_unique<core::BatchPipe>(
      [this, &r, interval, channels](const std::vector<core::Sample>& samples, std::uint64_t first) {
        // No work for topics nobody subscribes to: unless a bag records them, the samples are
        // counted, no message is built.
        const bool listened = r.com.getNumSubscribers() > 0 || (r.plate && r.plate.getNumSubscribers() > 0) ||
                              (r.horizontal && r.horizontal.getNumSubscribers() > 0);
        if (!listened && !r.recording()) return;
        TelemetryBatch b = to_messages(samples, first, interval, channels);
        // Stamps on the clock, which goes on across segments (t_first keeps the segment's time).
        const ros::Duration offset(segments_.clock_offset.load());
        b.com.header.stamp += offset;
        if (b.horizontal) b.horizontal->header.stamp += offset;
        if (b.plate) b.plate->header.stamp += offset;
        if (listened) {
          r.com.publish(b.com);
          if (b.horizontal) r.horizontal.publish(*b.horizontal);
          if (b.plate) r.plate.publish(*b.plate);
          ++r.messages;
        }
        record(r, [&] { r.bag->write(b); });
      });
}

void SimulatorNode::stop_fleet() {
  fleet_->stop();  // each replica's thread hands its partial batch to its pipe first
  for (auto& r : outlets_) r->pipe->drain();
}

void SimulatorNode::say_errors() {
  for (auto& r : outlets_) {
    if (r->error_said) continue;
    const std::string error = fleet_->snapshot(r->index).error;
    if (error.empty()) continue;
    r->error_said = true;
    ROS_ERROR("simulator: %sstopped: %s",
              params_.replicas > 1 ? ("replica " + std::to_string(r->index) + " ").c_str() : "", error.c_str());
  }
}

int SimulatorNode::run() {
  for (auto& r : outlets_) start_pipe(*r);
  wait_for_subscribers();
  const auto now = Clock::now();
  last_.clock = last_.status = last_.states = now - std::chrono::hours(1);
  last_.console = now;
  events_start_ = fleet_->total_events();
  pacer_.start(lead().time(), now);
  ROS_INFO("simulator: %s, N = %ld, %gD, %llu samples every %g%s", core::to_string(scene_.boundary.type), scene_.N,
           double(scene_.dimension), static_cast<unsigned long long>(lead().last_index() + 1), lead().interval(),
           params_.replicas > 1 ? (", " + std::to_string(params_.replicas) + " replicas").c_str() : "");
  fleet_->pace(pacer_.due(now), pacer_.paced());
  fleet_->start();
  // This thread is the glue: services and knobs, the pace, /clock, status and states. The
  // replicas stream on their own threads.
  while (ros::ok() && !core::stop_requested()) {
    ros::spinOnce();
    if (segments_.pending && !segments_.warming) begin_segment();
    if (segments_.warming) {
      // The new segment's warm-up runs on its own thread: services, knobs, /status go on.
      if (segments_.warming->ready)
        finish_segment();
      else {
        publish_status(false);
        std::this_thread::sleep_for(kIdleSleep);
        continue;
      }
    }
    if (fleet_->all_done() || segments_.closed) {
      // A stream's end is the run's, but one that stopped early after a change (new physics
      // that collapsed, a segment that could not start) ends that segment only: the node waits
      // for the next change.
      fleet_->stop();  // every thread has ended: the streams are this thread's
      const bool early = segments_.closed || lead().stop_reason() != core::StopReason::None;
      if (!segments_.changed || !early) break;
      if (!segments_.closed) close_segment();
      publish_status(false);
      std::this_thread::sleep_for(kIdleSleep);
      continue;
    }
    if (paused_) {
      const auto t0 = Clock::now();
      publish_status(false);
      publish_states();
      std::this_thread::sleep_for(kIdleSleep);
      pacer_.add_pause(wall_since(t0));
      continue;
    }
    const auto t0 = Clock::now();
    fleet_->pace(pacer_.due(t0), pacer_.paced());
    publish_clock(false);
    publish_status(false);
    publish_states();
    // Till the next /clock tick: the replicas' threads produce what is due meanwhile.
    const double wait = pacer_.clock_period() - wall_since(t0);
    if (wait > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
  }
  if (segments_.warming) {  // stopped while a segment warmed up: its warm-up ends at once
    segments_.warming->cancel = true;
    segments_.warming->thread.join();
    segments_.warming.reset();
  }
  stop_fleet();  // the threads end at their stream's end, or now, asked to stop
  say_errors();
  for (auto& r : outlets_) r->pipe->finish();  // every batch published before the summary counts them
  publish_clock(true);
  publish_status(true);
  for (auto& r : outlets_) {
    if (!segments_.closed) publish_stream_end(*r, core::stop_requested() ? "interrupted" : "");
    record(*r, [&] { r->bag->close(); });  // whole and readable before the summary says so
  }
  const std::string summary = summary_json();
  for (const auto& r : outlets_)
    for (const std::string& note :
         {core::jammed_note(fleet_->stream(r->index)), core::early_stop_note(fleet_->stream(r->index))})
      if (!note.empty()) ROS_WARN("simulator: %s%s", replica_label(*r).c_str(), note.c_str());
  ROS_INFO("simulator: done: %s", summary.c_str());
  write_output_file(params_.summary_file, summary + "\n");
  // Let the last messages leave and consumers drain before the publishers close. Wall time:
  // this node is the clock, so a sleep in simulated time would never end.
  ros::WallDuration(params_.linger).sleep();
  if (params_.end_launch && !core::stop_requested() && end_parent_launch()) {
    // roslaunch now stops every node, this one too: wait for that, so that it sees a node it
    // is stopping rather than a required one that died.
    const auto t0 = Clock::now();
    while (!core::stop_requested() && wall_since(t0) < kEndLaunchWait) std::this_thread::sleep_for(kIdleSleep);
  }
  ros::shutdown();
  return 0;
}

void SimulatorNode::close_segment() {
  stop_fleet();
  for (auto& r : outlets_) publish_stream_end(*r, "");
  segments_.closed = true;
  ROS_WARN(
      "simulator: segment %u ended after %llu samples (%s): the node stays up; set another value "
      "(rosrun dynamic_reconfigure dynparam set %s/knobs ...) or call %s/reset, or Ctrl-C to end",
      segments_.count, static_cast<unsigned long long>(lead().next_index()), core::to_string(lead().stop_reason()),
      pnh_.getNamespace().c_str(), pnh_.getNamespace().c_str());
}

std::string SimulatorNode::replica_label(const Outlet& r) const {
  return params_.replicas > 1 ? "replica " + std::to_string(r.index) + ": " : "";
}

void SimulatorNode::publish_stream_end(Outlet& r, const std::string& cut_off) {
  const core::StreamEnd end = core::stream_end(fleet_->stream(r.index), cut_off);
  StreamEnd msg = stream_end_message(end);
  msg.header.stamp = ros::Time(std::max(0.0, msg.header.stamp.toSec() + segments_.clock_offset));
  r.stream_end.publish(msg);
  record(r, [&] { r.bag->write(msg); });
  const std::string who = replica_label(r);
  if (end.collapsed)
    ROS_ERROR("simulator: %s%s", who.c_str(),
              core::collapse_refusal(end, "the analyzer's before_collapse:=true").c_str());
  if (end.steady.steady && !*end.steady.steady) ROS_WARN("simulator: %s%s", who.c_str(), end.steady.note.c_str());
}

void SimulatorNode::publish_clock(bool force) {
  if (!force && wall_since(last_.clock) < pacer_.clock_period()) return;
  last_.clock = Clock::now();
  segments_.last_clock = std::max(segments_.last_clock, clock_time());  // never back, whatever a segment does
  rosgraph_msgs::Clock c;
  c.clock = ros::Time(segments_.last_clock);
  io_.clock.publish(c);
}

void SimulatorNode::publish_status(bool force) {
  if (!force && wall_since(last_.status) < params_.status_period) return;
  const auto now = last_.status = Clock::now();
  say_errors();
  const double wall = pacer_.streamed_wall(now);
  // Merged over the replicas: samples and events summed, collapsed if any did, the energy
  // audit's worst; the time, rate and state are replica 0's (the clock).
  const core::ReplicaSet::Snapshot lead = fleet_->snapshot(0);
  SimStatus s;
  const double t = std::max(segments_.last_clock, clock_time());  // the clock's: forward across segments
  s.header.stamp = ros::Time(t);
  s.sim_time = t;
  s.segment = segments_.count;
  s.segment_time = lead.time - scene_.warmup;
  s.warming_up = segments_.warming != nullptr;
  s.Z = lead.last.Z;
  s.V_z = lead.last.V_z;
  s.E_K = lead.last.E_K;
  s.achieved_real_time_factor = segments_.warming || segments_.closed ? 0.0 : pacer_.achieved_rate(lead.time, now);
  s.events = static_cast<uint64_t>(fleet_->total_events());
  s.events_per_second = double(fleet_->total_events() - events_start_) / wall;
  s.energy_residual = lead.energy_residual;
  s.collapsed = lead.collapsed;
  for (int k = 1; k < fleet_->size(); ++k) {
    const core::ReplicaSet::Snapshot r = fleet_->snapshot(k);
    if (std::abs(r.energy_residual) > std::abs(s.energy_residual)) s.energy_residual = r.energy_residual;
    s.collapsed = s.collapsed || r.collapsed;
  }
  s.paused = paused_;
  s.samples = fleet_->total_samples();
  s.wall_seconds = wall;
  io_.status.publish(s);
  if (wall_since(last_.console) >= kConsoleSeconds) {  // a pulse for whoever watches the console
    last_.console = Clock::now();
    const char* state = segments_.warming  ? " (warming up a new segment)"
                        : segments_.closed ? " (segment ended: waiting for a change)"
                        : paused_          ? " (paused)"
                                           : "";
    ROS_INFO("simulator: t = %.8g, %llu samples%s, achieved_real_time_factor %.4g, %.4g events/s%s", s.sim_time,
             static_cast<unsigned long long>(s.samples),
             params_.replicas > 1 ? (" of " + std::to_string(params_.replicas) + " replicas").c_str() : "",
             s.achieved_real_time_factor, s.events_per_second, state);
  }
  PlateStatus p;
  if (io_.plate_status) {
    p.header = s.header;
    p.phase = lead.last.plate_phase;
    p.work = lead.last.plate_work;
    const double streamed = lead.last.t - scene_.warmup;
    p.power = streamed > 0.0 ? p.work / streamed : 0.0;
    io_.plate_status.publish(p);
  }
  Outlet& lead_outlet = *outlets_.front();  // its bag holds the merged status
  record(lead_outlet, [&] { lead_outlet.bag->write(s, io_.plate_status ? &p : nullptr); });
  updater_.force_update();
}

void SimulatorNode::publish_states() {
  const bool states = io_.particles.getNumSubscribers() > 0;
  const bool markers = io_.markers.getNumSubscribers() > 0;
  if ((!states && !markers) || wall_since(last_.states) < params_.states_period) return;
  // The lead's thread answers at its next loop: published when the answer is in.
  const std::optional<core::ParticleStates> particles = fleet_->lead_particles();
  if (!particles) return;
  last_.states = Clock::now();
  const core::ParticleStates& p = *particles;
  const ros::Time stamp(p.t + segments_.clock_offset);
  if (states && scene_.dimension == 3) {
    ParticleStates3D m;
    m.header.stamp = stamp;
    m.width = scene_.width, m.depth = scene_.depth;
    m.x = p.x, m.y = p.y, m.z = p.z, m.v_x = p.v_x, m.v_y = p.v_y, m.v_z = p.v_z;
    io_.particles.publish(m);
  } else if (states && scene_.dimension == 2) {
    ParticleStates2D m;
    m.header.stamp = stamp;
    m.width = scene_.width;
    m.x = p.x, m.z = p.z, m.v_x = p.v_x, m.v_z = p.v_z;
    io_.particles.publish(m);
  } else if (states) {
    ParticleStates1D m;
    m.header.stamp = stamp;
    m.z = p.z, m.v_z = p.v_z;
    io_.particles.publish(m);
  }
  if (markers) io_.markers.publish(marker_array(p, stamp));
}

visualization_msgs::MarkerArray SimulatorNode::marker_array(const core::ParticleStates& p, const ros::Time& stamp) {
  // A gas spans a few of its scale heights, ~1e5 d in the Fig. 3 scene, where a sphere of one d
  // is not a pixel: heights are drawn in units of H = k T / (m g), x across the box in units
  // of L (stretched), and each particle at least kMarkerSize of H (the text marker says so), so
  // that the shipped view frames any scene.
  if (!(view_height_ > 0.0)) {
    // Fixed at the first frame, from the gas's own temperature (a plate scene starts far
    // hotter than its steady state, so the scene's initial temperature frames it badly).
    const double E_K = fleet_->snapshot(0).last.E_K;
    const double kT = E_K > 0.0 ? 2.0 * E_K / scene_.dimension : scene_.initial_temperature;
    view_height_ = std::max(kT / (scene_.mass * scene_.gravity), scene_.diameter);
  }
  const double H = view_height_;
  const double x_unit = scene_.dimension >= 2 ? scene_.width : H;
  visualization_msgs::MarkerArray a;
  visualization_msgs::Marker m;
  m.header.stamp = stamp;
  m.header.frame_id = kViewFrame;
  m.ns = "particles";
  m.type = visualization_msgs::Marker::SPHERE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = std::max(scene_.diameter / H, kMarkerSize);
  m.color.r = 0.9, m.color.g = 0.6, m.color.b = 0.1, m.color.a = 1.0;
  m.points.resize(p.z.size());
  for (std::size_t i = 0; i < p.z.size(); ++i) {
    m.points[i].x = p.x.empty() ? 0.0 : p.x[i] / x_unit - 0.5;
    m.points[i].y = p.y.empty() ? 0.0 : p.y[i] / scene_.depth - 0.5;  // 3D: across the box's depth
    m.points[i].z = p.z[i] / H;
  }
  a.markers.push_back(m);
  // The bottom: the plate at its height now, or the wall / floor at 0.
  visualization_msgs::Marker b = m;
  b.ns = "bottom";
  b.type = visualization_msgs::Marker::CUBE;
  b.points.clear();
  const bool plate = scene_.boundary.type == core::BoundaryType::VibratingPlate;
  const double z0 = plate ? scene_.boundary.amplitude * std::sin(scene_.boundary.omega * p.t) : 0.0;
  b.pose.position.z = z0 / H - 0.5 * kMarkerSize;
  b.scale.x = 1.2, b.scale.y = scene_.dimension == 3 ? 1.2 : 0.2, b.scale.z = kMarkerSize;
  b.color.r = b.color.g = b.color.b = plate ? 0.3 : 0.6;
  a.markers.push_back(b);
  visualization_msgs::Marker t = b;
  t.ns = "scale";
  t.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
  t.pose.position.z = -0.15;
  t.scale.z = 0.08;
  t.color.r = t.color.g = t.color.b = 0.1;
  char text[160];
  std::snprintf(text, sizeof text, "%s, t = %.6g: z in units of kT/(mg) = %.4g d, %s",
                core::to_string(scene_.boundary.type), p.t, H / scene_.diameter,
                scene_.dimension == 3   ? "x and y across the box (stretched)"
                : scene_.dimension == 2 ? "x across the box (stretched)"
                                        : "1D column");
  t.text = text;
  a.markers.push_back(t);
  return a;
}

void SimulatorNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  const auto now = Clock::now();
  const double wall = pacer_.streamed_wall(now);
  const core::ReplicaSet::Snapshot lead = fleet_->snapshot(0);  // the others' counts are merged into the status
  const bool collapsed = fleet_->any_collapsed();
  if (collapsed)
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "inelastic collapse: stopped");
  else if (std::abs(lead.energy_residual) > 1e-9)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "energy audit off");
  else if (!lead.jammed_note.empty())
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "nearly jammed: crawling (see tc)");
  else if (lead.steady.steady && !*lead.steady.steady)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "not a steady state (see steady_note)");
  else if (paused_)
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "paused");
  else
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "running");
  status.add("replicas", params_.replicas);
  status.add("achieved_real_time_factor", pacer_.achieved_rate(lead.time, now));
  status.add("events_per_second", double(fleet_->total_events() - events_start_) / wall);
  status.add("energy_residual", lead.energy_residual);
  status.add("collapsed", collapsed);
  status.add("steady", lead.steady.steady ? (*lead.steady.steady ? "true" : "false") : "unknown");
  status.add("steady_note", lead.steady.note);
  if (scene_.dimension >= 2)  // 1D reports no jam (resting rods ride)
    status.add("events_per_free_time", lead.events_per_free_time);
  status.add("sim_time", lead.time);
  status.add("samples", fleet_->total_samples());
}

std::string SimulatorNode::summary_json() const {
  const double wall = pacer_.streamed_wall();
  std::vector<nlohmann::json> parts;
  std::vector<core::StreamSummary> streams;
  std::uint64_t messages = 0;
  for (const auto& r : outlets_) {
    streams.push_back(core::stream_summary(fleet_->stream(r->index), wall));
    nlohmann::json p = core::to_json(streams.back());
    messages += r->messages.load();
    if (r->bag) {
      p["bag"] = r->bag_path;
      if (!r->bags_closed.empty()) p["bags_before_resets"] = r->bags_closed;
      p["bag_messages"] = r->bag->telemetry_messages();  // telemetry batches whole in the bag
      p["bag_samples"] = r->bag->written_samples();      // the samples in them
      p["bag_complete"] = !r->bag_failed.load();         // false: a write failed, recording stopped
      if (const std::string error = r->bag->error(); !error.empty()) p["bag_error"] = error;
    }
    parts.push_back(std::move(p));
  }
  nlohmann::json j = core::fleet_summary(core::to_json(core::merge_streams(streams)), parts);
  if (params_.replicas > 1) {
    bool complete = true;
    nlohmann::json bags = nlohmann::json::array();
    for (const auto& r : outlets_) {
      complete = complete && !r->bag_failed.load();
      if (r->bag) bags.push_back(r->bag_path);
    }
    if (!bags.empty()) j["bags"] = bags, j["bag_complete"] = complete;
  }
  // Rates over the streamed part only (the warm-up ran before the clock started); events of
  // every replica, the simulated time of one.
  j["events_per_wall_second"] = double(fleet_->total_events() - events_start_) / wall;
  j["achieved_real_time_factor"] = pacer_.achieved_rate(lead().time());
  j["telemetry_messages"] = messages;
  j["interrupted"] = core::stop_requested().load();            // a signal or rosnode kill ended the stream
  core::put_engine_usage(j, fleet_->snapshot(0).usage, wall);  // the lead engine's thread
  return j.dump();
}

bool SimulatorNode::pause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  res.success = !paused_;
  res.message = paused_ ? "already paused" : "paused";
  if (!paused_)
    ROS_INFO("simulator: paused at t = %.8g (%s/resume goes on)", clock_time(), pnh_.getNamespace().c_str());
  paused_ = true;
  fleet_->pause(true);
  return true;
}

bool SimulatorNode::resume(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  res.success = paused_;
  res.message = paused_ ? "resumed" : "not paused";
  if (paused_) {
    pacer_.repace(fleet_->snapshot(0).time);  // the threads are paused: their time holds
    fleet_->pace(pacer_.due(), pacer_.paced());
    ROS_INFO("simulator: resumed at t = %.8g", clock_time());
  }
  paused_ = false;
  fleet_->pause(false);
  return true;
}

bool SimulatorNode::reset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  // The same scene and seed from the warm-up, as a new segment: sample indices restart at 0
  // (consumers see first_sample go back), the clock goes on. Started by run(), after this
  // answer: the warm-up never runs inside a service call.
  segments_.pending = std::pair(scene_, false);
  if (segments_.warming) segments_.warming->cancel = true;
  res.success = true;
  res.message = "a new segment from the warm-up (the clock goes on)";
  ROS_INFO("simulator: reset: a new segment from the warm-up, same scene and seed");
  return true;
}

void SimulatorNode::begin_segment() {
  auto [scene, new_scene] = *segments_.pending;
  segments_.pending.reset();
  stop_fleet();  // the old stream's samples leave before the new stream's index 0
  if (!segments_.closed)
    for (auto& r : outlets_) publish_stream_end(*r, new_scene ? "new_scene" : "reset");  // into its bag too
  segments_.closed = true;  // nothing streams until the new segment is in
  segments_.changed = true;
  segments_.warming = std::make_unique<Segment>();
  Segment& seg = *segments_.warming;
  seg.scene = scene;
  seg.new_scene = new_scene;
  seg.started = Clock::now();
  seg.thread = std::thread([this, &seg] {
    try {
      seg.streams = core::ReplicaSet::warm_up(seg.scene, params_.replicas, &seg.cancel);
    } catch (const std::exception& e) {
      seg.error = e.what();
    }
    seg.ready = true;
  });
  ROS_INFO("simulator: segment %u: warming up (%g time units) on its own thread", segments_.count + 1, scene.warmup);
}

void SimulatorNode::finish_segment() {
  segments_.warming->thread.join();
  const std::unique_ptr<Segment> seg = std::move(segments_.warming);
  if (seg->cancel) return;  // superseded (the pending one starts next) or stopped
  if (!seg->error.empty()) {
    ROS_ERROR("simulator: the new segment could not start: %s; the node waits for the next change", seg->error.c_str());
    return;
  }
  adopt(std::move(seg->streams));
  fleet_->pause(paused_);
  const bool new_scene = seg->new_scene;
  scene_ = seg->scene;
  segments_.clock_offset = segments_.last_clock - lead().time();  // the clock goes on from its last tick
  ++segments_.count;
  segments_.closed = false;
  for (auto& r : outlets_) {
    if (new_scene) publish_scene(*r);  // the latched scene first: consumers judge the new stream by it
    if (r->recording()) roll_bag(*r);  // the pipe's thread is idle: drained, and nothing new yet
  }
  if (new_scene) view_height_ = 0.0;
  follow_gas();
  events_start_ = fleet_->total_events();
  const auto now = Clock::now();
  pacer_.start(lead().time(), now);
  ROS_INFO("simulator: segment %u (%s) streams after a warm-up of %.3g wall s; the clock goes on from t = %.8g%s",
           segments_.count, new_scene ? "new physics" : "reset",
           std::chrono::duration<double>(now - seg->started).count(), segments_.last_clock,
           lead().done() ? ": it ended in its warm-up" : "");
  fleet_->pace(pacer_.due(now), pacer_.paced());
  fleet_->start();
}

void SimulatorNode::serve_knobs() {
  // Under ~knobs: their values, which the servers write to the parameter server, are then not
  // taken for scene keys by the next node of this name.
  const ros::NodeHandle knobs(pnh_, "knobs");
  const auto serve = [&](auto& server, auto config) {
    using Config = decltype(config);
    server = std::make_unique<dynamic_reconfigure::Server<Config>>(io_.knobs_mutex, knobs);
    fill_knobs(config);
    server->updateConfig(config);  // the scene's values, not the .cfg defaults
    server->setCallback([this](Config& c, uint32_t level) { on_knobs(c, level); });
  };
  switch (scene_.boundary.type) {
    case core::BoundaryType::VibratingPlate:
      serve(io_.plate_knobs, PlateKnobsConfig::__getDefault__());
      break;
    case core::BoundaryType::ThermalWall:
      serve(io_.wall_knobs, WallKnobsConfig::__getDefault__());
      break;
    case core::BoundaryType::Floor:
      serve(io_.floor_knobs, FloorKnobsConfig::__getDefault__());
      break;
    case core::BoundaryType::PeriodicBox:  // refused with the scene: no stream to run
      break;
  }
}

template <class Config>
void SimulatorNode::fill_knobs(Config& c) const {
  c.real_time_factor = pacer_.real_time_factor();
  c.seconds_per_c_over_g = pacer_.seconds_per_c_over_g();
  c.status_rate = 1.0 / params_.status_period;
  const core::PhysicsKnobs k = core::knobs_of(scene_);
  c.restitution = k.restitution;
  if constexpr (std::is_same_v<Config, PlateKnobsConfig>) c.Gamma = k.Gamma, c.omega = k.omega;
  if constexpr (std::is_same_v<Config, WallKnobsConfig>) c.Lambda = k.Lambda;
}

template <class Config>
void SimulatorNode::on_knobs(Config& c, uint32_t /*level*/) {
  // Runs on this node's spinner, between loops of run(): no engine step is in flight. It only
  // takes values in and asks for a segment; run() warms that up on its own thread, so the
  // reconfigure call is answered at once. The .cfg ranges are wide: a value is never clamped
  // into another one, but refused here with the range it must be in.
  const auto refuse = [&](const std::string& why) {
    ROS_ERROR("simulator: knobs refused, the run goes on unchanged: %s", why.c_str());
    fill_knobs(c);  // what the server shows and keeps
  };
  const auto out_of = [](const char* key, double value, const char* range) {
    std::ostringstream os;
    os << key << " = " << value << ": allowed " << range;
    return os.str();
  };
  if (!(c.real_time_factor >= 0.0 && c.real_time_factor <= kMaxRealTimeFactor))
    return refuse(out_of("real_time_factor", c.real_time_factor, "[0, 1e12] (0 = as fast as possible)"));
  if (!(c.seconds_per_c_over_g >= 0.0 && c.seconds_per_c_over_g <= kMaxSecondsPerCg))
    return refuse(out_of("seconds_per_c_over_g", c.seconds_per_c_over_g, "[0, 3600] (0 = pace by real_time_factor)"));
  if (!(c.status_rate >= 10.0 && c.status_rate <= 100.0))
    return refuse(out_of("status_rate", c.status_rate, "[10, 100] Hz"));
  core::PhysicsKnobs knobs = core::knobs_of(scene_);
  knobs.restitution = c.restitution;
  if constexpr (std::is_same_v<Config, PlateKnobsConfig>) knobs.Gamma = c.Gamma, knobs.omega = c.omega;
  if constexpr (std::is_same_v<Config, WallKnobsConfig>) knobs.Lambda = c.Lambda;
  std::optional<core::Scene> next;
  try {
    next = core::retuned(scene_, knobs, pnh_.getNamespace() + " knobs");
  } catch (const core::SceneError& e) {
    return refuse(e.what());
  }
  const bool physics_pace = c.seconds_per_c_over_g != pacer_.seconds_per_c_over_g() && c.seconds_per_c_over_g > 0.0;
  const bool fixed_pace = !physics_pace && (c.real_time_factor != pacer_.real_time_factor() ||
                                            (c.seconds_per_c_over_g == 0.0 && pacer_.seconds_per_c_over_g() > 0.0));
  if (physics_pace) {
    pacer_.set_physics_pace(c.seconds_per_c_over_g);  // real_time_factor follows
    follow_gas();
  } else if (fixed_pace) {
    pacer_.set_real_time_factor(c.real_time_factor);  // a pace of its own: the physics pace lets go
    ROS_INFO("simulator: real_time_factor %g%s", c.real_time_factor,
             c.real_time_factor > 0.0 ? "" : " (as fast as possible)");
  }
  if (physics_pace || fixed_pace) {
    pacer_.repace(fleet_->snapshot(0).time);
    fleet_->pace(pacer_.due(), pacer_.paced());
  }
  params_.status_period = 1.0 / c.status_rate;
  if (next) {
    ROS_INFO("simulator: new physics: restitution %.6g, %s %.6g, omega %.6g: a new segment from the warm-up",
             next->restitution, next->boundary.type == core::BoundaryType::ThermalWall ? "k T0" : "Gamma",
             next->boundary.type == core::BoundaryType::ThermalWall ? next->boundary.temperature : next->boundary.Gamma,
             next->boundary.omega);
    segments_.pending = std::pair(*next, true);
    if (segments_.warming) segments_.warming->cancel = true;  // superseded: the newest change warms up next
    scene_ = *next;                                           // what the knobs show from now on
  }
  fill_knobs(c);
}

}  // namespace granular_langevin::ros_wrappers
