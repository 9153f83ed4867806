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
#include "granular_langevin/PlateStatus.h"
#include "granular_langevin/SimStatus.h"
#include "granular_langevin/core/measure/replicas.hpp"
#include "granular_langevin/core/platform/output_file.hpp"
#include "granular_langevin/core/platform/stop_signal.hpp"
#include "granular_langevin/core/platform/thread_usage.hpp"
#include "granular_langevin/nodes/graceful_stop.hpp"
#include "granular_langevin/ros/scene_params.hpp"
#include "granular_langevin/ros/telemetry.hpp"

namespace granular_langevin::ros_wrappers {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// /clock at most every wall millisecond when paced, every 10 ms at full speed: each tick is a
// send() to every node on sim time (rosout, rosbag record, the analyzer, ...) made on the
// engine's thread, and at full speed they were most of its context switches.
constexpr double kClockPeriodPaced = 1e-3;         // [wall s]
constexpr double kClockPeriodFullSpeed = 1e-2;     // [wall s]
constexpr double kTelemetryLatency = 0.05;         // a partial batch goes out after 50 wall ms
constexpr std::size_t kSamplesInFlight = 4000000;  // publisher queue depth in samples
// Samples produced between two looks at the services, /clock and the status: about kLoopSlice
// of wall time at the rate the stream last ran, at most kProduceChunk, so that a loop stays
// short however large the batches and however slow the scene (thermal_2d_fig7 streams ~170
// samples a wall second: 4096 took 24 s, with no service, /clock or status in between).
constexpr std::size_t kProduceChunk = 4096;
constexpr double kLoopSlice = 0.01;  // wall time of sample production per loop [wall s]
// A replica's thread copies its counts for the node's thread this often, at the fastest status
// rate: the energy audit in them is a sum over the particles, not for every loop.
constexpr double kSnapshotPeriod = 1e-2;             // [wall s]
constexpr double kConsoleSeconds = 5.0;              // between the simulator's progress lines [wall s]
constexpr const char* kViewFrame = "granular_view";  // the markers' frame (scaled, see marker_array)
constexpr double kMarkerSize = 0.03;                 // the least marker size [units of the scale height H]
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
constexpr long long kMaxReplicas = 256;
constexpr double kMaxRealTimeFactor = 1e12;  // [time per wall s]
constexpr double kMaxSecondsPerCg = 3600.0;  // [wall s per c/g]
constexpr double kEndLaunchWait = 15.0;      // [wall s] for roslaunch's stop after end_parent_launch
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
  real_time_factor_ = number_param(pnh_, "real_time_factor", 0.0, 0.0, kMaxRealTimeFactor);
  seconds_per_cg_ = number_param(pnh_, "seconds_per_c_over_g", 0.0, 0.0, kMaxSecondsPerCg);
  if (rtf_given && seconds_per_cg_ > 0.0)
    throw core::ConfigError(pnh_.getNamespace() + "/real_time_factor and " + pnh_.getNamespace() +
                            "/seconds_per_c_over_g: give one pace, not both (launch: real_time_factor:=X alone)");
  samples_per_message_ = static_cast<std::size_t>(
      integer_param(pnh_, "samples_per_message", static_cast<long long>(kDefaultSamplesPerMessage), 1, 1000000));
  status_period_ = 1.0 / number_param(pnh_, "status_rate", 20.0, 10.0, 100.0);
  clock_period_ = real_time_factor_ > 0.0 ? kClockPeriodPaced : kClockPeriodFullSpeed;
  states_period_ = 1.0 / number_param(pnh_, "states_rate", 10.0, 0.01, 1000.0);
  wait_subscribers_ = static_cast<int>(integer_param(pnh_, "wait_for_subscribers", 0, 0, 1000));
  wait_timeout_ = number_param(pnh_, "wait_timeout", 30.0, 0.0, 3600.0);
  summary_file_ = output_file_param(pnh_, "summary_file");
  linger_ = number_param(pnh_, "linger", 0.2, 0.0, 3600.0);
  end_launch_ = bool_param(pnh_, "end_launch", false);
  replica_count_ = static_cast<int>(integer_param(pnh_, "replicas", 1, 1, kMaxReplicas));

