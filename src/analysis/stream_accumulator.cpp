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

void erase_front(std::vector<double>& v, std::size_t n) {
  v.erase(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(std::min(n, v.size())));
}
}  // namespace

void MomentSums::add(const MomentSums& o) {
  if (n == 0.0) work_first = o.work_first;
  if (o.n > 0.0) work_last = o.work_last;
  n += o.n, E_K += o.E_K, E_K_x += o.E_K_x, Z += o.Z, Z2 += o.Z2, V += o.V, V2 += o.V2;
  lock += o.lock, lock_n += o.lock_n;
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
    half_step_ = 0.5 * scene.boundary.omega * dt;
    step_ = std::polar(1.0, 2.0 * half_step_);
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
    if (phase)
      for (std::size_t k = j; k < j + m; ++k) {
        if (have_last_) b.lock += (Z[k] - last_Z_) * last_turn_, b.lock_n += 1.0;
        const std::uint64_t index = count_ + (k - j);
        last_turn_ =
            index % kDecideEvery == 0 || !have_last_ ? std::polar(1.0, phase[k] + half_step_) : last_turn_ * step_;
        last_Z_ = Z[k], have_last_ = true;
      }
    if (work) b.work_last = work[j + m - 1];
    b.n += double(m);
    count_ += m;
    Z_.insert(Z_.end(), Z + j, Z + j + m);
    V_.insert(V_.end(), V + j, V + j + m);
    if (options_.cross_E_K) E_.insert(E_.end(), E_K + j, E_K + j + m);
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

void StreamAccumulator::close_segment() {
  const std::size_t L = plan_->length;
  const Periodogram p =
      periodogram(Z_.data(), L, dt_, options_.hann, V_.data(), options_.cross_E_K ? E_.data() : nullptr);
  if (segments_ == 0)
    sum_ = p;
  else
    accumulate(sum_, p, 1.0);
  ++segments_;
  erase_front(Z_, L), erase_front(V_, L);
  if (options_.cross_E_K) erase_front(E_, L);
}

Periodogram StreamAccumulator::spectrum(std::size_t length) const {
  if (segments_ > 0) {
    Periodogram out = sum_;
    accumulate(out, out, 1.0 / double(segments_) - 1.0);
    out.segments = segments_;
    return out;
  }
  if (Z_.size() < 2) return Periodogram{};
  std::size_t n = Z_.size() - 1;  // one sample past the transformed ones is their end state
  if (length > 0) n = std::min(n, length);
  n = fft_length(n, per_period_);
  if (n < 2) return Periodogram{};
  return periodogram(Z_.data(), n, dt_, options_.hann, V_.data(), options_.cross_E_K ? E_.data() : nullptr);
}

// By parts, sum_j (Z_j - Zbar) e^{i phase_j} less its end term is the differences' sum over
// 2 i sin(w dt / 2) (docs/physics.md §3.2), and (X, Y) = (2/n) (Im, Re) of it.
double StreamAccumulator::lockin_X(const MomentSums& m) const {
  return m.lock_n > 0.0 ? m.lock.real() / (std::sin(half_step_) * m.lock_n) : std::nan("");
}

double StreamAccumulator::lockin_Y(const MomentSums& m) const {
  return m.lock_n > 0.0 ? -m.lock.imag() / (std::sin(half_step_) * m.lock_n) : std::nan("");
}

}  // namespace granular_langevin::analysis
