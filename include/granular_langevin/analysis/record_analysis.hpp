// Every estimate the analyzer reports, from one contiguous record of the sample stream,
// accumulated as it comes (stream_accumulator.hpp; docs/physics.md sections 0, 2, 3, 6): moments with batch-means
// errors, the COM periodogram and its log-binned display, Whittle fits of the Langevin model in several bands (free and
// FDT-constrained), and, per scene, the plate response (zeta, theta, P_b, sigma_hat) or the
// thermal-wall ratios (K_CM over kT/2 and over m<v_z^2>/2, lambda against lambda_c).
// The live analyzer node and analyze_bag both call analyze_record on the same data: replay gives
// the same numbers by construction.
#pragma once

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "granular_langevin/analysis/gle.hpp"
#include "granular_langevin/analysis/partial.hpp"
#include "granular_langevin/analysis/periodogram.hpp"
#include "granular_langevin/analysis/stream_accumulator.hpp"
#include "granular_langevin/analysis/whittle.hpp"
#include "granular_langevin/core/measure/run.hpp"
#include "granular_langevin/core/measure/sample_stream.hpp"
#include "granular_langevin/core/measure/steady_state.hpp"
#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::analysis {

struct AnalysisOptions {
  std::vector<std::pair<double, double>> bands = {{0.2, 8.0}, {0.5, 20.0}};  // in omega-hat
  int blocks = 32;           // batch means: [blocks, 2 blocks) complete blocks
  int bins_per_decade = 10;  // display spectrum
  bool hann = false;
  // Samples per periodogram segment (Bartlett mean over the stream's complete segments); 0:
  // from the lowest band edge (StreamAccumulator). Fixed once the stream has decided it.
  std::size_t segment_length = 0;
  std::size_t last = 0;  // the sliding window: a fit of the last `last` samples too; 0 = none
  // A stream that ended in collapse is refused (RecordAnalysis::refused) unless this is set:
  // then the samples before the collapse are analysed.
  bool before_collapse = false;
  // Also fit the generalised Langevin equation (gle.hpp) in every band, and its likelihood
  // ratio against the Markovian model: the fits[i].gle object.
  bool gle = false;
  // Also the cross periodogram of Z with E_K, and the Langevin model fitted in every band to the
  // part of Z that E_K does not explain (partial.hpp): the fits[i].partial object.
  bool partial = false;
  StreamOptions stream() const;  // what the samples' accumulation needs of these
};

// One stream's samples, analysed as they come in memory that does not grow with the stream.
// Channels arrive in separate messages (the plate and horizontal ones only where the scene has
// them) and are aligned by sample index; each sample is handed to the accumulator once every
// channel has it. A batch that comes ahead of its channel's next index is held (a few, per
// record) until the batches before it come, so a reordered stream is kept whole, by index; a
// jump the held batches cannot close is a gap: it is counted and the record restarts there (a
// spectrum needs contiguous data).
class SampleRecord {
 public:
  void set_scene(const core::Scene& scene) { scene_ = scene; }
  const core::Scene& scene() const { return scene_; }
  // Before the first sample: how the stream accumulates (blocks, taper, segment length, the
  // window's length), and the segment plan it shares with its replicas; `leads`: it decides it.
  void configure(const AnalysisOptions& options, std::shared_ptr<SegmentPlan> plan = nullptr, bool leads = true);

  // Batches held ahead of their channel's next index, at most this many [batches].
  static constexpr std::size_t kMaxHeld = 16;

