// The analysis of a sample stream in memory that does not grow with it (docs/analysis.md
// section 11). Moments go into batch-means blocks that merge pairwise as the stream doubles;
// the COM periodogram is the Bartlett mean over segments of one length, each transformed as it
// completes (its ordinates, end-state moments and lock-in sums added in and the samples let
// go). Until the first segment completes, the samples are held and analysed as one segment,
// so a short live record fits as early as a whole-record periodogram would. Hand-written: the
// segment sums are the product's own estimators (end-corrected likelihood, lock-in).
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
};

// Ordinates below the lowest band edge an automatic segment holds: the fit then resolves the
// band's low end as finely as the spectrum's features (widths ~ mu-hat ~ 1) need, with room.
constexpr double kOrdinatesBelowBand = 8.0;
// Longest automatic segment [samples]: bounds the held samples (three channels) and the
// transform's buffers when a band edge is near zero.
constexpr std::size_t kMaxSegmentSamples = std::size_t(1) << 21;

// The moments of a stretch of samples, as sums that add (blocks merge, replicas pool).
struct MomentSums {
  double n = 0.0;
  double E_K = 0.0, E_K_x = 0.0, Z = 0.0, Z2 = 0.0, V = 0.0, V2 = 0.0;  // Z about the stream's first Z
  double work_first = 0.0, work_last = 0.0;                             // cumulative plate work at the stretch's ends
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
  // held). `lockin` gets (2/T) sum (Z - Zbar) {sin, cos} phase over the same samples, and
  // `drive` (on a plate) the ordinates around the drive of the periodogram of all those samples
  // as one stretch: on the segments' grid the whole stretch's transform is the sum of theirs
  // (whole periods), and the lock-in's noise is that stretch's, whose end leakage is one
  // segment's over the number of segments.
  struct DriveOrdinates {
    std::size_t lo = 0;     // ordinate index of P[0] on the spectrum's grid
    std::vector<double> P;  // [x^2 time]
  };
  Periodogram spectrum(std::size_t length, double lockin[2], DriveOrdinates* drive = nullptr) const;
  static constexpr long kDriveNeighbours = 21;  // ordinates each side of the drive kept

 private:
  void close_block();
  void decide_segment_length();
  void close_segment();                       // the first segment_length() held samples, and the one after as its end
  DftRange drive_range(std::size_t n) const;  // around the drive for a stretch of n samples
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
  // The open segment's samples (Z, V; the phase on a plate) from its first on.
  std::vector<double> Z_, V_, phase_;
  Periodogram sum_;  // sums over the complete segments (P, end-state moments)
  int segments_ = 0;
  // Lock-in over the complete segments: sum (Z - Zbar_s) {sin, cos} phase, sum {sin, cos} phase,
  // and sum Zbar_s {sin, cos} phase and sum Zbar_s, per segment s, so that the record's own mean
  // comes in at the end.
  DftRange drive_range_;                       // the drive's neighbourhood on the segments' grid
  std::vector<std::complex<double>> drive_X_;  // sum over segments of their transforms there
  double lock_zs_ = 0.0, lock_zc_ = 0.0, lock_s_ = 0.0, lock_c_ = 0.0, lock_ms_ = 0.0, lock_mc_ = 0.0, lock_m_ = 0.0;
};

}  // namespace granular_langevin::analysis