  require_ros_time(scene_);
  core::SampleStream::require_memory(scene_, replica_count_);  // all replicas' engines live at once
  for (int k = 0; k < replica_count_; ++k) {
    replicas_.push_back(std::make_unique<Replica>());
    replicas_.back()->index = k;
  }
  adopt_streams(make_streams(scene_, &core::stop_requested()));
  if (seconds_per_cg_ > 0.0) pace_by_physics();
  clock_period_ = real_time_factor_ > 0.0 ? kClockPeriodPaced : kClockPeriodFullSpeed;
  for (auto& r : replicas_) advertise(*r);
  status_pub_ = nh_.advertise<SimStatus>(kStatusTopic, 10);
  if (lead().channels().plate) plate_status_pub_ = nh_.advertise<PlateStatus>(kPlateStatusTopic, 10);
  if (scene_.dimension == 2)
    particles_pub_ = nh_.advertise<ParticleStates2D>(kParticlesTopic, 2);
  else
    particles_pub_ = nh_.advertise<ParticleStates1D>(kParticlesTopic, 2);
  markers_pub_ = nh_.advertise<visualization_msgs::MarkerArray>(kMarkersTopic, 2);
  // The markers' frame, fixed in the world: RViz's fixed frame then exists without other TF.
  tf_static_pub_ = nh_.advertise<tf2_msgs::TFMessage>("/tf_static", 1, /*latch=*/true);
  {
    geometry_msgs::TransformStamped tf;
    tf.header.frame_id = "world";
    tf.child_frame_id = kViewFrame;
    tf.transform.rotation.w = 1.0;
    tf2_msgs::TFMessage msg;
    msg.transforms.push_back(tf);
    tf_static_pub_.publish(msg);
  }
  clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
  bag_param_ = output_file_param(pnh_, "bag", /*summary=*/false);  // TelemetryBag judges what is there
  overwrite_ = bool_param(pnh_, "overwrite", false);
  if (bag_param_.empty() && bool_param(pnh_, "record", false)) bag_param_ = default_bag_path();
  // Every replica's bag judged before any is made: a refusal leaves no bag behind.
  for (auto& r : replicas_) {
    if (bag_param_.empty()) break;
    const std::string path = replica_count_ == 1 ? bag_param_ : core::replica_path(bag_param_, r->index);
    try {
      core::check_new_file(path, overwrite_, kOverwriteOption);
    } catch (const std::invalid_argument& e) {
      throw core::ConfigError(pnh_.getNamespace() + "/bag = " + e.what());
    }
  }
  for (auto& r : replicas_) {
    publish_scene(*r);
    open_bag(*r);
  }
  pause_srv_ = pnh_.advertiseService("pause", &SimulatorNode::pause, this);
  resume_srv_ = pnh_.advertiseService("resume", &SimulatorNode::resume, this);
  reset_srv_ = pnh_.advertiseService("reset", &SimulatorNode::reset, this);
  serve_knobs();
  updater_.setHardwareID("granular_langevin " + std::string(core::to_string(scene_.boundary.type)));
  updater_.add("simulator", this, &SimulatorNode::diagnose);
}

SimulatorNode::~SimulatorNode() { stop_workers(); }

SimulatorNode::Streams SimulatorNode::make_streams(const core::Scene& scene, const std::atomic<bool>* stop) const {
  Streams streams(static_cast<std::size_t>(replica_count_));
  core::for_each_replica(replica_count_, core::default_replica_threads(replica_count_), [&](int k) {
    core::Scene s = scene;
    s.seed = core::replica_seed(scene.seed, k);
    streams[std::size_t(k)] = std::make_unique<core::SampleStream>(s, stop);
  });
  return streams;
}

void SimulatorNode::adopt_streams(Streams streams) {
  for (std::size_t k = 0; k < replicas_.size(); ++k) {
    Replica& r = *replicas_[k];
    r.stream = std::move(streams[k]);
    r.scene = r.stream->scene();
    r.done = r.stream->done();
    snapshot(r);
  }
}

void SimulatorNode::pace_by_physics() {
  // c = sqrt(2 E_K / m) of the gas as its warm-up left it: the COM's oscillation, which the
  // analyzer fits, lasts a few c/g, so a pace in wall seconds per c/g is one a person watches
  // whatever the scene's units.
  const double E_K = lead().current().E_K;
  const double c_over_g = std::sqrt(2.0 * E_K / scene_.mass) / scene_.gravity;  // [time]
  if (!(c_over_g > 0.0) || !std::isfinite(c_over_g)) {
    ROS_WARN("simulator: the gas has no kinetic energy to pace by (E_K = %g): running as fast as possible", E_K);
    real_time_factor_ = 0.0;
    return;
  }
  real_time_factor_ = std::min(kMaxRealTimeFactor, c_over_g / seconds_per_cg_);
  ROS_INFO("simulator: paced at %g wall s per c/g (c/g = %.4g time units from the gas's E_K): real_time_factor %.4g",
           seconds_per_cg_, c_over_g, real_time_factor_);
}

void SimulatorNode::snapshot(Replica& r) {
  r.samples = r.stream->next_index();
  r.events = r.stream->events();
  r.collapsed = r.stream->collapsed();
  r.energy_residual = r.stream->energy_residual();
}

void SimulatorNode::advertise(Replica& r) {
  ros::NodeHandle nh = r.index == 0 ? nh_ : ros::NodeHandle(nh_, kReplicaPrefix + std::to_string(r.index));
  const core::SampleChannels ch = r.stream->channels();
  // Publisher queues hold ~4e6 samples, whatever the batch size: a consumer at full speed loses
  // nothing (at 5e5, 1000 batches of 512, rosbag record dropped ~3 % of the plate batches).
  const auto queue = static_cast<uint32_t>(std::max<std::size_t>(16, kSamplesInFlight / samples_per_message_ + 1));
  r.com = nh.advertise<ComTelemetry>(kComTopic, queue);
  if (ch.horizontal) r.horizontal = nh.advertise<HorizontalTelemetry>(kHorizontalTopic, queue);
  if (ch.plate) r.plate = nh.advertise<PlateTelemetry>(kPlateTopic, queue);
  r.scene_info = nh.advertise<SceneInfo>(kSceneTopic, 1, /*latch=*/true);
  r.stream_end = nh.advertise<StreamEnd>(kStreamEndTopic, 1, /*latch=*/true);
}

