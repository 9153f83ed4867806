// The analysis of a sample stream in memory that does not grow with it (docs/analysis.md
// section 11). Moments go into batch-means blocks that merge pairwise as the stream doubles;
// the COM periodogram is the Bartlett mean over segments of one length, each transformed as it
// completes (its ordinates and end-state moments added in and the samples let go). Until the first segment completes,
// the samples are held and analysed as one segment, so a short live record fits as early as a whole-record periodogram
// would. Hand-written: the segment sums are the product's own estimators (end-corrected likelihood, lock-in).
#pragma once

#include <complex>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "granular_langevin/analysis/periodogram.hpp"
#include "granular_langevin/core/measure/steady_state.hpp"
#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::analysis {

// Segment length shared by the replicas of one analysis (their spectra average ordinate by
// ordinate only on one grid): decided once, by the replica that leads (index 0, or the first
// bag), from its own samples; the others hold theirs until then.
struct SegmentPlan {
  std::size_t length = 0;  // samples per segment; 0 until decided
};

struct StreamOptions {
  int blocks = 32;                 // batch-means blocks: [blocks, 2 blocks) complete ones
  bool hann = false;               // Hann taper per segment
  std::size_t segment_length = 0;  // samples; 0: from the lowest band edge (auto_segment_samples)
  double lowest_band = 0.2;        // the fits' lowest band edge [omega-hat], for the auto length
  bool cross_E_K = false;          // also E_K's periodogram and its cross periodogram with Z
};

// Ordinates below the lowest band edge an automatic segment holds: the fit then resolves the
// band's low end as finely as the spectrum's features (widths ~ mu-hat ~ 1) need, with room.
constexpr double kOrdinatesBelowBand = 8.0;
// Longest automatic segment [samples]: bounds the held samples (two channels) and the
// transform's buffers when a band edge is near zero.
constexpr std::size_t kMaxSegmentSamples = std::size_t(1) << 21;

// The moments of a stretch of samples, as sums that add (blocks merge, replicas pool).
struct MomentSums {
  double n = 0.0;
  double E_K = 0.0, E_K_x = 0.0, Z = 0.0, Z2 = 0.0, V = 0.0, V2 = 0.0;  // Z about the stream's first Z
  double work_first = 0.0, work_last = 0.0;                             // cumulative plate work at the stretch's ends
  // Lock-in by parts (docs/physics.md §3.2): sum of (Z_j - Z_{j-1}) e^{i (phase_{j-1} + w dt / 2)}
  // over the stretch's samples j that follow another [length], and how many (plate scenes).
  std::complex<double> lock{};
  double lock_n = 0.0;
  void add(const MomentSums& o);
};

class StreamAccumulator {
 public:
  StreamAccumulator() = default;
  // `leads`: this stream decides the plan's segment length (when not given in `options`).
  StreamAccumulator(const core::Scene& scene, double dt, const StreamOptions& options,
                    std::shared_ptr<SegmentPlan> plan, bool leads);
  // n consecutive samples; phase and work only on a plate, E_K_x only in 2D (else null).
  void add(const double* Z, const double* V, const double* E_K, const double* E_K_x, const double* phase,
           const double* work, std::size_t n);

  std::uint64_t samples() const { return count_; }
  double mean_E_K() const;
  std::size_t per_period() const { return per_period_; }  // samples per plate period (1: not whole)
  std::size_t segment_length() const { return plan_ ? plan_->length : 0; }
  int segments() const { return segments_; }      // complete segments transformed
  std::size_t held() const { return Z_.size(); }  // samples held for the open segment

  // Complete blocks, the open one, and the whole stream's sums.
  const std::vector<MomentSums>& blocks() const { return blocks_; }
  std::size_t block_length() const { return block_length_; }
  MomentSums total() const;
  double z_shift() const { return z_shift_; }

  // The Bartlett mean over the complete segments (segments() > 0), or, before the first, the
  // held samples as one segment of at most `length` samples (fft_length, whole periods; 0: all
  // held).
  Periodogram spectrum(std::size_t length) const;
  // The lock-in (X, Y) [length] of a stretch's sums: (2/n) sum (Z - Zbar) {sin, cos} phase
  // without its end term, from the differences of Z (NaN with none).
  double lockin_X(const MomentSums& m) const;
  double lockin_Y(const MomentSums& m) const;

 private:
  void close_block();
  void decide_segment_length();
  void close_segment();  // the first segment_length() held samples, and the one after as its end
  core::Scene scene_;
  double dt_ = 0.0;
  StreamOptions options_;
  std::shared_ptr<SegmentPlan> plan_;
  bool leads_ = false;
  std::size_t per_period_ = 1;
  std::uint64_t count_ = 0;
  bool have_shift_ = false;
  double z_shift_ = 0.0;
  std::vector<MomentSums> blocks_;
  MomentSums open_;
  std::size_t block_length_ = 1;
  // The open segment's samples (Z, V, and E_K with cross_E_K) from its first on.
  std::vector<double> Z_, V_, E_;
  Periodogram sum_;  // sums over the complete segments (P, end-state moments)
  int segments_ = 0;
  // The lock-in's last sample: its Z and e^{i (phase + w dt / 2)}, turned by e^{i w dt} a sample
  // and set from the phase itself every kDecideEvery samples (at sample positions: any batching
  // gives the same sums; a sin and cos per sample would cost an eighth of analyze_bag's time).
  bool have_last_ = false;
  double last_Z_ = 0.0;
  std::complex<double> last_turn_{}, step_{};
  double half_step_ = 0.0;  // w dt / 2 [rad]
};

}  // namespace granular_langevin::analysis