  // Append a batch of a channel; false if it made the record restart (a gap or a new stream).
  // A batch ahead of its channel is held (true), and goes in once the batches before it have.
  // `stamp`: the producer's clock at the batch (a message's header stamp), which tells a batch
  // sent again from a new stream's first batch; NaN if there is none.
  bool append_com(std::uint64_t first, double t_first, double dt, const std::vector<double>& Z,
                  const std::vector<double>& V_z, const std::vector<double>& E_K,
                  double stamp = std::numeric_limits<double>::quiet_NaN());
  bool append_plate(std::uint64_t first, const std::vector<double>& phase, const std::vector<double>& work);
  bool append_horizontal(std::uint64_t first, const std::vector<double>& E_K_x);
  void clear();  // the record restarts (the counts of gaps and losses go on)
  // The stream has ended: the held batches go in, in index order, gaps where batches are missing.
  void flush();
  std::size_t held_batches() const { return held_.size(); }

  std::size_t size() const { return consumed_; }  // samples every channel the scene has has given
  double dt() const { return dt_; }
  double t_first() const { return t_first_; }
  std::uint64_t first_index() const { return first_; }
  // Gaps: runs of stream indices that some channel lost (and restarts of the stream); lost
  // samples: the indices in them, each counted once however many channels lost it.
  std::uint64_t gaps() const;
  std::uint64_t lost_samples() const;
  // The com channel alone, in the current stream (a restart starts them again): samples
  // received, and indices it lost between them; with the samples a producer made after the
  // last one received, they add up to all it made.
  std::uint64_t com_received() const { return seen_[0].received; }
  std::uint64_t com_lost() const { return seen_[0].lost; }
  std::uint64_t com_end() const { return seen_[0].end; }  // index just past the newest com sample
  // Com samples whose indices the stream had passed: sent twice, or late after their gap; not
  // used again (a restart, from index 0, starts a new record instead).
  std::uint64_t repeated_samples() const { return repeated_samples_; }
  bool has_plate() const;
  bool has_horizontal() const { return scene_.dimension >= 2; }
  const StreamAccumulator* accumulator() const { return acc_ ? &*acc_ : nullptr; }
  // The newest min(window, size()) samples as a stream of their own (the window's analysis).
  std::optional<StreamAccumulator> window_accumulator() const;
  std::size_t window_samples() const { return ring_Z_.size(); }
  const std::shared_ptr<SegmentPlan>& plan() const { return plan_; }

  // How the stream ended, once its producer said so (a bag's /stream_end, the live topic).
  std::optional<core::StreamEnd> end;
  // Samples a bag held past its last verified batch (a recording cut short and reindexed: the
  // batches after the last checksum), left out of the record.
  std::uint64_t unverified_samples = 0;