void SimulatorNode::publish_scene(Replica& r) {
  SceneInfo info = scene_message(r.scene, r.stream->interval());
  info.header.stamp = ros::Time(r.stream->time() + clock_offset_);
  r.scene_info.publish(info);
}

template <class Write>
void SimulatorNode::record(Replica& r, const Write& write) {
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
  const Replica& r = *replicas_.front();
  const auto topic = [](const ros::Publisher& p) { return p ? p.getTopic() : std::string(); };
  const std::string com = topic(r.com);  // .../telemetry/com: the checksums beside it
  return TelemetryBag::Topics{topic(r.scene_info),
                              com,
                              topic(r.horizontal),
                              topic(r.plate),
                              topic(status_pub_),
                              topic(plate_status_pub_),
                              com.substr(0, com.rfind('/') + 1) + "checksum",
                              topic(r.stream_end)};
}

void SimulatorNode::open_bag(Replica& r) {
  if (bag_param_.empty()) return;
  r.bag_path = replica_count_ == 1 ? bag_param_ : core::replica_path(bag_param_, r.index);
  if (core::same_file_path(r.bag_path, summary_file_))
    throw core::ConfigError(pnh_.getNamespace() + "/bag and " + pnh_.getNamespace() + "/summary_file both name " +
                            r.bag_path + ": give each output its own file");
  try {
    r.bag = std::make_unique<TelemetryBag>(r.bag_path, bag_topics(), r.scene, overwrite_, kOverwriteOption);
  } catch (const std::invalid_argument& e) {
    throw core::ConfigError(pnh_.getNamespace() + "/bag = " + e.what());
  }
  ROS_INFO("simulator: recording to %s", std::filesystem::absolute(r.bag_path).c_str());
  SceneInfo info = scene_message(r.scene, r.stream->interval());
  info.header.stamp = ros::Time(r.stream->time() + clock_offset_);
  record(r, [&] { r.bag->write(info); });
}

void SimulatorNode::roll_bag(Replica& r) {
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
    r.bag = std::make_unique<TelemetryBag>(r.bag_path, bag_topics(), r.scene, overwrite_, kOverwriteOption);
  } catch (const std::exception& e) {
    r.bag_failed = true;
    ROS_ERROR("simulator: after the reset: %s; recording stopped, the run goes on", e.what());
    return;
  }
  SceneInfo info = scene_message(r.scene, r.stream->interval());
  info.header.stamp = ros::Time(r.stream->time() + clock_offset_);
  record(r, [&] { r.bag->write(info); });
  ROS_INFO("simulator: reset: the stream so far is in %s, the new one goes to %s", r.bags_closed.back().c_str(),
           r.bag_path.c_str());
}

