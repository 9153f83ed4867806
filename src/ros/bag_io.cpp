#include "granular_langevin/ros/bag_io.hpp"

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <zlib.h>

#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include <chrono>

#include "granular_langevin/core/measure/sample_stream.hpp"
#include "granular_langevin/core/platform/batch_pipe.hpp"
#include "granular_langevin/core/platform/output_file.hpp"
#include "granular_langevin/core/platform/thread_usage.hpp"
#include "granular_langevin/ros/bag_structure.hpp"
#include "granular_langevin/ros/telemetry.hpp"

namespace granular_langevin::ros_wrappers {

TelemetryBag::Topics TelemetryBag::at_root() {
  const std::string root = "/";
  return Topics{root + kSceneTopic,  root + kComTopic,         root + kHorizontalTopic, root + kPlateTopic,
                root + kStatusTopic, root + kPlateStatusTopic, root + kChecksumTopic,   root + kStreamEndTopic};
}

namespace {

// zlib's CRC-32 of what a telemetry message says (its indices, times and values, not its
// header), computed the same way by the writer and the reader, with no copy of the batch.
uLong crc_of(uLong crc, const void* p, std::size_t bytes) {
  return crc32(crc, static_cast<const Bytef*>(p), static_cast<uInt>(bytes));
}
uLong crc_of(uLong crc, const std::vector<double>& x) { return crc_of(crc, x.data(), 8 * x.size()); }

std::uint32_t checksum_of(const ComTelemetry& m) {
  uLong c = crc_of(0L, &m.first_sample, 8);
  c = crc_of(crc_of(c, &m.t_first, 8), &m.sample_interval, 8);
  return static_cast<std::uint32_t>(crc_of(crc_of(crc_of(c, m.Z), m.V_z), m.E_K));
}
std::uint32_t checksum_of(const PlateTelemetry& m) {
  return static_cast<std::uint32_t>(crc_of(crc_of(crc_of(0L, &m.first_sample, 8), m.phase), m.work));
}
std::uint32_t checksum_of(const HorizontalTelemetry& m) {
  return static_cast<std::uint32_t>(crc_of(crc_of(0L, &m.first_sample, 8), m.E_K_x));
}
// The scene's: its YAML text and sample interval, what every estimate is scaled by.
std::uint32_t checksum_of(const SceneInfo& m) {
  return static_cast<std::uint32_t>(crc_of(crc_of(0L, m.yaml.data(), m.yaml.size()), &m.sample_interval, 8));
}
// The checksum message of the scene rides the batches' topic under this first_sample, which no
// batch has (streams hold at most 2^53 samples): older readers see one more checksum, older
// bags simply have none.
constexpr std::uint64_t kSceneChecksumIndex = ~std::uint64_t(0);

// A bag the disk cannot hold fails mid-run (the recording stops there): refuse it up front.
// Z, V_z, E_K, and E_K_x in 2D and 3D, plate phase and work with a plate, 8 bytes each a sample.
void check_room(const std::string& path, const core::Scene& scene) {
  const double channels =
      3 + (scene.dimension >= 2 ? 1 : 0) + (scene.boundary.type == core::BoundaryType::VibratingPlate ? 2 : 0);
  const double samples = double(core::SampleStream::samples_of(scene));
  const double bytes = 8.0 * channels * samples;  // [byte]
  std::error_code error;
  const std::filesystem::path parent = std::filesystem::absolute(path).parent_path();
  const std::filesystem::space_info room = std::filesystem::space(parent, error);
  if (error || bytes <= double(room.available)) return;  // unknown: let the write tell
  std::ostringstream os;
  os << path << ": the run streams " << samples << " samples, " << bytes / 1e9 << " GB of telemetry, and that disk has "
     << double(room.available) / 1e9 << " GB free (a shorter duration or a longer sample_interval streams less)";
  throw std::invalid_argument(os.str());
}

// rosbag refuses message times below ros::TIME_MIN (1 ns), and a scene with warmup 0 stamps its
// first messages at t = 0 (`simulate --bag` of one failed with "Tried to insert a message with
// time less than ros::TIME_MIN"). The header stamps keep the simulated time.
ros::Time bag_time(const ros::Time& stamp) { return std::max(stamp, ros::TIME_MIN); }

// Walks a serialized message of ours: every string and array length must fit in the bytes
// that are left, and the message must end where its record does. A damaged length field is so
// named, instead of allocating gigabytes (a flipped byte asked for 2-8 GB) before the
// deserializer notices.
class LayoutCheck {
 public:
  LayoutCheck(const std::uint8_t* p, std::size_t n) : p_(p), left_(n) {}
  void skip(std::uint64_t n) {
    if (n > left_)
      ok_ = false, left_ = 0;
    else
      p_ += n, left_ -= n;
  }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    if (left_ >= 4) std::memcpy(&v, p_, 4);
    skip(4);
    return v;
  }
  void header() { skip(4 + 8), skip(u32()); }  // seq, stamp, frame_id
  void doubles() { skip(8ull * u32()); }       // float64[]
  bool whole() const { return ok_ && left_ == 0; }