 private:
  // One channel's batch as it came (com: Z, V_z, E_K; plate: phase, work; horizontal: E_K_x).
  struct Batch {
    int channel = 0;  // 0 com, 1 plate, 2 horizontal
    std::uint64_t first = 0;
    double t_first = 0.0, dt = 0.0;  // com only [time]
    double stamp = 0.0;              // com only: the producer's clock at the batch (NaN: none)
    std::vector<double> a, b, c;
  };
  bool take(Batch&& batch);  // hold it if ahead of its channel, else append; then release
  // At its place in the record, gaps as they fall; `restart`: a com batch that starts a new stream.
  bool append_now(const Batch& batch, bool restart = false);
  bool release_held();  // append held batches now in line; false if one restarted the record
  // A com batch from index 0 starts a new stream (a reset) if it was made after every batch of
  // this one: the producer's clock goes on across streams, so an index-0 batch stamped no later
  // is this stream's first batch, sent again or late. Without stamps, index 0 after others is
  // always a new stream.
  bool restarts(std::uint64_t first, double stamp) const {
    if (first != 0) return false;
    if (std::isnan(stamp) || std::isnan(newest_stamp_)) return seen_[0].end > 0;
    return stamp > newest_stamp_;
  }
  // Past its channel's next index (index 0 before anything came: a stream's first batches may
  // come in any order, and a late subscriber's first ones just wait a few batches).
  bool ahead(const Batch& batch) const {
    return batch.first > (seen_[batch.channel].any ? seen_[batch.channel].end : 0);
  }
  bool append_com_now(std::uint64_t first, double t_first, double dt, const std::vector<double>& Z,
                      const std::vector<double>& V_z, const std::vector<double>& E_K, bool restart);
  void consume();                        // the samples every channel has, into the accumulator (and the window)
  void restart_at(std::uint64_t first);  // the record restarts at that index, keeping what is pending from it
  // Counts what channel (0 com, 1 plate, 2 horizontal) lost before this batch.
  void track(int channel, std::uint64_t first, std::size_t n);
  void note_lost(std::uint64_t a, std::uint64_t b);  // indices [a, b) lost
  std::uint64_t lost_in_runs() const;
  // Append a side channel's batch at its place in the record (see append_plate).
  bool append_side(int channel, std::uint64_t first, std::vector<double>* const* dst,
                   const std::vector<double>* const* src, int channels);
  std::uint64_t pending_first() const { return first_ + consumed_; }
  core::Scene scene_;
  AnalysisOptions options_;
  std::shared_ptr<SegmentPlan> plan_ = std::make_shared<SegmentPlan>();
  bool leads_ = true;
  std::optional<StreamAccumulator> acc_;
  double t_first_ = 0.0, dt_ = 0.0;
  std::uint64_t first_ = 0;
  std::size_t consumed_ = 0;
  // Samples some channel has and another not yet, from pending_first() on.
  std::vector<double> Z_, V_, E_K_, E_K_x_, phase_, work_;
  // The window: the newest options_.last samples of every channel, oldest first from ring_head_.
  std::vector<double> ring_Z_, ring_V_, ring_E_K_, ring_E_K_x_, ring_phase_, ring_work_;
  std::size_t ring_head_ = 0;
  struct Seen {
    bool any = false;
    std::uint64_t end = 0, lost = 0, received = 0;
  };
  Seen seen_[3];
  std::vector<std::pair<std::uint64_t, std::uint64_t>> lost_runs_;  // [a, b), sorted, disjoint
  std::uint64_t gaps_before_ = 0, lost_before_ = 0;                 // of the streams before a restart
  std::uint64_t repeated_samples_ = 0;
  std::vector<Batch> held_;                                         // ahead of their channels, in arrival order
  double newest_stamp_ = std::numeric_limits<double>::quiet_NaN();  // of the stream's com batches, held ones too
};

struct BandFit {
  double lo = 0.0, hi = 0.0;                 // band in omega-hat, as asked
  double hi_fitted = 0.0;                    // its upper edge as fitted: at most 0.999 of the Nyquist frequency
  WhittleFit free, fdt;                      // physical units
  core::Estimate mu_hat, omega_hat;          // in units of g / c
  core::Estimate amplitude;                  // A-hat = A N / (c g)
  core::Estimate mu_hat_fdt, omega_hat_fdt;  // the FDT-constrained fit's
  core::Estimate fdr_ratio;                  // I / (2 M mu kT): 1 when the FDT holds
  std::optional<GleComparison> gle;          // with AnalysisOptions::gle (physical units)
  std::optional<PartialFit> partial;         // with AnalysisOptions::partial (physical units)
  double c_over_g = 0.0;                     // the record's scale of time [time]
  double amplitude_scale = 0.0;              // A-hat per A: N / (c g) [time^3 / length^2]
};

// A band fit's estimates: the one list its JSON, LangevinFit and the key table walk.
inline constexpr core::EstimateKey<BandFit> kBandEstimates[] = {
    {core::keys::mu_hat, &BandFit::mu_hat},         {core::keys::omega_hat, &BandFit::omega_hat},
    {core::keys::amplitude, &BandFit::amplitude},   {core::keys::fdr_ratio, &BandFit::fdr_ratio},
    {core::keys::mu_hat_fdt, &BandFit::mu_hat_fdt}, {core::keys::omega_hat_fdt, &BandFit::omega_hat_fdt}};