double SimulatorNode::wall_since(Clock::time_point t0) const {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void SimulatorNode::wait_for_subscribers() {
  if (wait_subscribers_ <= 0) return;
  const auto t0 = Clock::now();
  const auto ready = [&] {
    const auto n = static_cast<uint32_t>(wait_subscribers_);
    for (const auto& r : replicas_)
      if (r->com.getNumSubscribers() < n || (r->horizontal && r->horizontal.getNumSubscribers() < n) ||
          (r->plate && r->plate.getNumSubscribers() < n))
        return false;
    return true;
  };
  while (ros::ok() && !core::stop_requested() && !ready() && wall_since(t0) < wait_timeout_) {
    publish_clock(true);
    ros::spinOnce();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!ready() && !core::stop_requested())
    ROS_WARN("simulator: starting without %d telemetry subscriber(s) after %.0f s", wait_subscribers_, wait_timeout_);
}

void SimulatorNode::start_pipe(Replica& r) {
  // Messages are built and published on the pipe's thread: the engine does not wait for them.
  const double interval = r.stream->interval();
  const core::SampleChannels channels = r.stream->channels();
  r.pipe = std::make_unique<core::BatchPipe>(
      [this, &r, interval, channels](const std::vector<core::Sample>& samples, std::uint64_t first) {
        // No work for topics nobody subscribes to: unless a bag records them, the samples are
        // counted, no message is built.
        const bool listened = r.com.getNumSubscribers() > 0 || (r.plate && r.plate.getNumSubscribers() > 0) ||
                              (r.horizontal && r.horizontal.getNumSubscribers() > 0);
        if (!listened && !r.recording()) return;
        TelemetryBatch b = to_messages(samples, first, interval, channels);
        // Stamps on the clock, which goes on across segments (t_first keeps the segment's time).
        const ros::Duration offset(clock_offset_.load());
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

bool SimulatorNode::step(Replica& r, double due, bool paced) {
  core::SampleStream& stream = *r.stream;
  std::size_t chunk = std::min(samples_per_message_ - r.batch.size(), r.loop_chunk);
  // Paced: the simulated time due now; the samples due by then, and the engine's clock
  // moved on to it between them, so that /clock, the status and the particles move at their
  // wall rates however far apart the samples are.
  if (paced) chunk = static_cast<std::size_t>(std::min<std::uint64_t>(chunk, stream.samples_due_by(due)));
  if (r.batch.empty()) r.batch_first = stream.next_index();
  const auto t0 = Clock::now();
  const std::size_t made = chunk > 0 ? stream.produce(chunk, r.batch) : 0;
  const double took = wall_since(t0);
  if (made > 0 && took > 0.0)
    r.loop_chunk = static_cast<std::size_t>(std::clamp(double(made) / took * kLoopSlice, 1.0, double(kProduceChunk)));
  if (!r.batch.empty()) r.last_sample = r.batch.back();
  const bool caught_up = paced && stream.samples_due_by(due) == 0;
  if (caught_up && !stream.done()) {
    stream.advance_to(due);
    r.last_sample = stream.current();
  }
  if (r.batch.size() >= samples_per_message_ || wall_since(r.last_telemetry) > kTelemetryLatency || stream.done())
    publish_batch(r);
  return caught_up;
}

void SimulatorNode::drive(Replica& r) {
  try {
    auto last_snapshot = Clock::now();
    while (!workers_stop_ && !core::stop_requested() && !r.stream->done()) {
      if (paused_) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        continue;
      }
      // Caught up: nothing is due before the next wall millisecond.
      if (step(r, due_.load(), paced_.load()))
        std::this_thread::sleep_for(std::chrono::duration<double>(kClockPeriodPaced));
      if (wall_since(last_snapshot) >= kSnapshotPeriod) snapshot(r), last_snapshot = Clock::now();
    }
    snapshot(r);
  } catch (const std::exception& e) {  // the other replicas go on; this one ends here
    ROS_ERROR("simulator: replica %d stopped: %s", r.index, e.what());
  }
  r.done = true;
}

void SimulatorNode::start_workers() {
  workers_stop_ = false;
  for (auto& r : replicas_)
    if (r->index > 0) r->worker = std::thread([this, &r] { drive(*r); });
}

void SimulatorNode::stop_workers() {
  workers_stop_ = true;
  for (auto& r : replicas_)
    if (r->worker.joinable()) r->worker.join();
}

bool SimulatorNode::all_done() const {
  for (const auto& r : replicas_)
    if (!(r->index == 0 ? r->stream->done() : r->done.load())) return false;
  return true;
}

int SimulatorNode::run() {
  for (auto& r : replicas_) start_pipe(*r);
  wait_for_subscribers();
  wall_start_ = Clock::now();
  for (auto& r : replicas_) r->last_telemetry = wall_start_;
  last_clock_wall_ = last_status_ = last_states_ = wall_start_ - std::chrono::hours(1);
  last_console_ = wall_start_;
  sim_start_ = lead().time();
  events_start_ = total_events();
  usage_start_ = core::this_thread_usage();
  pace_from_here();
  ROS_INFO("simulator: %s, N = %ld, %gD, %llu samples every %g%s", core::to_string(scene_.boundary.type), scene_.N,
           double(scene_.dimension), static_cast<unsigned long long>(lead().last_index() + 1), lead().interval(),
           replica_count_ > 1 ? (", " + std::to_string(replica_count_) + " replicas").c_str() : "");
  start_workers();
  Replica& r0 = *replicas_.front();
  while (ros::ok() && !core::stop_requested()) {
    ros::spinOnce();
    if (pending_ && !warming_) begin_segment();
    if (warming_) {
      // The new segment's warm-up runs on its own thread: services, knobs, /status go on.
      if (warming_->ready)
        finish_segment();
      else {
        publish_status(false);
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        continue;
      }
    }
    if (all_done() || segment_closed_) {
      // A stream's end is the run's, but one that stopped early after a change (new physics
      // that collapsed, a segment that could not start) ends that segment only: the node waits
      // for the next change.
      const bool early = segment_closed_ || lead().stop_reason() != core::StopReason::None;
      if (!changed_ || !early) break;
      if (!segment_closed_) close_segment();
      publish_status(false);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      continue;
    }
    if (paused_) {
      const auto t0 = Clock::now();
      publish_status(false);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      paused_wall_ += wall_since(t0);
      continue;
    }
    const bool paced = real_time_factor_ > 0.0;
    const double due = paced ? pace_sim_ + real_time_factor_ * wall_since(pace_wall_) : 0.0;
    due_ = due, paced_ = paced;  // for the other replicas' threads
    const auto t0 = Clock::now();
    const bool waiting = lead().done() || step(r0, due, paced);  // caught up, or the others still run
    publish_clock(false);
    publish_status(false);
    publish_states();
    if (waiting) {
      // Wait for the next /clock tick: the engine has nothing due before it.
      const double wait = clock_period_ - wall_since(t0);
      if (wait > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    }
  }
  if (warming_) {  // stopped while a segment warmed up: its warm-up ends at once
    warming_->cancel = true;
    warming_->thread.join();
    warming_.reset();
  }
  stop_workers();  // they end at their stream's end, or now, asked to stop
  for (auto& r : replicas_) {
    publish_batch(*r);
    r->pipe->finish();  // every batch published before the summary counts them
  }
  publish_clock(true);
  publish_status(true);
  for (auto& r : replicas_) {
    if (!segment_closed_) publish_stream_end(*r, core::stop_requested() ? "interrupted" : "");
    record(*r, [&] { r->bag->close(); });  // whole and readable before the summary says so
  }
  const std::string summary = summary_json();
  for (const auto& r : replicas_)
    for (const std::string& note : {core::jammed_note(*r->stream), core::early_stop_note(*r->stream)})
      if (!note.empty()) ROS_WARN("simulator: %s%s", replica_label(*r).c_str(), note.c_str());
  ROS_INFO("simulator: done: %s", summary.c_str());
  write_output_file(summary_file_, summary + "\n");
  // Let the last messages leave and consumers drain before the publishers close. Wall time:
  // this node is the clock, so a sleep in simulated time would never end.
  ros::WallDuration(linger_).sleep();
  if (end_launch_ && !core::stop_requested() && end_parent_launch()) {
    // roslaunch now stops every node, this one too: wait for that, so that it sees a node it
    // is stopping rather than a required one that died.
    const auto t0 = Clock::now();
    while (!core::stop_requested() && wall_since(t0) < kEndLaunchWait)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ros::shutdown();
  return 0;
}

void SimulatorNode::close_segment() {
  stop_workers();
  for (auto& r : replicas_) {
    publish_batch(*r);
    r->pipe->drain();
    publish_stream_end(*r, "");
  }
  segment_closed_ = true;
  ROS_WARN(
      "simulator: segment %u ended after %llu samples (%s): the node stays up; set another value "
      "(rosrun dynamic_reconfigure dynparam set %s/knobs ...) or call %s/reset, or Ctrl-C to end",
      segment_, static_cast<unsigned long long>(lead().next_index()), core::to_string(lead().stop_reason()),
      pnh_.getNamespace().c_str(), pnh_.getNamespace().c_str());
}

std::string SimulatorNode::replica_label(const Replica& r) const {
  return replica_count_ > 1 ? "replica " + std::to_string(r.index) + ": " : "";
}

long long SimulatorNode::total_events() const {
  long long n = 0;
  for (const auto& r : replicas_) n += r->index == 0 ? r->stream->events() : r->events.load();
  return n;
}

std::uint64_t SimulatorNode::total_samples() const {
  std::uint64_t n = 0;
  for (const auto& r : replicas_) n += r->index == 0 ? r->stream->next_index() : r->samples.load();
  return n;
}

void SimulatorNode::publish_stream_end(Replica& r, const std::string& cut_off) {
  const core::StreamEnd end = core::stream_end(*r.stream, cut_off);
  StreamEnd msg = stream_end_message(end);
  msg.header.stamp = ros::Time(std::max(0.0, msg.header.stamp.toSec() + clock_offset_));
  r.stream_end.publish(msg);
  record(r, [&] { r.bag->write(msg); });
  const std::string who = replica_label(r);
  if (end.collapsed)
    ROS_ERROR("simulator: %s%s", who.c_str(),
              core::collapse_refusal(end, "the analyzer's before_collapse:=true").c_str());
  if (end.steady.steady && !*end.steady.steady) ROS_WARN("simulator: %s%s", who.c_str(), end.steady.note.c_str());
}

void SimulatorNode::publish_batch(Replica& r) {
  if (r.batch.empty()) return;
  r.last_telemetry = Clock::now();
  r.pipe->push(r.batch, r.batch_first);  // leaves the batch empty
}

void SimulatorNode::publish_clock(bool force) {
  if (!force && wall_since(last_clock_wall_) < clock_period_) return;
  last_clock_wall_ = Clock::now();
  last_clock_ = std::max(last_clock_, clock_time());  // never back, whatever a segment does
  rosgraph_msgs::Clock c;
  c.clock = ros::Time(last_clock_);
  clock_pub_.publish(c);
}

void SimulatorNode::publish_status(bool force) {
  if (!force && wall_since(last_status_) < status_period_) return;
  last_status_ = Clock::now();
  const double wall = std::max(1e-9, wall_since(wall_start_) - paused_wall_);
  // Merged over the replicas: samples and events summed, collapsed if any did, the energy
  // audit's worst; the time, rate and state are replica 0's (the clock).
  const Replica& r0 = *replicas_.front();
  SimStatus s;
  const double t = std::max(last_clock_, clock_time());  // the clock's: forward across segments
  s.header.stamp = ros::Time(t);
  s.sim_time = t;
  s.segment = segment_;
  s.segment_time = lead().time() - scene_.warmup;
  s.warming_up = warming_ != nullptr;
  s.Z = r0.last_sample.Z;
  s.V_z = r0.last_sample.V_z;
  s.E_K = r0.last_sample.E_K;
  s.real_time_factor = warming_ || segment_closed_ ? 0.0 : (lead().time() - sim_start_) / wall;
  s.events = static_cast<uint64_t>(total_events());
  s.events_per_second = double(total_events() - events_start_) / wall;
  s.energy_residual = lead().energy_residual();
  s.collapsed = lead().collapsed();
  for (const auto& r : replicas_)
    if (r->index > 0) {
      if (std::abs(r->energy_residual.load()) > std::abs(s.energy_residual)) s.energy_residual = r->energy_residual;
      s.collapsed = s.collapsed || r->collapsed;
    }
  s.paused = paused_;
  s.samples = total_samples();
  s.wall_seconds = wall;
  status_pub_.publish(s);
  if (wall_since(last_console_) >= kConsoleSeconds) {  // a pulse for whoever watches the console
    last_console_ = Clock::now();
    const char* state = warming_          ? " (warming up a new segment)"
                        : segment_closed_ ? " (segment ended: waiting for a change)"
                        : paused_         ? " (paused)"
                                          : "";
    ROS_INFO("simulator: t = %.8g, %llu samples%s, real_time_factor %.4g, %.4g events/s%s", s.sim_time,
             static_cast<unsigned long long>(s.samples),
             replica_count_ > 1 ? (" of " + std::to_string(replica_count_) + " replicas").c_str() : "",
             s.real_time_factor, s.events_per_second, state);
  }
  PlateStatus p;
  if (plate_status_pub_) {
    p.header = s.header;
    p.phase = r0.last_sample.plate_phase;
    p.work = r0.last_sample.plate_work;
    const double streamed = r0.last_sample.t - scene_.warmup;
    p.power = streamed > 0.0 ? p.work / streamed : 0.0;
    plate_status_pub_.publish(p);
  }
  Replica& lead_replica = *replicas_.front();  // its bag holds the merged status
  record(lead_replica, [&] { lead_replica.bag->write(s, plate_status_pub_ ? &p : nullptr); });
  updater_.force_update();
}

void SimulatorNode::publish_states() {
  const bool states = particles_pub_.getNumSubscribers() > 0;
  const bool markers = markers_pub_.getNumSubscribers() > 0;
  if ((!states && !markers) || wall_since(last_states_) < states_period_) return;
  last_states_ = Clock::now();
  const core::ParticleStates p = lead().particles();
  const ros::Time stamp(p.t + clock_offset_);
  if (states && scene_.dimension == 2) {
    ParticleStates2D m;
    m.header.stamp = stamp;
    m.width = scene_.width;
    m.x = p.x, m.z = p.z, m.v_x = p.v_x, m.v_z = p.v_z;
    particles_pub_.publish(m);
  } else if (states) {
    ParticleStates1D m;
    m.header.stamp = stamp;
    m.z = p.z, m.v_z = p.v_z;
    particles_pub_.publish(m);
  }
  if (markers) {
    if (!(view_height_ > 0.0)) {
      // Fixed at the first frame, from the gas's own temperature (a plate scene starts far
      // hotter than its steady state, so the scene's initial temperature frames it badly).
      const double E_K = replicas_.front()->last_sample.E_K;
      const double kT = E_K > 0.0 ? 2.0 * E_K / scene_.dimension : scene_.initial_temperature;
      view_height_ = std::max(kT / (scene_.mass * scene_.gravity), scene_.diameter);
    }
    markers_pub_.publish(marker_array(p, stamp));
  }
}

visualization_msgs::MarkerArray SimulatorNode::marker_array(const core::ParticleStates& p,
                                                            const ros::Time& stamp) const {
  // A gas spans a few of its scale heights, ~1e5 d in the Fig. 3 scene, where a sphere of one d
  // is not a pixel: heights are drawn in units of H = k T / (m g), x across the box in units
  // of L (stretched), and each particle at least kMarkerSize of H (the text marker says so), so
  // that the shipped view frames any scene.
  const double H = view_height_;
  const double x_unit = scene_.dimension == 2 ? scene_.width : H;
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
  b.scale.x = 1.2, b.scale.y = 0.2, b.scale.z = kMarkerSize;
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
                scene_.dimension == 2 ? "x across the box (stretched)" : "1D column");
  t.text = text;
  a.markers.push_back(t);
  return a;
}

void SimulatorNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  const double wall = std::max(1e-9, wall_since(wall_start_) - paused_wall_);
  // Replica 0's engine: the others' are read on their own threads (the status merges their counts).
  const double residual = lead().energy_residual();
  const bool jammed = !core::jammed_note(lead()).empty();
  const core::SteadyState steady = lead().steady();  // over the averaging blocks filled so far
  bool collapsed = false;
  for (const auto& r : replicas_) collapsed = collapsed || (r->index == 0 ? lead().collapsed() : r->collapsed.load());
  if (collapsed)
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "inelastic collapse: stopped");
  else if (std::abs(residual) > 1e-9)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "energy audit off");
  else if (jammed)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "nearly jammed: crawling (see tc)");
  else if (steady.steady && !*steady.steady)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "not a steady state (see steady_note)");
  else if (paused_)
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "paused");
  else
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "running");
  status.add("replicas", replica_count_);
  status.add("real_time_factor", (lead().time() - sim_start_) / wall);
  status.add("events_per_second", double(total_events() - events_start_) / wall);
  status.add("energy_residual", residual);
  status.add("collapsed", collapsed);
  status.add("steady", steady.steady ? (*steady.steady ? "true" : "false") : "unknown");
  status.add("steady_note", steady.note);
  if (scene_.dimension == 2)  // 1D reports no jam (resting rods ride)
    status.add("events_per_free_time", lead().recent_events_per_free_time());
  status.add("sim_time", lead().time());
  status.add("samples", total_samples());
}