 private:
  const std::uint8_t* p_;
  std::size_t left_;
  bool ok_ = true;
};

bool laid_out(const std::string& type, const std::vector<std::uint8_t>& raw) {
  LayoutCheck c(raw.data(), raw.size());
  c.header();
  if (type == ros::message_traits::datatype<ComTelemetry>()) {
    c.skip(8 + 8 + 8), c.doubles(), c.doubles(), c.doubles();
  } else if (type == ros::message_traits::datatype<PlateTelemetry>()) {
    c.skip(8), c.doubles(), c.doubles();
  } else if (type == ros::message_traits::datatype<HorizontalTelemetry>()) {
    c.skip(8), c.doubles();
  } else if (type == ros::message_traits::datatype<SceneInfo>()) {
    c.skip(c.u32()), c.skip(1 + 4 + 8 + 8);
  } else if (type == ros::message_traits::datatype<BatchChecksum>()) {
    c.skip(8 + 4 + 4 + 4);
  } else if (type == ros::message_traits::datatype<StreamEnd>()) {
    c.skip(c.u32()), c.skip(1 + 1 + 8), c.skip(c.u32()), c.skip(1), c.skip(c.u32());
  } else {
    return false;  // not one of ours
  }
  return c.whole();
}

// The message, deserialized from its checked bytes (one read of the record, as instantiate).
std::string damaged(const std::string& path, const rosbag::MessageInstance& m, const std::string& what) {
  return path + ": damaged message on " + m.getTopic() + " at bag time " + std::to_string(m.getTime().toSec()) + ": " +
         what;
}

// The message, deserialized from its checked bytes (one read of the record, as instantiate).
template <class Msg>
Msg checked_message(const rosbag::MessageInstance& m, const std::string& path) {
  thread_local std::vector<std::uint8_t> raw;  // reused: a batch is a megabyte or more
  raw.resize(m.size());
  ros::serialization::OStream out(raw.data(), static_cast<std::uint32_t>(raw.size()));
  m.write(out);
  if (!laid_out(m.getDataType(), raw))
    throw std::runtime_error(damaged(path, m, "its lengths do not fit its " + std::to_string(raw.size()) + " bytes"));
  Msg msg;
  ros::serialization::IStream in(raw.data(), static_cast<std::uint32_t>(raw.size()));
  ros::serialization::deserialize(in, msg);
  return msg;
}

// The batch checksums a bag carries (none in bags written before they were), by first_sample.
std::map<std::uint64_t, BatchChecksum> read_checksums(rosbag::Bag& bag, const std::string& topic,
                                                      const std::string& path) {
  std::map<std::uint64_t, BatchChecksum> sums;
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  for (const rosbag::MessageInstance& m : view) {
    if (m.getDataType() != ros::message_traits::datatype<BatchChecksum>())
      throw std::runtime_error(path + ": " + topic + " carries " + m.getDataType());
    const BatchChecksum c = checked_message<BatchChecksum>(m, path);
    sums[c.first_sample] = c;
  }
  return sums;
}

// A telemetry message against its batch's checksum (`field` picks the channel's).
void verify(const std::map<std::uint64_t, BatchChecksum>& sums, std::uint64_t first, std::uint32_t crc,
            std::uint32_t BatchChecksum::*field, const std::string& path, const rosbag::MessageInstance& m) {
  if (sums.empty()) return;  // an older bag: nothing to check against
  const auto it = sums.find(first);
  if (it == sums.end())
    throw std::runtime_error(damaged(path, m, "no checksum for a batch at first_sample " + std::to_string(first)));
  if (it->second.*field != crc)
    throw std::runtime_error(
        damaged(path, m, "the batch at first_sample " + std::to_string(first) + " does not match its checksum"));
}

}  // namespace

namespace {
// rosbag loads its encryptor plugin through class_loader on open and drops it on destruction,
// and that is not thread-safe: two bags opened at once (simulate --replicas --bag) failed with
// "Could not create object of class type rosbag::NoEncryptor".
std::mutex rosbag_plugins;
}  // namespace