struct PlateAnalysis {
  double lockin_X = 0.0, lockin_Y = 0.0;  // (2/T) sum (Z - Zbar) {sin, cos} phase, by parts [length]
  double lockin_noise = 0.0;              // Var X + Var Y, from the blocks' pieces [length^2]
  double drive_omega_hat = 0.0, A0_omega_over_c = 0.0;
  core::Estimate zeta, theta, P_b, P_b_scaled;
  double zeta_bias = 0.0;              // lockin_noise subtracted from (A0 zeta)^2, relative
  core::Estimate sigma_hat;            // zeta drive-omega-hat (leading order)
  core::Estimate sigma_hat_P_b;        // 2 P_b c / (M g A0^2 omega^2)
  core::Estimate K_CM_over_E_K;        // measured: batch means of the ratio itself (K_CM and E_K move together)
  core::Estimate K_CM_over_E_K_model;  // 1 + N m (A0 zeta w)^2 / (4 E_K), its error from zeta's and E_K's
};

struct ThermalAnalysis {
  core::Estimate K_CM_over_kT_half;                       // K_CM / (kT / 2)
  core::Estimate K_CM_over_Kz;                            // K_CM / (m <v_z^2> / 2)
  double lambda = 0.0, lambda_c = core::kLambdaCritical;  // Bromberg-Livne-Meerson
  // Eq. (pscmhsc-2d_2): I_CM / [4 (c/g)^3 K_CM / M] = (scaled PSD) * m c^2 / (4 K_CM); the
  // display spectrum times this factor is to be compared with mu-hat / D-hat.
  double kcm_rescale = 1.0;
};

inline constexpr core::EstimateKey<PlateAnalysis> kPlateEstimates[] = {
    {core::keys::zeta, &PlateAnalysis::zeta},
    {core::keys::theta, &PlateAnalysis::theta},
    {core::keys::P_b, &PlateAnalysis::P_b},
    {core::keys::P_b_scaled, &PlateAnalysis::P_b_scaled},
    {core::keys::sigma_hat, &PlateAnalysis::sigma_hat},
    {core::keys::sigma_hat_P_b, &PlateAnalysis::sigma_hat_P_b},
    {core::keys::K_CM_over_E_K, &PlateAnalysis::K_CM_over_E_K},
    {core::keys::K_CM_over_E_K_model, &PlateAnalysis::K_CM_over_E_K_model}};
inline constexpr core::ValueKey<PlateAnalysis> kPlateValues[] = {
    {core::keys::zeta_bias_correction, &PlateAnalysis::zeta_bias},
    {core::keys::drive_omega_hat, &PlateAnalysis::drive_omega_hat},
    {core::keys::A0_omega_over_c, &PlateAnalysis::A0_omega_over_c}};
inline constexpr core::EstimateKey<ThermalAnalysis> kThermalEstimates[] = {
    {core::keys::K_CM_over_kT_half, &ThermalAnalysis::K_CM_over_kT_half},
    {core::keys::K_CM_over_Kz, &ThermalAnalysis::K_CM_over_Kz}};
inline constexpr core::ValueKey<ThermalAnalysis> kThermalValues[] = {
    {core::keys::lambda, &ThermalAnalysis::lambda},
    {core::keys::lambda_c, &ThermalAnalysis::lambda_c},
    {core::keys::kcm_rescale, &ThermalAnalysis::kcm_rescale}};

