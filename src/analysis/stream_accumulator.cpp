#include "granular_langevin/analysis/stream_accumulator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace granular_langevin::analysis {

namespace {
// The leading stream looks at its length against the segment it needs at these sample counts:
// sample positions, not batch ends, so that any batching of one stream gives one plan.
constexpr std::uint64_t kDecideEvery = 1024;
// Shortest segment [samples]: the fits need ordinates in the band, and the end states a stretch
// long against the COM's correlation.
constexpr double kMinSegmentSamples = 256.0;

// Over the first n samples: their mean Z, sum (Z - mean) {sin, cos} phase, sum {sin, cos} phase.
struct LockinSums {
  double mean = 0.0, zs = 0.0, zc = 0.0, s = 0.0, c = 0.0;
};
LockinSums lockin_sums(const std::vector<double>& Z, const std::vector<double>& phase, std::size_t n) {
  LockinSums r;
  for (std::size_t j = 0; j < n; ++j) r.mean += Z[j];
  r.mean /= double(n);
  for (std::size_t j = 0; j < n; ++j) {
    const double sn = std::sin(phase[j]), cs = std::cos(phase[j]), z = Z[j] - r.mean;
    r.zs += z * sn, r.zc += z * cs, r.s += sn, r.c += cs;
  }
  return r;
}

void erase_front(std::vector<double>& v, std::size_t n) {
  v.erase(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(std::min(n, v.size())));
}
}  // namespace

void MomentSums::add(const MomentSums& o) {
  if (n == 0.0) work_first = o.work_first;
  if (o.n > 0.0) work_last = o.work_last;
  n += o.n, E_K += o.E_K, E_K_x += o.E_K_x, Z += o.Z, Z2 += o.Z2, V += o.V, V2 += o.V2;
}

StreamAccumulator::StreamAccumulator(const core::Scene& scene, double dt, const StreamOptions& options,
                                     std::shared_ptr<SegmentPlan> plan, bool leads)
    : scene_(scene),
      dt_(dt),
      options_(options),
      plan_(plan ? std::move(plan) : std::make_shared<SegmentPlan>()),
      leads_(leads) {
  if (options_.blocks < 2) throw std::invalid_argument("blocks = " + std::to_string(options_.blocks) + ": at least 2");
  if (scene.boundary.type == core::BoundaryType::VibratingPlate) {
    // Samples per plate period when that is an integer: segments are then whole periods, so that
    // the drive and its harmonics sit on ordinates.
    const double m = scene.boundary.period() / dt;
    if (std::abs(m - std::round(m)) < 1e-9 * m) per_period_ = static_cast<std::size_t>(std::llround(m));
  }
  if (options_.segment_length > 0) {
    const std::size_t L = fft_length(options_.segment_length, per_period_);
    if (L < 64)
      throw std::invalid_argument("segment_length = " + std::to_string(options_.segment_length) +
                                  ": at least 64 samples" +
                                  (per_period_ > 1 ? " in whole plate periods of " + std::to_string(per_period_) : ""));
    if (plan_->length == 0) plan_->length = L;
  }
}

double StreamAccumulator::mean_E_K() const {
  const MomentSums t = total();
  return t.n > 0.0 ? t.E_K / t.n : 0.0;
}

MomentSums StreamAccumulator::total() const {
  MomentSums t;
  for (const MomentSums& b : blocks_) t.add(b);
  t.add(open_);
  return t;
}

void StreamAccumulator::add(const double* Z, const double* V, const double* E_K, const double* E_K_x,
                            const double* phase, const double* work, std::size_t n) {
  if (n > 0 && !have_shift_) z_shift_ = Z[0], have_shift_ = true;
  std::size_t j = 0;
  while (j < n) {
    while (plan_->length > 0 && Z_.size() >= plan_->length + 1) close_segment();
    const bool deciding = plan_->length == 0 && (leads_ || Z_.size() > 2 * kMaxSegmentSamples);
    std::size_t m = std::min(n - j, block_length_ - static_cast<std::size_t>(open_.n));
    if (deciding) m = std::min<std::size_t>(m, kDecideEvery - count_ % kDecideEvery);
    if (plan_->length > 0) m = std::min(m, plan_->length + 1 - Z_.size());
    // One sample at a time into the open block's sums, in stream order: the same sums for any
    // batching.
    MomentSums& b = open_;
    if (b.n == 0.0 && work) b.work_first = work[j];
    for (std::size_t k = j; k < j + m; ++k) {
      const double z = Z[k] - z_shift_;
      b.E_K += E_K[k], b.Z += z, b.Z2 += z * z, b.V += V[k], b.V2 += V[k] * V[k];
    }
    if (E_K_x)
      for (std::size_t k = j; k < j + m; ++k) b.E_K_x += E_K_x[k];
    if (work) b.work_last = work[j + m - 1];
    b.n += double(m);
    count_ += m;
    Z_.insert(Z_.end(), Z + j, Z + j + m);
    V_.insert(V_.end(), V + j, V + j + m);
    if (phase) phase_.insert(phase_.end(), phase + j, phase + j + m);
    j += m;
    if (static_cast<std::size_t>(open_.n) == block_length_) close_block();
    if (deciding && count_ % kDecideEvery == 0) decide_segment_length();
  }
  while (plan_->length > 0 && Z_.size() >= plan_->length + 1) close_segment();
}

void StreamAccumulator::close_block() {
  blocks_.push_back(open_);
  open_ = MomentSums{};
  if (blocks_.size() < 2 * std::size_t(options_.blocks)) return;
  // Twice the blocks wanted: pairs merge, and blocks are twice as long from now on.
  for (std::size_t i = 0; i < blocks_.size() / 2; ++i) {
    MomentSums m = blocks_[2 * i];
    m.add(blocks_[2 * i + 1]);
    blocks_[i] = m;
  }
  blocks_.resize(blocks_.size() / 2);
  block_length_ *= 2;
}