TelemetryBag::TelemetryBag(const std::string& path, Topics topics, const core::Scene& scene, bool overwrite,
                           const std::string& overwrite_option)
    : topics_(std::move(topics)), path_(path) {
  // Everything that can refuse the run before the file is touched: an existing bag is never
  // truncated by a run that does not start.
  core::SampleStream::require_memory(scene);
  check_room(path, scene);
  core::create_new_file(path, overwrite, overwrite_option);  // O_EXCL | O_NOFOLLOW: rosbag then opens that file
  try {
    const std::lock_guard<std::mutex> plugins(rosbag_plugins);
    bag_ = std::make_unique<rosbag::Bag>();  // its plugin loader too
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
    BatchChecksum sum;
    sum.header = scene.header;
    sum.first_sample = kSceneChecksumIndex;
    sum.com = checksum_of(scene);
    bag.write(topics_.checksum, bag_time(scene.header.stamp), sum);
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
    // The checksums come last, in the same chunk: a batch and its checksum are recovered together.
    bag.setChunkThreshold(kChunkBytes);
    BatchChecksum sums;
    sums.header = b.com.header;
    sums.first_sample = b.com.first_sample;
    sums.com = checksum_of(b.com);
    bag.write(topics_.com, t, b.com);
    if (b.horizontal) {
      sums.horizontal = checksum_of(*b.horizontal);
      bag.write(topics_.horizontal, t, *b.horizontal);
    }
    if (b.plate) {
      sums.plate = checksum_of(*b.plate);
      bag.write(topics_.plate, t, *b.plate);
    }
    bag.setChunkThreshold(0);
    bag.write(topics_.checksum, t, sums);
    bag.setChunkThreshold(kChunkBytes);
  });
  ++telemetry_messages_;
  written_samples_ += b.com.Z.size();
}