struct RecordAnalysis {
  bool ok = false;
  std::string message;
  bool refused = false;                // a collapsed stream, not analysed (message says why)
  std::optional<core::StreamEnd> end;  // the record's, when known
  int dimension = 1;
  std::size_t samples = 0;
  double dt = 0.0, sim_time = 0.0, sim_time_c_over_g = 0.0;
  std::uint64_t gaps = 0, lost_samples = 0;
  std::uint64_t unverified_samples = 0;  // the record's (summed over replicas)
  std::uint64_t repeated_samples = 0;    // indices that came again or late (SampleRecord::repeated_samples)
  core::Estimate E_K, E_K_x, E_K_z, Z_mean, Z_var, K_CM;
  core::SteadyState steady;  // drift of E_K and Z over the record's blocks
  double V_var = 0.0;        // Var V_z (the fits' starting point) [length^2/time^2]
  int replicas = 1;
  double c = 0.0, kT = 0.0;
  Periodogram spectrum;            // physical units: the Bartlett mean over the stream's segments
  std::size_t segment_length = 0;  // samples per segment (0: the stream has not decided it yet)
  std::vector<bool> excluded;      // ordinates left out of fits (k = 0, drive and aliases)
  BinnedSpectrum display;          // scaled: w-hat, P / (c^5 / (N g^3))
  double psd_scale = 1.0;          // c^5 / (N g^3)
  std::vector<BandFit> fits;
  std::optional<PlateAnalysis> plate;
  std::optional<ThermalAnalysis> thermal;
  // A rough forecast of the simulated time one stream needs before the first band fits [time]:
  // 0 once it fits, NaN where the failure says nothing of the length (record_factor).
  double needed_sim_time = std::numeric_limits<double>::quiet_NaN();
};

// The moments every record reports, and its scales.
inline constexpr core::EstimateKey<RecordAnalysis> kRecordEstimates[] = {
    {core::keys::E_K, &RecordAnalysis::E_K},       {core::keys::E_K_x, &RecordAnalysis::E_K_x},
    {core::keys::E_K_xy, &RecordAnalysis::E_K_x},  {core::keys::E_K_z, &RecordAnalysis::E_K_z},
    {core::keys::Z_mean, &RecordAnalysis::Z_mean}, {core::keys::Z_var, &RecordAnalysis::Z_var},
    {core::keys::K_CM, &RecordAnalysis::K_CM}};
inline constexpr core::ValueKey<RecordAnalysis> kRecordValues[] = {{core::keys::c, &RecordAnalysis::c},
                                                                   {core::keys::kT, &RecordAnalysis::kT}};

// The key tables of simulate --json and analyze_bag --json as docs/cli.md shows them (markdown).
std::string key_table();

RecordAnalysis analyze_record(const SampleRecord& record, const AnalysisOptions& options);

// Every sample `stream` makes into `record` (its scene already the stream's), in batches of
// `batch` samples as the simulator node sends them: a scene's record without a bag.
void stream_into(core::SampleStream& stream, SampleRecord& record, std::size_t batch = 65536);

// Replicas of one scene (seeds differ) analysed as one record: moments pooled with weights by
// their samples, the periodograms' segments (one length, SegmentPlan) averaged ordinate by
// ordinate over all replicas, lock-in sums and P_b pooled; the fits run on the mean spectrum.
// The same spectrum can so be built from runs on several cores or machines. Throws
// std::invalid_argument if the records are not replicas of one scene at one sample interval.
RecordAnalysis analyze_replicas(const std::vector<SampleRecord>& records, const AnalysisOptions& options);

// A scene as replicas share it (YAML): everything but the seed and the run length.
std::string replica_identity(core::Scene scene);

// "LO:HI" in omega-hat, 0 <= LO < HI; throws std::invalid_argument naming the text.
std::pair<double, double> parse_band(const std::string& text);
nlohmann::json to_json(const RecordAnalysis& a);
// A band's fit of the partial spectrum (fits[i].partial) in scaled units: hatted rates times
// c_over_g [time], the amplitude times amplitude_scale.
nlohmann::json partial_json(const PartialFit& f, double c_over_g, double amplitude_scale);
// Why a band's numbers are not a true value's ("" where the model describes the band or it has no fit).
std::string model_message(const BandFit& b);
// The log-binned display spectrum (scaled) as JSON arrays, for plots.
nlohmann::json spectrum_json(const RecordAnalysis& a);

}  // namespace granular_langevin::analysis