std::string SimulatorNode::summary_json() const {
  const double wall = std::max(1e-9, wall_since(wall_start_) - paused_wall_);
  std::vector<nlohmann::json> parts;
  std::uint64_t messages = 0;
  for (const auto& r : replicas_) {
    nlohmann::json p = core::stream_summary(*r->stream, wall);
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
  nlohmann::json j = core::merge_summaries(parts);
  if (replica_count_ > 1) {
    bool complete = true;
    nlohmann::json bags = nlohmann::json::array();
    for (const auto& r : replicas_) {
      complete = complete && !r->bag_failed.load();
      if (r->bag) bags.push_back(r->bag_path);
    }
    if (!bags.empty()) j["bags"] = bags, j["bag_complete"] = complete;
  }
  // Rates over the streamed part only (the warm-up ran before the clock started); events of
  // every replica, the simulated time of one.
  j["events_per_wall_second"] = double(total_events() - events_start_) / wall;
  j["real_time_factor"] = (lead().time() - sim_start_) / wall;
  j["telemetry_messages"] = messages;
  j["interrupted"] = core::stop_requested().load();  // a signal or rosnode kill ended the stream
  core::put_engine_usage(j, core::this_thread_usage() - usage_start_, wall);  // run() calls this
  return j.dump();
}

bool SimulatorNode::pause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  res.success = !paused_;
  res.message = paused_ ? "already paused" : "paused";
  if (!paused_)
    ROS_INFO("simulator: paused at t = %.8g (%s/resume goes on)", clock_time(), pnh_.getNamespace().c_str());
  paused_ = true;
  return true;
}

