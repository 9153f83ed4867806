#include "granular_langevin/ros/bag_io.hpp"

#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <filesystem>
#include <functional>
#include <sstream>
#include <stdexcept>

#include <chrono>

#include "granular_langevin/core/batch_pipe.hpp"
#include "granular_langevin/core/output_file.hpp"
#include "granular_langevin/core/sample_stream.hpp"
#include "granular_langevin/core/thread_usage.hpp"
#include "granular_langevin/ros/telemetry.hpp"

namespace granular_langevin::ros_wrappers {

TelemetryBag::Topics TelemetryBag::at_root() {
  const std::string root = "/";
  return Topics{root + kSceneTopic, root + kComTopic, root + kHorizontalTopic,
                root + kPlateTopic, root + kStatusTopic, root + kPlateStatusTopic};
}

namespace {

// A bag the disk cannot hold fails mid-run (the recording stops; README): refuse it up front.
// Z, V_z, E_K, and E_K_x in 2D, plate phase and work with a plate, 8 bytes each a sample.
void check_room(const std::string& path, const core::Scene& scene) {
  const double channels = 3 + (scene.dimension == 2 ? 1 : 0) +
                          (scene.boundary.type == core::BoundaryType::VibratingPlate ? 2 : 0);
  const double samples = double(core::SampleStream::samples_of(scene));
  const double bytes = 8.0 * channels * samples;  // [byte]
  std::error_code error;
  const std::filesystem::path parent = std::filesystem::absolute(path).parent_path();
  const std::filesystem::space_info room = std::filesystem::space(parent, error);
  if (error || bytes <= double(room.available)) return;  // unknown: let the write tell
  std::ostringstream os;
  os << path << ": the run streams " << samples << " samples, " << bytes / 1e9
     << " GB of telemetry, and that disk has " << double(room.available) / 1e9
     << " GB free (a shorter duration or a longer sample_interval streams less)";
  throw std::invalid_argument(os.str());
}

// rosbag refuses message times below ros::TIME_MIN (1 ns), and a scene with warmup 0 stamps its
// first messages at t = 0 (`simulate --bag` of one failed with "Tried to insert a message with
// time less than ros::TIME_MIN"). The header stamps keep the simulated time.
ros::Time bag_time(const ros::Time& stamp) { return std::max(stamp, ros::TIME_MIN); }

}  // namespace

TelemetryBag::TelemetryBag(const std::string& path, Topics topics, const core::Scene& scene, bool overwrite,
                           const std::string& overwrite_option)
    : bag_(std::make_unique<rosbag::Bag>()), topics_(std::move(topics)), path_(path) {
  // Everything that can refuse the run before the file is touched: an existing bag is never
  // truncated by a run that does not start.
  core::SampleStream::require_memory(scene);
  check_room(path, scene);
  core::create_new_file(path, overwrite, overwrite_option);  // O_EXCL | O_NOFOLLOW: rosbag then opens that file
  try {
    bag_->open(path, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    (void)bag_.release();  // a half-opened bag: let go (see the member's comment)
    throw std::invalid_argument(path + ": cannot write a bag there (" + e.what() + ")");
  }
}

template <class Write>
void TelemetryBag::guard_locked(const Write& write) {
  if (!error_.empty()) throw rosbag::BagException("recording stopped after an earlier failure: " + error_);
  try {
    write();
  } catch (const rosbag::BagException& e) {
    // The file keeps its closed chunks; the one being written and the index are lost. Nothing
    // more goes in (a later write would land after a hole), and the bag is let go, not closed.
    error_ = e.what();
    (void)bag_.release();
    throw;
  }
}


rosbag::Bag& TelemetryBag::open_bag() {
  if (!bag_) throw rosbag::BagException("the bag is closed");
  return *bag_;
}

void TelemetryBag::write(const SceneInfo& scene) {
  const std::lock_guard<std::mutex> lock(mutex_);
  guard_locked([&] {
    rosbag::Bag& bag = open_bag();
    bag.setChunkThreshold(0);  // its own chunk, closed at once: the scene is on disk from the start
    bag.write(topics_.scene, bag_time(scene.header.stamp), scene);
    bag.setChunkThreshold(kChunkBytes);
  });
}

void TelemetryBag::write(const TelemetryBatch& b) {
  const std::lock_guard<std::mutex> lock(mutex_);
  guard_locked([&] {
    flush_status_locked();
    rosbag::Bag& bag = open_bag();
    const ros::Time t = bag_time(b.com.header.stamp);
    // The batch's last message closes the chunk: a chunk is what `rosbag reindex` recovers, so
    // every batch counted as written is whole in the file, whatever happens to the process or
    // the disk after it.
    const auto last = [&](bool is_last) { bag.setChunkThreshold(is_last ? 0 : kChunkBytes); };
    last(!b.horizontal && !b.plate);
    bag.write(topics_.com, t, b.com);
    if (b.horizontal) {
      last(!b.plate);
      bag.write(topics_.horizontal, t, *b.horizontal);
    }
    if (b.plate) {
      last(true);
      bag.write(topics_.plate, t, *b.plate);
    }
    bag.setChunkThreshold(kChunkBytes);
  });
  ++telemetry_messages_;
  written_samples_ += b.com.Z.size();
}

void TelemetryBag::write(const SimStatus& status, const PlateStatus* plate) {
  bool full = false;
  {
    const std::lock_guard<std::mutex> lock(pending_mutex_);
    pending_.push_back(Status{status, plate ? std::optional<PlateStatus>(*plate) : std::nullopt});
    full = pending_.size() >= kMaxPending;
  }
  if (full) {
    const std::lock_guard<std::mutex> lock(mutex_);
    guard_locked([&] { flush_status_locked(); });
  }
}

void TelemetryBag::flush_status_locked() {
  std::vector<Status> queued;
  {
    const std::lock_guard<std::mutex> lock(pending_mutex_);
    queued.swap(pending_);
  }
  for (const Status& s : queued) {
    open_bag().write(topics_.status, bag_time(s.sim.header.stamp), s.sim);
    if (s.plate) open_bag().write(topics_.plate_status, bag_time(s.plate->header.stamp), *s.plate);
  }
}

void TelemetryBag::close_locked() {
  if (!bag_) return;
  guard_locked([&] {
    flush_status_locked();
    bag_->close();
  });
  bag_.reset();
}

std::string TelemetryBag::error() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

void TelemetryBag::close() {
  const std::lock_guard<std::mutex> lock(mutex_);
  close_locked();
}

TelemetryBag::~TelemetryBag() {
  const std::lock_guard<std::mutex> lock(mutex_);
  try {
    close_locked();
  } catch (const rosbag::BagException&) {
    // Already reported by the write that failed; the bag keeps what was written.
  }
}

nlohmann::json write_bag(const core::Scene& scene, const std::string& path,
                         std::size_t samples_per_message, const std::atomic<bool>& stop,
                         std::string* early_stop, std::string* jammed, bool overwrite) {
  const auto wall0 = std::chrono::steady_clock::now();
  const core::ThreadUsage usage0 = core::this_thread_usage();
  // Opened before the warm-up: a bad path (or a disk too small) fails at once.
  require_ros_time(scene);
  TelemetryBag bag(path, TelemetryBag::at_root(), scene, overwrite);
  core::SampleStream stream(scene, &stop);  // a stop during the warm-up ends it
  {
    SceneInfo info = scene_message(scene, stream.interval());
    info.header.stamp = ros::Time(stream.time());
    bag.write(info);
  }
  {
    // Messages are serialised and written on the pipe's thread while the engine runs on.
    const double interval = stream.interval();
    const core::SampleChannels channels = stream.channels();
    // A write that fails (disk full) stops the stream; the summary is still printed, and counts
    // only the batches whole in the bag.
    std::atomic<bool> failed{false};
    core::BatchPipe pipe([&](const std::vector<core::Sample>& samples, std::uint64_t first) {
      if (failed.load()) return;
      try {
        bag.write(to_messages(samples, first, interval, channels));
      } catch (const rosbag::BagException&) {
        failed = true;
      }
    });
    std::vector<core::Sample> batch;
    while (!stream.done() && !stop.load() && !failed.load()) {
      const std::uint64_t first = stream.next_index();
      if (stream.produce(samples_per_message, batch) == 0) break;
      pipe.push(batch, first);
    }
    pipe.finish();
  }
  try {
    bag.close();
  } catch (const rosbag::BagException&) {  // the index did not fit: error() says so below
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  nlohmann::json j = core::stream_summary(stream, wall);
  core::put_engine_usage(j, core::this_thread_usage() - usage0, wall);
  j["bag"] = path;
  j["messages"] = bag.telemetry_messages();
  j["bag_samples"] = bag.written_samples();  // whole in the bag, each batch in a closed chunk
  j["bag_complete"] = bag.error().empty();
  if (!bag.error().empty()) j["bag_error"] = bag.error();
  j["interrupted"] = stop.load();
  if (early_stop) *early_stop = core::early_stop_note(stream);
  if (jammed) *jammed = core::jammed_note(stream);
  return j;
}

analysis::SampleRecord read_bag(const std::string& path) {
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    // A bag cut short (its writer killed) has no index: rosbag reindex rebuilds it from the chunks.
    throw std::runtime_error(path + ": cannot read the bag (" + e.what() +
                             "); if its writer was cut short, `rosbag reindex " + path +
                             "` recovers what was written");
  }
  const std::string root = "/";
  const std::vector<std::string> topics = {root + kSceneTopic, root + kComTopic, root + kPlateTopic,
                                           root + kHorizontalTopic};
  rosbag::View view(bag, rosbag::TopicQuery(topics));
  analysis::SampleRecord record;
  {
    // Reserve from the telemetry message count and the first batch's length: no regrowth copies.
    rosbag::View com_view(bag, rosbag::TopicQuery(topics[1]));
    std::size_t per_message = 0;
    for (const rosbag::MessageInstance& m : com_view) {
      if (const auto c = m.instantiate<ComTelemetry>()) per_message = c->Z.size();
      break;
    }
    // The scene decides which side channels exist; read it first.
    rosbag::View scene_view(bag, rosbag::TopicQuery(topics[0]));
    for (const rosbag::MessageInstance& m : scene_view) {
      if (const auto s = m.instantiate<SceneInfo>()) {
        try {
          record.set_scene(scene_from_message(*s));
        } catch (const core::SceneError&) {}  // reported below, in order
      }
      break;
    }
    record.reserve(com_view.size() * per_message);
  }
  bool scene = false;
  std::size_t com = 0;
  for (const rosbag::MessageInstance& m : view) {
    const std::string& topic = m.getTopic();
    const auto expect = [&](const std::string& type) {
      if (m.getDataType() != type)
        throw std::runtime_error(path + ": " + topic + " carries " + m.getDataType() +
                                 ", expected " + type);
    };
    try {
      if (topic == topics[0]) {
        expect(ros::message_traits::datatype<SceneInfo>());
        record.set_scene(scene_from_message(*m.instantiate<SceneInfo>()));
        scene = true;
      } else if (topic == topics[1]) {
        expect(ros::message_traits::datatype<ComTelemetry>());
        feed(record, *m.instantiate<ComTelemetry>());
        ++com;
      } else if (topic == topics[2]) {
        expect(ros::message_traits::datatype<PlateTelemetry>());
        feed(record, *m.instantiate<PlateTelemetry>());
      } else {
        expect(ros::message_traits::datatype<HorizontalTelemetry>());
        feed(record, *m.instantiate<HorizontalTelemetry>());
      }
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(path + ": bad sample at bag time " + std::to_string(m.getTime().toSec()) +
                               ": " + e.what());
    } catch (const core::SceneError& e) {
      throw std::runtime_error(path + ": the scene in the bag does not validate: " + e.what());
    }
  }
  if (com == 0 && scene)  // e.g. a run stopped (collapse, resolution) before its first sample
    throw std::runtime_error(path + ": a scene but no " + topics[1] +
                             " messages: the run stopped before its first sample (see its summary)");
  if (com == 0) throw std::runtime_error(path + ": no " + topics[1] + " messages (not a telemetry bag?)");
  if (!scene) throw std::runtime_error(path + ": no " + topics[0] + " message: the scene is unknown");
  return record;
}

analysis::RecordAnalysis analyze_bags(const std::vector<std::string>& paths,
                                      const analysis::AnalysisOptions& options) {
  if (paths.empty()) throw std::invalid_argument("no bags");
  if (paths.size() == 1) return analysis::analyze_record(read_bag(paths.front()), options);  // read once
  return analysis::analyze_replicas(
      [&](const std::function<void(const analysis::SampleRecord&)>& use) {
        for (const std::string& p : paths) use(read_bag(p));  // one record in memory at a time
      },
      options);
}

}  // namespace granular_langevin::ros_wrappers