void StreamAccumulator::decide_segment_length() {
  // Enough ordinates below the lowest band edge, at the gas's c/g so far.
  const double c = std::sqrt(std::max(0.0, 2.0 * mean_E_K() / scene_.mass));
  const double edge = options_.lowest_band * scene_.gravity / std::max(c, 1e-300);  // [rad/time]
  double target = kOrdinatesBelowBand * 2.0 * M_PI / (edge * dt_);
  if (!(target >= kMinSegmentSamples)) target = std::isnan(target) ? double(kMaxSegmentSamples) : kMinSegmentSamples;
  target = std::min(target, double(kMaxSegmentSamples));
  if (double(Z_.size()) < target + 1.0) return;
  const std::size_t L = fft_length(static_cast<std::size_t>(std::ceil(target)), per_period_);
  if (L >= 64 && Z_.size() >= L + 1) plan_->length = L;
}

DftRange StreamAccumulator::drive_range(std::size_t n) const {
  DftRange r;
  if (scene_.boundary.type != core::BoundaryType::VibratingPlate || n < 2) return r;
  const long kd = std::lround(scene_.boundary.omega * double(n) * dt_ / (2.0 * M_PI));
  r.lo = static_cast<std::size_t>(std::max(1L, kd - kDriveNeighbours));
  r.hi = static_cast<std::size_t>(std::max(1L, kd + kDriveNeighbours));
  return r;
}

void StreamAccumulator::close_segment() {
  const std::size_t L = plan_->length;
  if (segments_ == 0) drive_range_ = drive_range(L);
  DftRange keep = drive_range_;
  const bool plate = scene_.boundary.type == core::BoundaryType::VibratingPlate;  // a drive to keep
  const Periodogram p = periodogram(Z_.data(), L, dt_, options_.hann, V_.data(), plate ? &keep : nullptr);
  if (drive_X_.empty()) drive_X_.assign(keep.X.size(), 0.0);
  for (std::size_t k = 0; k < keep.X.size(); ++k) drive_X_[k] += keep.X[k];
  drive_range_.q = keep.q;
  if (segments_ == 0)
    sum_ = p;
  else
    accumulate(sum_, p, 1.0);
  if (!phase_.empty()) {
    // On whole periods the drive is ordinate kd, and the lock-in is the transform there turned by
    // the segment's first phase: sum (Z - mean) e^{i phase_j} = e^{i phase_0} conj(X_kd), and
    // sum sin, sum cos vanish. A sin and cos per sample were an eighth of analyze_bag's time.
    const std::size_t kd = per_period_ > 1 ? L / per_period_ : 0;
    LockinSums l;
    if (kd > 0 && !options_.hann && kd >= keep.lo && kd - keep.lo < keep.X.size()) {
      for (std::size_t j = 0; j < L; ++j) l.mean += Z_[j];
      l.mean /= double(L);
      const std::complex<double> turned = std::polar(1.0, phase_[0]) * std::conj(keep.X[kd - keep.lo]);
      l.zs = turned.imag(), l.zc = turned.real();
    } else {
      l = lockin_sums(Z_, phase_, L);
    }
    lock_zs_ += l.zs, lock_zc_ += l.zc, lock_s_ += l.s, lock_c_ += l.c, lock_ms_ += l.mean * l.s;
    lock_mc_ += l.mean * l.c, lock_m_ += l.mean;
  }
  ++segments_;
  erase_front(Z_, L), erase_front(V_, L), erase_front(phase_, L);
}

Periodogram StreamAccumulator::spectrum(std::size_t length, double lockin[2], DriveOrdinates* drive) const {
  lockin[0] = lockin[1] = 0.0;
  if (drive) *drive = DriveOrdinates{};
  if (segments_ > 0) {
    Periodogram out = sum_;
    const double S = double(segments_);
    accumulate(out, out, 1.0 / S - 1.0);
    out.segments = segments_;
    // The record's mean is the segments' (equal lengths): sum (Z - mean) sin = sum over
    // segments of their centred sums plus (mean_s - mean) sum sin.
    const double mean = lock_m_ / S, scale = 2.0 / (S * double(plan_->length));
    lockin[0] = scale * (lock_zs_ + lock_ms_ - mean * lock_s_);
    lockin[1] = scale * (lock_zc_ + lock_mc_ - mean * lock_c_);
    if (drive && !drive_X_.empty()) {
      drive->lo = drive_range_.lo;
      for (const std::complex<double>& X : drive_X_) drive->P.push_back(drive_range_.q / S * std::norm(X));
    }
    return out;
  }
  if (Z_.size() < 2) return Periodogram{};
  std::size_t n = Z_.size() - 1;  // one sample past the transformed ones is their end state
  if (length > 0) n = std::min(n, length);
  n = fft_length(n, per_period_);
  if (n < 2) return Periodogram{};
  DftRange keep = drive_range(n);
  const bool plate = scene_.boundary.type == core::BoundaryType::VibratingPlate;
  Periodogram out = periodogram(Z_.data(), n, dt_, options_.hann, V_.data(), plate ? &keep : nullptr);
  if (drive && !keep.X.empty()) {
    drive->lo = keep.lo;
    for (const std::complex<double>& X : keep.X) drive->P.push_back(keep.q * std::norm(X));
  }
  if (!phase_.empty()) {
    const LockinSums l = lockin_sums(Z_, phase_, n);
    lockin[0] = l.zs * 2.0 / double(n), lockin[1] = l.zc * 2.0 / double(n);
  }
  return out;
}

}  // namespace granular_langevin::analysis