bool SimulatorNode::resume(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  res.success = paused_;
  res.message = paused_ ? "resumed" : "not paused";
  if (paused_) {
    pace_from_here();
    ROS_INFO("simulator: resumed at t = %.8g", clock_time());
  }
  paused_ = false;
  return true;
}

void SimulatorNode::pace_from_here() {
  pace_sim_ = lead().time();
  pace_wall_ = Clock::now();
}

bool SimulatorNode::reset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  // The same scene and seed from the warm-up, as a new segment: sample indices restart at 0
  // (consumers see first_sample go back), the clock goes on. Started by run(), after this
  // answer: the warm-up never runs inside a service call.
  pending_ = std::pair(scene_, false);
  if (warming_) warming_->cancel = true;
  res.success = true;
  res.message = "a new segment from the warm-up (the clock goes on)";
  ROS_INFO("simulator: reset: a new segment from the warm-up, same scene and seed");
  return true;
}

void SimulatorNode::begin_segment() {
  auto [scene, new_scene] = *pending_;
  pending_.reset();
  stop_workers();
  if (!segment_closed_)
    for (auto& r : replicas_) {
      publish_batch(*r);
      r->pipe->drain();  // the old stream's samples leave before the new stream's index 0
      publish_stream_end(*r, new_scene ? "new_scene" : "reset");  // the old stream's end, into its bag
    }
  segment_closed_ = true;  // nothing streams until the new segment is in
  changed_ = true;
  warming_ = std::make_unique<Segment>();
  Segment& seg = *warming_;
  seg.scene = scene;
  seg.new_scene = new_scene;
  seg.started = Clock::now();
  seg.thread = std::thread([this, &seg] {
    try {
      seg.streams = make_streams(seg.scene, &seg.cancel);
    } catch (const std::exception& e) {
      seg.error = e.what();
    }
    seg.ready = true;
  });
  ROS_INFO("simulator: segment %u: warming up (%g time units) on its own thread", segment_ + 1, scene.warmup);
}

