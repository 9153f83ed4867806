// Bags in and out. `simulate SCENE --bag OUT.bag` and the simulator node's `bag` parameter: the
// scene's sample stream written straight into a bag through the rosbag C++ API, with no loss, as
// the same messages and topics the simulator node publishes (message time = simulated time).
// `analyze_bag`: a bag's scene and telemetry read back into a record, fed exactly as the
// analyzer node feeds it.
#pragma once

#include <rosbag/bag.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "granular_langevin/BatchChecksum.h"
#include "granular_langevin/PlateStatus.h"
#include "granular_langevin/SimStatus.h"
#include "granular_langevin/analysis/record_analysis.hpp"
#include "granular_langevin/core/scene.hpp"
#include "granular_langevin/ros/telemetry.hpp"

namespace granular_langevin::ros_wrappers {

// The simulator's topics written into one bag, from any thread (the node writes telemetry on
// its pipe's thread and status on its own: a mutex for the bag, a second for the status queue,
// never taken in the other order). A recorder inside the simulator, not
// `rosbag record` beside it, because roslaunch stops all nodes at once on Ctrl-C, and rosbag
// record then closed its bag before the simulator's last batches arrived.
class TelemetryBag {
 public:
  struct Topics {  // resolved names
    std::string scene, com, horizontal, plate, status, plate_status, checksum, stream_end;
  };
  static Topics at_root();  // "/scene", "/telemetry/com", ...
  // Throws std::invalid_argument naming the path if no bag can be written there, if a file is
  // there already (unless `overwrite`; a link or a non-regular file always), or if the scene's
  // whole stream would not fit on that disk (its telemetry alone, 8 bytes a channel); throws
  // core::SceneError if its N does not fit in memory. All of that before the file is created.
  TelemetryBag(const std::string& path, Topics topics, const core::Scene& scene, bool overwrite = false,
               const std::string& overwrite_option = "--overwrite");
  // Each throws rosbag::BagException (disk full, ...), and every write after a failure throws
  // too (error() says why). Each batch ends its own chunk, so the batches counted by
  // telemetry_messages() are whole in the file: `rosbag reindex` recovers all of them after a
  // failure or a kill (what is lost is the index at the end, and the batch being written).
  void write(const SceneInfo& scene);
  void write(const TelemetryBatch& batch);
  // Status is queued and written with the next batch (or at close, or once kMaxPending wait), so
  // that the engine's thread, which publishes it, does not wait while a batch goes to disk.
  void write(const SimStatus& status, const PlateStatus* plate);
  // How the stream ended: after its last batch, so that a reader meets it after all telemetry.
  void write(const StreamEnd& end);
  void close();  // idempotent; the destructor closes too, and swallows a failure there
  ~TelemetryBag();
  std::uint64_t telemetry_messages() const { return telemetry_messages_; }  // batches written
  std::uint64_t written_samples() const { return written_samples_; }        // in those batches
  const std::string& path() const { return path_; }
  std::string error() const;  // empty until a write failed

 private:
  // Rosbag's own default: a chunk this large closes even inside a batch.
  static constexpr std::uint32_t kChunkBytes = 768 * 1024;
  template <class Write>
  void guard_locked(const Write& write);  // write(); a BagException marks the bag failed
  void close_locked();
  void flush_status_locked();  // the queued status into the bag
  rosbag::Bag& open_bag();     // throws rosbag::BagException once closed (or let go)
  mutable std::mutex mutex_;
  // A pointer, so that a bag whose close failed can be let go: rosbag::Bag's destructor would
  // retry the close and throw out of it (std::terminate; seen with a bag on /dev/full).
  std::unique_ptr<rosbag::Bag> bag_;
  Topics topics_;
  std::string path_;
  std::string error_;  // the first write failure
  std::atomic<std::uint64_t> telemetry_messages_{0}, written_samples_{0};
  struct Status {
    SimStatus sim;
    std::optional<PlateStatus> plate;
  };
  static constexpr std::size_t kMaxPending = 256;  // ~13 wall s of status at 20 Hz
  std::mutex pending_mutex_;
  std::vector<Status> pending_;
};

// Streams the whole scene (or until `stop` turns true: the bag is closed and stays readable).
// Returns the stream summary plus "bag" and "bag_messages"; `early_stop`, if given, gets
// core::early_stop_note of the stream (empty unless the engine stopped before the end), and
// `jammed` core::jammed_note (empty unless a 2D run ended nearly jammed), `summary` the stream's
// summary typed (for pooling replicas).
// Throws std::invalid_argument naming the path if no bag can be written there.
// A write failure (disk full) ends the stream early: the summary then has bag_complete false
// and bag_error, and messages / bag_samples count what is whole in the file.
nlohmann::json write_bag(const core::Scene& scene, const std::string& path, std::size_t samples_per_message,
                         const std::atomic<bool>& stop, std::string* early_stop = nullptr,
                         std::string* jammed = nullptr, bool overwrite = false, core::StreamSummary* summary = nullptr);

// Throws std::runtime_error with a clear message: unreadable bag, no scene, no telemetry, a
// wrong message type on a telemetry topic, or a non-finite sample.
// Read one message at a time into the record's accumulators (`options`' blocks, taper, segment
// length and window), sharing `plan` with the replicas read with it; `leads`: this bag decides it.
analysis::SampleRecord read_bag(const std::string& path, const analysis::AnalysisOptions& options = {},
                                std::shared_ptr<analysis::SegmentPlan> plan = nullptr, bool leads = true);
// Several bags of one scene merged as replicas (analysis::analyze_replicas), read one after
// another; a bag of another scene is refused by its name. Memory does not grow with the bags.
analysis::RecordAnalysis analyze_bags(const std::vector<std::string>& paths, const analysis::AnalysisOptions& options);

}  // namespace granular_langevin::ros_wrappers