void TelemetryBag::write(const StreamEnd& end) {
  const std::lock_guard<std::mutex> lock(mutex_);
  guard_locked([&] {
    flush_status_locked();
    rosbag::Bag& bag = open_bag();
    bag.setChunkThreshold(0);  // its own chunk: on disk before the index is
    bag.write(topics_.stream_end, bag_time(end.header.stamp), end);
    bag.setChunkThreshold(kChunkBytes);
  });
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
  const std::lock_guard<std::mutex> plugins(rosbag_plugins);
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

namespace {
constexpr double kBatchSeconds = 1.0;  // the oldest a batch of simulate --bag gets [wall s]
bool failed_write(const TelemetryBag& bag) { return !bag.error().empty(); }
}  // namespace

nlohmann::json write_bag(const core::Scene& scene, const std::string& path, std::size_t samples_per_message,
                         const std::atomic<bool>& stop, std::string* early_stop, std::string* jammed, bool overwrite,
                         core::StreamSummary* summary) {
  const auto wall0 = std::chrono::steady_clock::now();
  const core::ThreadUsage usage0 = core::this_thread_usage();
  // Opened before the warm-up: a bad path (or a disk too small) fails at once.
  require_ros_time(scene);
  TelemetryBag bag(path, TelemetryBag::at_root(), scene, overwrite);
  std::atomic<bool> failed{false};          // a bag write failed (disk full): the stream stops
  core::SampleStream stream(scene, &stop);  // a stop during the warm-up ends it
  stream.watch(&stop, &failed);             // and one while a sample is long in coming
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
    core::BatchPipe pipe([&](const std::vector<core::Sample>& samples, std::uint64_t first) {
      if (failed.load()) return;
      try {
        bag.write(to_messages(samples, first, interval, channels));
      } catch (const rosbag::BagException&) {
        failed = true;
      }
    });
    // A batch goes to the bag when full or kBatchSeconds old, so that a kill or a full disk
    // loses at most that much of a slow scene (thermal_2d_fig7 makes ~170 samples a wall second:
    // a full batch of 65536 took minutes). The samples are the same whatever the batches.
    std::vector<core::Sample> batch;
    std::uint64_t first = stream.next_index();
    auto started = std::chrono::steady_clock::now();
    std::size_t slice = 1;  // samples per produce call, grown to ~0.1 wall s of them
    while (!stream.done() && !stop.load() && !failed.load()) {
      const auto t0 = std::chrono::steady_clock::now();
      const std::size_t made = stream.produce(std::min(slice, samples_per_message - batch.size()), batch);
      const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      slice = took < 0.05 ? std::min(slice * 2, samples_per_message) : std::max<std::size_t>(1, slice / 2);
      const double age = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      if (!batch.empty() && (batch.size() >= samples_per_message || age > kBatchSeconds || made == 0)) {
        pipe.push(batch, first);
        first = stream.next_index();
        started = std::chrono::steady_clock::now();
      }
      if (made == 0) break;
    }
    if (!batch.empty()) pipe.push(batch, first);
    pipe.finish();
  }
  try {
    if (!failed_write(bag)) bag.write(stream_end_message(core::stream_end(stream, stop.load() ? "interrupted" : "")));
    bag.close();
  } catch (const rosbag::BagException&) {  // the index did not fit: error() says so below
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const core::StreamSummary typed = core::stream_summary(stream, wall);
  if (summary) *summary = typed;
  nlohmann::json j = core::to_json(typed);
  core::put_engine_usage(j, core::this_thread_usage() - usage0, wall);
  j["bag"] = path;
  j["bag_messages"] = bag.telemetry_messages();
  j["bag_samples"] = bag.written_samples();  // whole in the bag, each batch in a closed chunk
  j["bag_complete"] = bag.error().empty();
  if (!bag.error().empty()) j["bag_error"] = bag.error();
  j["interrupted"] = stop.load();
  if (early_stop) *early_stop = core::early_stop_note(stream);
  if (jammed) *jammed = core::jammed_note(stream);
  return j;
}

namespace {
// The namespace of the one suite a bag holds: "/" for the plain topics, "/NAME/" for a suite
// recorded under ns:=NAME (its topics all under it). Several suites: refused, naming them.
std::string suite_root(rosbag::Bag& bag, const std::string& path) {
  std::set<std::string> roots;
  rosbag::View all(bag);
  for (const rosbag::ConnectionInfo* c : all.getConnections()) {
    const std::string& t = c->topic;
    const std::string tail = std::string("/") + kSceneTopic;
    if (t.size() >= tail.size() && t.compare(t.size() - tail.size(), tail.size(), tail) == 0 &&
        t.find("/" + std::string(kReplicaPrefix)) == std::string::npos)
      roots.insert(t.substr(0, t.size() - tail.size() + 1));
  }
  if (roots.size() <= 1 || roots.count("/")) return roots.empty() || roots.count("/") ? "/" : *roots.begin();
  std::string names;
  for (const std::string& r : roots) names += " " + r;
  throw std::runtime_error(path + ": holds the scenes of several suites (" + names.substr(1) +
                           "): one suite a bag, as the launch files record it");
}
}  // namespace

analysis::SampleRecord read_bag(const std::string& path, const analysis::AnalysisOptions& options,
                                std::shared_ptr<analysis::SegmentPlan> plan, bool leads) {
  // Opening a FIFO would wait for a writer, and a device is no recording: neither is opened.
  if (core::exists_not_regular(path))
    throw std::runtime_error(path + ": is not a regular file (a directory, FIFO, device or socket), so not a bag");
  check_bag_structure(path);  // rosbag trusts what it finds, and aborts on a damaged length
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    // A bag cut short (its writer killed) has no index: rosbag reindex rebuilds it from the chunks.
    throw std::runtime_error(path + ": cannot read the bag (" + e.what() +
                             "); if its writer was cut short, `rosbag reindex " + path + "` recovers what was written");
  }
  const std::string root = suite_root(bag, path);
  const std::vector<std::string> topics = {root + kSceneTopic, root + kComTopic, root + kPlateTopic,
                                           root + kHorizontalTopic};
  std::map<std::uint64_t, BatchChecksum> sums = read_checksums(bag, root + kChecksumTopic, path);
  std::optional<std::uint32_t> scene_sum;  // none in bags written before scenes had one
  if (const auto it = sums.find(kSceneChecksumIndex); it != sums.end()) scene_sum = it->second.com, sums.erase(it);
  rosbag::View view(bag, rosbag::TopicQuery(topics));
  analysis::SampleRecord record;
  record.configure(options, std::move(plan), leads);
  {
    // The scene decides which side channels exist; read it first.
    rosbag::View scene_view(bag, rosbag::TopicQuery(topics[0]));
    for (const rosbag::MessageInstance& m : scene_view) {
      if (m.getDataType() == ros::message_traits::datatype<SceneInfo>()) {
        try {
          record.set_scene(scene_from_message(checked_message<SceneInfo>(m, path)));
        } catch (const core::SceneError&) {
        }  // reported below, in order
      }
      break;
    }
  }
  bool scene = false;
  std::size_t com = 0;
  // A recording cut short (kill -9) and reindexed can end in batches whose checksums were never
  // written: past the last checksum they are an unverified tail, counted and left out; a
  // checksum missing before it is damage.
  const std::uint64_t last_verified = sums.empty() ? 0 : sums.rbegin()->first;
  const auto unverified = [&](std::uint64_t first) { return !sums.empty() && first > last_verified; };
  for (const rosbag::MessageInstance& m : view) {
    const std::string& topic = m.getTopic();
    const auto expect = [&](const std::string& type) {
      if (m.getDataType() != type)
        throw std::runtime_error(path + ": " + topic + " carries " + m.getDataType() + ", expected " + type);
    };
    try {
      if (topic == topics[0]) {
        expect(ros::message_traits::datatype<SceneInfo>());
        const SceneInfo info = checked_message<SceneInfo>(m, path);
        // An edited scene rescales every estimate (mass, N, g) without a sample changing.
        if (scene_sum && checksum_of(info) != *scene_sum)
          throw std::runtime_error(damaged(path, m, "the scene does not match its checksum (edited or damaged)"));
        record.set_scene(scene_from_message(info));
        scene = true;
      } else if (topic == topics[1]) {
        expect(ros::message_traits::datatype<ComTelemetry>());
        const ComTelemetry c = checked_message<ComTelemetry>(m, path);
        if (unverified(c.first_sample)) {
          record.unverified_samples += c.Z.size();
          continue;
        }
        verify(sums, c.first_sample, checksum_of(c), &BatchChecksum::com, path, m);
        feed(record, c);
        ++com;
      } else if (topic == topics[2]) {
        expect(ros::message_traits::datatype<PlateTelemetry>());
        const PlateTelemetry p = checked_message<PlateTelemetry>(m, path);
        if (unverified(p.first_sample)) continue;
        verify(sums, p.first_sample, checksum_of(p), &BatchChecksum::plate, path, m);
        feed(record, p);
      } else {
        expect(ros::message_traits::datatype<HorizontalTelemetry>());
        const HorizontalTelemetry h = checked_message<HorizontalTelemetry>(m, path);
        if (unverified(h.first_sample)) continue;
        verify(sums, h.first_sample, checksum_of(h), &BatchChecksum::horizontal, path, m);
        feed(record, h);
      }
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(path + ": bad sample at bag time " + std::to_string(m.getTime().toSec()) + ": " +
                               e.what());
    } catch (const core::SceneError& e) {
      throw std::runtime_error(path + ": the scene in the bag does not validate: " + e.what());
    }
  }
  record.flush();  // batches held for ones before them that never came: gaps now
  {
    rosbag::View ends(bag, rosbag::TopicQuery(root + kStreamEndTopic));
    for (const rosbag::MessageInstance& m : ends) {  // older bags have none
      if (m.getDataType() != ros::message_traits::datatype<StreamEnd>())
        throw std::runtime_error(path + ": " + m.getTopic() + " carries " + m.getDataType());
      record.end = stream_end_from_message(checked_message<StreamEnd>(m, path));
      // Its count is the producer's; fewer than the bag holds is not this stream's end.
      if (record.end->samples < record.com_end())
        throw std::runtime_error(damaged(path, m,
                                         "the stream's end counts " + std::to_string(record.end->samples) +
                                             " samples, fewer than the bag's " + std::to_string(record.com_end())));
    }
  }
  if (com == 0 && scene)  // e.g. a run stopped (collapse, resolution) before its first sample
    throw std::runtime_error(path + ": a scene but no " + topics[1] +
                             " messages: the run stopped before its first sample (see its summary)");
  if (com == 0) throw std::runtime_error(path + ": no " + topics[1] + " messages (not a telemetry bag?)");
  if (!scene) throw std::runtime_error(path + ": no " + topics[0] + " message: the scene is unknown");
  return record;
}

analysis::RecordAnalysis analyze_bags(const std::vector<std::string>& paths, const analysis::AnalysisOptions& options) {
  if (paths.empty()) throw std::invalid_argument("no bags");
  // Read one after another, each into its stream's accumulators: the first bag decides the
  // segment length they share.
  const auto plan = std::make_shared<analysis::SegmentPlan>();
  std::vector<analysis::SampleRecord> records;
  for (std::size_t k = 0; k < paths.size(); ++k) {
    records.push_back(read_bag(paths[k], options, plan, k == 0));
    if (k > 0 && analysis::replica_identity(records[k].scene()) != analysis::replica_identity(records[0].scene()))
      throw std::invalid_argument(paths[k] + ": not a replica of " + paths[0] +
                                  "'s scene (replicas differ in their seed and length only)");
  }
  return analysis::analyze_replicas(records, options);
}

}  // namespace granular_langevin::ros_wrappers