void SimulatorNode::finish_segment() {
  warming_->thread.join();
  const std::unique_ptr<Segment> seg = std::move(warming_);
  if (seg->cancel) return;  // superseded (the pending one starts next) or stopped
  if (!seg->error.empty()) {
    ROS_ERROR("simulator: the new segment could not start: %s; the node waits for the next change", seg->error.c_str());
    return;
  }
  adopt_streams(std::move(seg->streams));
  const bool new_scene = seg->new_scene;
  scene_ = seg->scene;
  clock_offset_ = last_clock_ - lead().time();  // the clock goes on from its last tick
  ++segment_;
  segment_closed_ = false;
  for (auto& r : replicas_) {
    if (new_scene) publish_scene(*r);  // the latched scene first: consumers judge the new stream by it
    if (r->recording()) roll_bag(*r);  // the pipe's thread is idle: drained, and nothing new yet
  }
  if (new_scene) view_height_ = 0.0;
  if (seconds_per_cg_ > 0.0) {
    pace_by_physics();
    clock_period_ = real_time_factor_ > 0.0 ? kClockPeriodPaced : kClockPeriodFullSpeed;
  }
  sim_start_ = lead().time();
  events_start_ = total_events();
  usage_start_ = core::this_thread_usage();
  wall_start_ = Clock::now();
  paused_wall_ = 0.0;
  pace_from_here();
  ROS_INFO("simulator: segment %u (%s) streams after a warm-up of %.3g wall s; the clock goes on from t = %.8g%s",
           segment_, new_scene ? "new physics" : "reset",
           std::chrono::duration<double>(wall_start_ - seg->started).count(), last_clock_,
           lead().done() ? ": it ended in its warm-up" : "");
  start_workers();
}

void SimulatorNode::serve_knobs() {
  // Under ~knobs: their values, which the servers write to the parameter server, are then not
  // taken for scene keys by the next node of this name.
  const ros::NodeHandle knobs(pnh_, "knobs");
  const auto serve = [&](auto& server, auto config) {
    using Config = decltype(config);
    server = std::make_unique<dynamic_reconfigure::Server<Config>>(knobs_mutex_, knobs);
    fill_knobs(config);
    server->updateConfig(config);  // the scene's values, not the .cfg defaults
    server->setCallback([this](Config& c, uint32_t level) { on_knobs(c, level); });
  };
  switch (scene_.boundary.type) {
    case core::BoundaryType::VibratingPlate:
      serve(plate_knobs_, PlateKnobsConfig::__getDefault__());
      break;
    case core::BoundaryType::ThermalWall:
      serve(wall_knobs_, WallKnobsConfig::__getDefault__());
      break;
    case core::BoundaryType::Floor:
      serve(floor_knobs_, FloorKnobsConfig::__getDefault__());
      break;
  }
}

template <class Config>
void SimulatorNode::fill_knobs(Config& c) const {
  c.real_time_factor = real_time_factor_;
  c.seconds_per_c_over_g = seconds_per_cg_;
  c.status_rate = 1.0 / status_period_;
  c.restitution = scene_.restitution;
  if constexpr (std::is_same_v<Config, PlateKnobsConfig>)
    c.Gamma = scene_.boundary.Gamma, c.omega = scene_.boundary.omega;
  if constexpr (std::is_same_v<Config, WallKnobsConfig>)
    c.Lambda = scene_.boundary.temperature / (scene_.mass * scene_.gravity * scene_.diameter);
}

core::Scene SimulatorNode::scene_with(const PlateKnobsConfig& c) const {
  core::Scene s = scene_;
  s.restitution = c.restitution;
  s.boundary.Gamma = c.Gamma, s.boundary.omega = c.omega;
  s.boundary.amplitude = c.Gamma * s.gravity / (c.omega * c.omega);
  return s;
}

core::Scene SimulatorNode::scene_with(const WallKnobsConfig& c) const {
  core::Scene s = scene_;
  s.restitution = c.restitution;
  s.boundary.temperature = c.Lambda * s.mass * s.gravity * s.diameter;
  return s;
}

core::Scene SimulatorNode::scene_with(const FloorKnobsConfig& c) const {
  core::Scene s = scene_;
  s.restitution = c.restitution;
  return s;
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
  core::Scene next = scene_with(c);
  const bool physics = core::scene_to_yaml(next) != core::scene_to_yaml(scene_);
  if (physics) {
    try {
      // The scene file's one validator, on the whole scene as it would run.
      next = core::load_scene_yaml(core::scene_to_yaml(next), pnh_.getNamespace() + " knobs");
    } catch (const core::SceneError& e) {
      return refuse(e.what());
    }
  }
  if (c.seconds_per_c_over_g != seconds_per_cg_ && c.seconds_per_c_over_g > 0.0) {
    seconds_per_cg_ = c.seconds_per_c_over_g;  // the physics pace; real_time_factor follows
    pace_by_physics();
    pace_from_here();
  } else if (c.real_time_factor != real_time_factor_ || (c.seconds_per_c_over_g == 0.0 && seconds_per_cg_ > 0.0)) {
    real_time_factor_ = c.real_time_factor;  // a pace of its own: the physics pace lets go
    seconds_per_cg_ = 0.0;
    ROS_INFO("simulator: real_time_factor %g%s", real_time_factor_,
             real_time_factor_ > 0.0 ? "" : " (as fast as possible)");
    pace_from_here();
  }
  clock_period_ = real_time_factor_ > 0.0 ? kClockPeriodPaced : kClockPeriodFullSpeed;
  status_period_ = 1.0 / c.status_rate;
  if (physics) {
    ROS_INFO("simulator: new physics: restitution %.6g, %s %.6g, omega %.6g: a new segment from the warm-up",
             next.restitution, next.boundary.type == core::BoundaryType::ThermalWall ? "k T0" : "Gamma",
             next.boundary.type == core::BoundaryType::ThermalWall ? next.boundary.temperature : next.boundary.Gamma,
             next.boundary.omega);
    pending_ = std::pair(next, true);
    if (warming_) warming_->cancel = true;  // superseded: the newest change warms up next
    scene_ = next;                          // what the knobs show from now on
  }
  fill_knobs(c);
}

}  // namespace granular_langevin::ros_wrappers
