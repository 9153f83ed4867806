#include "granular_langevin/analysis/record_analysis.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <utility>
#include <vector>

#include "granular_langevin/core/measure/batch_means.hpp"
#include "granular_langevin/core/measure/hard_sphere_box.hpp"
#include "granular_langevin/core/measure/lockin.hpp"
#include "granular_langevin/core/platform/huge_pages.hpp"

namespace granular_langevin::analysis {

namespace {

// A noise intensity below this fraction of the FDT level is round-off in the samples, not a gas.
constexpr double kRoundOffNoise = 1e-12;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Display spectrum and Whittle fits per band from a.spectrum, a.excluded and the moments
// (shared by one record and by merged replicas).
void fit_spectrum(RecordAnalysis& a, const core::Scene& s, const AnalysisOptions& opt) {
  const double M = double(s.N) * s.mass, g = s.gravity, N = double(s.N);
  const double c_over_g = a.c / g, dt = a.dt;
  const std::size_t K = a.spectrum.w.size();
  // Display: scaled, log-binned (the ordinates only: the end states are twice their size).
  Periodogram scaled;
  scaled.w.resize(K), scaled.P.resize(K);
  for (std::size_t k = 0; k < K; ++k)
    scaled.w[k] = a.spectrum.w[k] * c_over_g, scaled.P[k] = a.spectrum.P[k] / a.psd_scale;
  a.display = log_bin(scaled, a.excluded, opt.bins_per_decade);

  // Whittle fits per band, from a moment start: Var V / Var Z = Omega^2 under the model.
  const double var_z = a.Z_var.value, var_v = a.V_var;
  LangevinParams start;
  start.Omega = std::sqrt(var_v / var_z);
  start.mu = start.Omega;
  start.A = 2.0 * start.mu * var_v;
  const double kappa = 2.0 * a.kT / M;  // FDT: A = 2 mu kT / M
  const double nyquist = M_PI / dt;
  a.fits.clear();
  for (const auto& [lo, hi] : opt.bands) {
    BandFit b;
    b.lo = lo, b.hi = hi;
    WhittleOptions w;
    w.w_lo = lo / c_over_g;
    w.w_hi = std::min(hi / c_over_g, 0.999 * nyquist);
    // The FDT fit first (two parameters, the firmer footing), then the free fit from it too.
    WhittleOptions constrained = w;
    constrained.fdt_kappa = kappa;
    b.fdt = whittle_fit(a.spectrum, a.excluded, constrained, start);
    if (b.fdt.ok) w.more_starts.push_back(b.fdt.params);
    b.free = whittle_fit(a.spectrum, a.excluded, w, start);
    if (b.free.ok && !b.fdt.ok) {
      constrained.more_starts.push_back(b.free.params);
      b.fdt = whittle_fit(a.spectrum, a.excluded, constrained, start);
    }
    b.hi_fitted = w.w_hi * c_over_g;
    b.c_over_g = c_over_g;
    b.amplitude_scale = N / (a.c * g);
    if (opt.gle) b.gle = compare_gle(a.spectrum, a.excluded, w.w_lo, w.w_hi, b.free.ok ? b.free.params : start);
    if (opt.partial) b.partial = fit_partial(a.spectrum, a.excluded, w.w_lo, w.w_hi, b.free.ok ? b.free.params : start);
    // A resonance or damping rate above the Nyquist frequency is nothing the sampling resolves:
    // the fit found a shape in the band's tail, not the COM's oscillator.
    for (WhittleFit* f : {&b.free, &b.fdt}) {
      const double top = std::max(f->params.Omega, f->params.mu);
      if (f->ok && !(top < nyquist)) {
        char what[200];
        std::snprintf(what, sizeof what,
                      "the fitted %s (%.3g in omega-hat) lies above the Nyquist frequency (%.3g): the "
                      "sampling cannot resolve it, so the band does not identify the model",
                      f->params.Omega >= f->params.mu ? "Omega" : "mu", top * c_over_g, nyquist * c_over_g);
        f->ok = false, f->message = what;
      }
    }
    b.mu_hat.value = b.free.params.mu * c_over_g, b.mu_hat.error = b.free.mu_err * c_over_g;
    b.omega_hat.value = b.free.params.Omega * c_over_g, b.omega_hat.error = b.free.Omega_err * c_over_g;
    b.amplitude.value = b.free.params.A * b.amplitude_scale, b.amplitude.error = b.free.A_err * b.amplitude_scale;
    b.mu_hat_fdt.value = b.fdt.params.mu * c_over_g, b.mu_hat_fdt.error = b.fdt.mu_err * c_over_g;
    b.omega_hat_fdt.value = b.fdt.params.Omega * c_over_g, b.omega_hat_fdt.error = b.fdt.Omega_err * c_over_g;
    b.fdr_ratio.value = b.free.params.A * M / (2.0 * b.free.params.mu * a.kT);
    if (b.free.cov_log.rows() == 3) {
      const auto& C = b.free.cov_log;
      b.fdr_ratio.error = b.fdr_ratio.value * std::sqrt(std::max(0.0, C(0, 0) + C(2, 2) - 2.0 * C(0, 2)));
    }
    if (b.fdr_ratio.value < kRoundOffNoise) {
      // Nothing but round-off in the band (rods riding the plate move only with the drive):
      // whatever the fit found there, it is not a measurement, and not a damping regime.
      char what[160];
      std::snprintf(what, sizeof what,
                    "no fluctuation in this band: its noise intensity is %.1e of the FDT level "
                    "(round-off), so the COM moves only with the drive",
                    b.fdr_ratio.value);
      for (WhittleFit* f : {&b.free, &b.fdt}) f->ok = false, f->message = what;
    }
    // A fit that failed reports no numbers (NaN here, null in JSON): a plot leaves a gap where
    // the starting point or a runaway's last step would stretch its axis.
    constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
    if (!b.free.ok) {
      for (core::Estimate* e : {&b.mu_hat, &b.omega_hat, &b.amplitude, &b.fdr_ratio}) *e = {kNone, kNone};
      b.free.gof_chi2_per_dof = b.free.gof_p_value = kNone;
    }
    if (!b.fdt.ok)
      for (core::Estimate* e : {&b.mu_hat_fdt, &b.omega_hat_fdt}) *e = {kNone, kNone};
    a.fits.push_back(b);
  }
}

// The first band's verdict on the whole analysis, and the forecast of the stream time a fit
// needs (per replica: the pooled information grows with each replica's length).
void first_band_verdict(RecordAnalysis& a) {
  a.ok = !a.fits.empty() && a.fits.front().free.ok;
  a.message = a.ok ? "" : (a.fits.empty() ? "no band" : a.fits.front().free.message);
  a.needed_sim_time = a.ok             ? 0.0
                      : a.fits.empty() ? std::numeric_limits<double>::quiet_NaN()
                                       : a.fits.front().free.record_factor * a.sim_time / double(a.replicas);
}

// A record that is not a steady state is not what the model describes, whatever its fits say:
// not ok, and the steady-state note leads the message.
// Nor is any band's fit: each is not ok with that reason, and keeps its numbers (what the
// record holds, not a measurement of the model's parameters).
void not_steady_is_not_ok(RecordAnalysis& a) {
  if (!a.steady.steady || *a.steady.steady) return;
  a.message = a.message.empty() ? a.steady.note : a.steady.note + "; and " + a.message;
  a.ok = false;
  for (BandFit& b : a.fits)
    for (WhittleFit* f : {&b.free, &b.fdt})
      f->message = f->ok ? a.steady.note : a.steady.note + "; and " + f->message, f->ok = false;
}

// zeta, theta, scaled P_b, sigma-hats and K_CM ratios from the lock-in sums, the noise PSD at
// the drive, P_b and the moments (shared by one record and by merged replicas).
void plate_derived(PlateAnalysis& p, const RecordAnalysis& a, const core::Scene& s) {
  const double M = double(s.N) * s.mass, g = s.gravity, m = s.mass, N = double(s.N);
  const double A0 = s.boundary.amplitude, wd = s.boundary.omega;
  p.drive_omega_hat = wd * a.c / g;
  p.A0_omega_over_c = A0 * wd / a.c;
  // zeta less the noise's bias (its error and theta's came with the lock-in).
  const double R2 = p.lockin_X * p.lockin_X + p.lockin_Y * p.lockin_Y;
  p.zeta.value = std::sqrt(std::max(0.0, R2 - p.lockin_noise)) / A0;
  p.zeta_bias = R2 > 0.0 ? p.lockin_noise / R2 : 0.0;
  const double scale = M * g * A0 * wd;
  p.P_b_scaled = {p.P_b.value / scale, p.P_b.error / scale};
  p.sigma_hat = {p.zeta.value * p.drive_omega_hat, p.zeta.error * p.drive_omega_hat};
  const double sp = 2.0 * a.c / (M * g * A0 * A0 * wd * wd);
  p.sigma_hat_P_b = {p.P_b.value * sp, p.P_b.error * sp};
  // excess = k zeta^2 / E_K: d excess / d zeta = 2 k zeta / E_K (no division by zeta, which
  // is 0 when the response is below its noise).
  const double k = N * m * A0 * A0 * wd * wd / 4.0, zeta = p.zeta.value, excess = k * zeta * zeta / a.E_K.value;
  p.K_CM_over_E_K_model = {1.0 + excess,
                           std::hypot(2.0 * k * zeta * p.zeta.error / a.E_K.value, excess * a.E_K.error / a.E_K.value)};
}

}  // namespace

// ---- SampleRecord -------------------------------------------------------------------------

StreamOptions AnalysisOptions::stream() const {
  StreamOptions o;
  o.blocks = blocks, o.hann = hann, o.segment_length = segment_length;
  o.cross_E_K = partial;
  o.lowest_band = 0.0;
  for (const auto& [lo, hi] : bands)
    if (lo > 0.0 && (o.lowest_band == 0.0 || lo < o.lowest_band)) o.lowest_band = lo;
  return o;
}

bool SampleRecord::has_plate() const { return scene_.boundary.type == core::BoundaryType::VibratingPlate; }

void SampleRecord::configure(const AnalysisOptions& options, std::shared_ptr<SegmentPlan> plan, bool leads) {
  options_ = options;
  if (plan) plan_ = std::move(plan);
  leads_ = leads;
}

void SampleRecord::clear() {
  for (auto* v : {&Z_, &V_, &E_K_, &E_K_x_, &phase_, &work_, &ring_Z_, &ring_V_, &ring_E_K_, &ring_E_K_x_, &ring_phase_,
                  &ring_work_})
    v->clear();
  ring_head_ = 0;
  consumed_ = 0;
  acc_.reset();
}

void SampleRecord::consume() {
  std::size_t n = Z_.size();
  if (has_plate()) n = std::min(n, phase_.size());
  if (has_horizontal()) n = std::min(n, E_K_x_.size());
  if (n == 0) return;
  if (!acc_) acc_.emplace(scene_, dt_, options_.stream(), plan_, leads_);
  const bool plate = has_plate(), horizontal = has_horizontal();
  acc_->add(Z_.data(), V_.data(), E_K_.data(), horizontal ? E_K_x_.data() : nullptr, plate ? phase_.data() : nullptr,
            plate ? work_.data() : nullptr, n);
  if (options_.last > 0) {
    std::vector<double>* src[6] = {&Z_, &V_, &E_K_, &E_K_x_, &phase_, &work_};
    std::vector<double>* ring[6] = {&ring_Z_, &ring_V_, &ring_E_K_, &ring_E_K_x_, &ring_phase_, &ring_work_};
    const bool used[6] = {true, true, true, horizontal, plate, plate};
    const std::size_t W = options_.last;
    for (std::size_t j = 0; j < n; ++j) {
      const bool full = ring_Z_.size() == W;
      for (int c = 0; c < 6; ++c) {
        if (!used[c]) continue;
        if (full)
          (*ring[c])[ring_head_] = (*src[c])[j];
        else
          ring[c]->push_back((*src[c])[j]);
      }
      if (full) ring_head_ = (ring_head_ + 1) % W;
    }
  }
  for (auto* v : {&Z_, &V_, &E_K_, &E_K_x_, &phase_, &work_})
    v->erase(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(std::min(n, v->size())));
  consumed_ += n;
}

std::optional<StreamAccumulator> SampleRecord::window_accumulator() const {
  if (ring_Z_.empty()) return std::nullopt;
  // Its own stream, on the record's segment length once that is decided.
  AnalysisOptions o = options_;
  if (plan_->length > 0) o.segment_length = plan_->length;
  StreamAccumulator w(scene_, dt_, o.stream(), std::make_shared<SegmentPlan>(), true);
  const std::size_t W = ring_Z_.size();
  const auto unrolled = [&](const std::vector<double>& r) {
    std::vector<double> out;
    if (r.empty()) return out;
    out.reserve(W);
    out.insert(out.end(), r.begin() + static_cast<std::ptrdiff_t>(ring_head_), r.end());
    out.insert(out.end(), r.begin(), r.begin() + static_cast<std::ptrdiff_t>(ring_head_));
    return out;
  };
  const std::vector<double> Z = unrolled(ring_Z_), V = unrolled(ring_V_), EK = unrolled(ring_E_K_),
                            EKx = unrolled(ring_E_K_x_), ph = unrolled(ring_phase_), work = unrolled(ring_work_);
  w.add(Z.data(), V.data(), EK.data(), EKx.empty() ? nullptr : EKx.data(), ph.empty() ? nullptr : ph.data(),
        work.empty() ? nullptr : work.data(), W);
  return w;
}

void SampleRecord::note_lost(std::uint64_t a, std::uint64_t b) {
  // Merged into the sorted, disjoint runs: an index lost on several channels is one lost sample.
  auto it = std::lower_bound(lost_runs_.begin(), lost_runs_.end(), std::make_pair(a, a));
  if (it != lost_runs_.begin() && std::prev(it)->second >= a) --it;
  while (it != lost_runs_.end() && it->first <= b) {
    a = std::min(a, it->first), b = std::max(b, it->second);
    it = lost_runs_.erase(it);
  }
  lost_runs_.insert(it, {a, b});
}

void SampleRecord::track(int channel, std::uint64_t first, std::size_t n) {
  Seen& c = seen_[channel];
  if (!c.any) {
    c.any = true;  // a late subscriber: what came before it was never expected
  } else if (first > c.end) {
    note_lost(c.end, first);
    c.lost += first - c.end;
  } else if (first < c.end && channel == 0) {
    // The stream restarted (a reset: indices from 0 again): one gap, and its losses so far kept.
    gaps_before_ += lost_runs_.size() + 1;
    lost_before_ += lost_in_runs();
    lost_runs_.clear();
    seen_[0] = Seen{true};  // the com account is per stream, as the simulator's /status count
    seen_[1] = seen_[2] = Seen{};
    end.reset();  // the old stream's end says nothing of the new one
  }
  if (first < c.end && channel != 0) {  // an overlap of a side channel: nothing new is lost
    c.end = std::max(c.end, first + n);
  } else {
    c.end = first + n;
  }
  if (channel == 0) c.received += n;
}

std::uint64_t SampleRecord::gaps() const { return gaps_before_ + lost_runs_.size(); }

std::uint64_t SampleRecord::lost_samples() const { return lost_before_ + lost_in_runs(); }

std::uint64_t SampleRecord::lost_in_runs() const {
  std::uint64_t n = 0;
  for (const auto& [a, b] : lost_runs_) n += b - a;
  return n;
}

bool SampleRecord::append_com(std::uint64_t first, double t_first, double dt, const std::vector<double>& z,
                              const std::vector<double>& v, const std::vector<double>& ek, double stamp) {
  return take(Batch{0, first, t_first, dt, stamp, z, v, ek});
}

bool SampleRecord::append_plate(std::uint64_t first, const std::vector<double>& ph, const std::vector<double>& w) {
  return take(Batch{1, first, 0.0, 0.0, 0.0, ph, w, {}});
}

bool SampleRecord::append_horizontal(std::uint64_t first, const std::vector<double>& ekx) {
  return take(Batch{2, first, 0.0, 0.0, 0.0, ekx, {}, {}});
}

bool SampleRecord::take(Batch&& batch) {
  const bool restart = batch.channel == 0 && restarts(batch.first, batch.stamp);
  if (restart) flush();  // what is held belongs to the old stream
  if (batch.channel == 0 && (restart || !(batch.stamp <= newest_stamp_))) newest_stamp_ = batch.stamp;
  if (ahead(batch)) {
    held_.push_back(std::move(batch));
    if (held_.size() <= kMaxHeld) return true;
    // Too many held: the batch before the earliest one is lost, not late.
    const auto earliest =
        std::min_element(held_.begin(), held_.end(), [](const Batch& x, const Batch& y) { return x.first < y.first; });
    const Batch oldest = std::move(*earliest);
    held_.erase(earliest);
    const bool ok = append_now(oldest);
    return release_held() && ok;
  }
  const bool ok = append_now(batch, restart);
  return release_held() && ok;
}

bool SampleRecord::release_held() {
  bool ok = true;
  for (bool moved = true; moved;) {
    moved = false;
    for (auto it = held_.begin(); it != held_.end(); ++it) {
      if (ahead(*it)) continue;
      const Batch batch = std::move(*it);
      held_.erase(it);
      ok &= append_now(batch);
      moved = true;
      break;
    }
  }
  return ok;
}

void SampleRecord::flush() {
  while (!held_.empty()) {
    const auto earliest =
        std::min_element(held_.begin(), held_.end(), [](const Batch& x, const Batch& y) { return x.first < y.first; });
    const Batch batch = std::move(*earliest);
    held_.erase(earliest);
    append_now(batch);
    release_held();
  }
}

bool SampleRecord::append_now(const Batch& batch, bool restart) {
  if (batch.channel == 0)
    return append_com_now(batch.first, batch.t_first, batch.dt, batch.a, batch.b, batch.c, restart);
  if (batch.channel == 1) {
    std::vector<double>* dst[2] = {&phase_, &work_};
    const std::vector<double>* src[2] = {&batch.a, &batch.b};
    return append_side(1, batch.first, dst, src, 2);
  }
  std::vector<double>* dst[1] = {&E_K_x_};
  const std::vector<double>* src[1] = {&batch.a};
  return append_side(2, batch.first, dst, src, 1);
}

bool SampleRecord::append_com_now(std::uint64_t first, double t_first, double dt, const std::vector<double>& z,
                                  const std::vector<double>& v, const std::vector<double>& ek, bool restart) {
  const std::uint64_t seen_end = seen_[0].end;
  if (seen_[0].any && first < seen_end && !restart) {
    // Indices the stream has passed (a restart starts at 0): a batch sent twice, or one come
    // late after its successors (its samples stay counted as lost). Kept once, by index: the
    // record goes on, and only what lies past the newest index is new.
    const std::size_t old = static_cast<std::size_t>(std::min<std::uint64_t>(seen_end - first, z.size()));
    repeated_samples_ += old;
    if (old == z.size()) return true;
    const auto tail = [old](const std::vector<double>& x) {
      return std::vector<double>(x.begin() + std::ptrdiff_t(old), x.end());
    };
    return append_com_now(seen_end, t_first + double(old) * dt, dt, tail(z), tail(v), tail(ek), false);
  }
  track(0, first, z.size());
  const bool fresh = consumed_ == 0 && Z_.empty() && phase_.empty() && E_K_x_.empty();
  bool ok = true;
  if (fresh) {
    first_ = first;
  } else if (first != pending_first() + Z_.size()) {
    // A jump (lost messages) or a restart of the stream (reset): start a new record here.
    ok = false;
    clear();
    first_ = first;
  }
  if (consumed_ == 0 && Z_.empty()) t_first_ = t_first, dt_ = dt;
  Z_.insert(Z_.end(), z.begin(), z.end());
  V_.insert(V_.end(), v.begin(), v.end());
  E_K_.insert(E_K_.end(), ek.begin(), ek.end());
  consume();
  return ok;
}

void SampleRecord::restart_at(std::uint64_t first) {
  const std::size_t drop = static_cast<std::size_t>(first - pending_first());
  std::vector<double> keep[6];
  std::vector<double>* ch[6] = {&Z_, &V_, &E_K_, &E_K_x_, &phase_, &work_};
  for (int c = 0; c < 6; ++c)
    if (ch[c]->size() > drop) keep[c].assign(ch[c]->begin() + static_cast<std::ptrdiff_t>(drop), ch[c]->end());
  const double t = t_first_ + double(consumed_ + drop) * dt_;
  clear();
  for (int c = 0; c < 6; ++c) *ch[c] = std::move(keep[c]);
  first_ = first;
  t_first_ = t;
}

bool SampleRecord::append_side(int channel, std::uint64_t first, std::vector<double>* const* dst,
                               const std::vector<double>* const* src, int channels) {
  // Side channels (plate, horizontal) come in their own messages, possibly before or after the
  // com batch of the same indices. Overlap with what is there is skipped; a side channel that
  // starts later than the record (a late subscriber) trims the record's start to it.
  const bool fresh_channel = !seen_[channel].any;
  track(channel, first, src[0]->size());
  const std::uint64_t expected = pending_first() + dst[0]->size();
  std::size_t skip = 0;
  bool ok = true;
  if (first < expected) {
    skip = static_cast<std::size_t>(expected - first);
    if (skip >= src[0]->size()) return true;  // all seen already
  } else if (first > expected) {
    // A gap in this channel (counted in track), or a late start: the record restarts at it,
    // keeping what the other channels hold from there on.
    ok = fresh_channel && consumed_ == 0 && first <= pending_first() + Z_.size();
    if (first > pending_first() + Z_.size()) {
      clear();
      first_ = first;
      t_first_ = 0.0;  // set by the com batch that starts here
    } else {
      restart_at(first);
    }
  }
  for (int c = 0; c < channels; ++c) dst[c]->insert(dst[c]->end(), src[c]->begin() + skip, src[c]->end());
  consume();
  return ok;
}

// ---- analysis -----------------------------------------------------------------------------

namespace {

// Value over the whole stream and its batch-means standard error over the complete blocks
// (lag-1 corrected: core/measure/batch_means.hpp); the block values into `values` if given.
template <class F>
core::Estimate block_estimate(const StreamAccumulator& acc, const MomentSums& total, F&& value,
                              std::vector<double>* values = nullptr) {
  core::Estimate e{value(total), kNaN};
  const std::vector<MomentSums>& blocks = acc.blocks();
  if (blocks.size() < 2) return e;
  std::vector<double> means(blocks.size());
  for (std::size_t b = 0; b < blocks.size(); ++b) means[b] = value(blocks[b]);
  e.error = core::batch_means_error(means).error;
  if (values) *values = std::move(means);
  return e;
}

// What one stream measured, before any fit: moments, the spectrum and its excluded ordinates,
// and the plate's lock-in and power or the thermal wall's ratios. `length` caps a spectrum of
// held samples (replicas cut to one length before their first segments). False, with
// a.message saying why, if the stream is too short.
bool measure(const StreamAccumulator& acc, const core::Scene& s, double t_first, std::size_t length,
             RecordAnalysis& a) {
  const double dt = a.dt;
  const std::uint64_t n = acc.samples();
  // What a too-short record has, and the duration `need` samples take at its spacing (the
  // stream samples t = 0 too).
  const auto too_few = [&](const char* what, std::uint64_t have, std::size_t need) {
    std::ostringstream os;
    os << "fewer than 64 samples" << what << ": " << have;
    if (dt > 0.0)
      os << ", one every " << dt << " time units (" << need << " need a duration of at least " << double(need - 1) * dt
         << ")";
    return os.str();
  };
  if (n < 64 || !(dt > 0.0)) {
    a.message = too_few("", n, 64);
    return false;
  }
  a.spectrum = acc.spectrum(length);
  const std::size_t pp = acc.per_period();
  if (a.spectrum.n < 64) {
    const std::size_t need = (64 + pp - 1) / pp * pp;
    a.message = too_few(pp > 1 ? " in whole plate periods" : "", a.spectrum.n, need);
    return false;
  }
  a.samples = n;
  a.sim_time = double(n) * dt;
  // Moments with batch-means errors, the steady-state test on their block means, and the
  // scales (c, kT) every later stage uses.
  const MomentSums t = acc.total();
  const double M = double(s.N) * s.mass, shift = acc.z_shift();
  const auto mean_EK = [](const MomentSums& b) { return b.E_K / b.n; };
  const auto mean_Z = [shift](const MomentSums& b) { return shift + b.Z / b.n; };
  const auto var_Z = [](const MomentSums& b) { return std::max(0.0, b.Z2 / b.n - (b.Z / b.n) * (b.Z / b.n)); };
  const auto K_CM = [M](const MomentSums& b) { return 0.5 * M * b.V2 / b.n; };
  core::SteadyInput in;  // the block means of E_K and Z are also the steady-state test's
  a.E_K = block_estimate(acc, t, mean_EK, &in.E_K);
  a.Z_mean = block_estimate(acc, t, mean_Z, &in.Z);
  a.Z_var = block_estimate(acc, t, var_Z, &in.Z_var);
  a.K_CM = block_estimate(acc, t, K_CM, &in.V2);  // M V^2 / 2: its trend is V_z^2's
  if (s.dimension >= 2) {                         // in 3D E_K_x is the horizontal part, x and y together
    a.E_K_x = block_estimate(acc, t, [](const MomentSums& b) { return b.E_K_x / b.n; });
    a.E_K_z = block_estimate(acc, t, [](const MomentSums& b) { return (b.E_K - b.E_K_x) / b.n; });
  }
  in.block_time = double(acc.block_length()) * dt;
  in.warmup = t_first;                                              // all the stream ran before the record
  in.gas_time = std::sqrt(2.0 * a.E_K.value / s.mass) / s.gravity;  // c/g
  a.steady = core::steady_state(in);
  a.c = std::sqrt(2.0 * a.E_K.value / s.mass);
  a.kT = 2.0 * a.E_K.value / double(s.dimension);  // docs/physics.md §0
  a.sim_time_c_over_g = a.sim_time / (a.c / s.gravity);
  a.psd_scale = std::pow(a.c, 5) / (double(s.N) * s.gravity * s.gravity * s.gravity);
  a.V_var = std::max(0.0, t.V2 / t.n - (t.V / t.n) * (t.V / t.n));
  a.segment_length = acc.segment_length();

  // The ordinates left out of fits: k = 0 and the drive, its harmonics and their aliases.
  const std::size_t K = a.spectrum.w.size();
  a.excluded.assign(K, false);
  a.excluded[0] = true;
  const double dw = 2.0 * M_PI / (double(a.spectrum.n) * dt), ws = 2.0 * M_PI / dt;
  const bool plate = s.boundary.type == core::BoundaryType::VibratingPlate;
  if (plate) {
    const double wd = s.boundary.omega;
    for (int j = 1; j <= 64; ++j) {
      double f = std::fmod(j * wd, ws);
      f = std::min(f, ws - f);
      const long k0 = std::lround(f / dw);
      for (long k = k0 - 1; k <= k0 + 1; ++k)
        if (k >= 0 && k < long(K)) a.excluded[k] = true;
    }
  }
  // K_CM over an energy, per block: the ratio's own batch means (its parts fluctuate together).
  const auto kcm_over = [&](auto energy) {
    return block_estimate(acc, t, [&](const MomentSums& b) { return K_CM(b) / energy(b); });
  };
  if (plate) {
    PlateAnalysis p;
    // Lock-in by parts over every sample (docs/physics.md §3.2), with errors along and across
    // the response from the complete blocks' pieces.
    p.lockin_X = acc.lockin_X(t), p.lockin_Y = acc.lockin_Y(t);
    std::vector<double> bx, by;
    for (const MomentSums& b : acc.blocks()) bx.push_back(acc.lockin_X(b)), by.push_back(acc.lockin_Y(b));
    const core::LockinResponse response = core::lockin_response(p.lockin_X, p.lockin_Y, bx, by, s.boundary.amplitude);
    p.zeta = response.zeta, p.theta = response.theta, p.lockin_noise = response.noise;
    // Plate power from the cumulative work, with batch-means errors.
    p.P_b =
        block_estimate(acc, t, [dt](const MomentSums& b) { return (b.work_last - b.work_first) / ((b.n - 1.0) * dt); });
    p.K_CM_over_E_K = kcm_over(mean_EK);
    a.plate = p;
  } else if (s.boundary.type == core::BoundaryType::ThermalWall) {
    ThermalAnalysis th;
    // K_CM / (kT / 2) with kT = 2 E_K / dimension.
    const double f = double(s.dimension);
    const core::Estimate r1 = kcm_over(mean_EK);
    th.K_CM_over_kT_half = {f * r1.value, f * r1.error};
    if (s.dimension >= 2) {
      th.K_CM_over_Kz = kcm_over([](const MomentSums& b) { return (b.E_K - b.E_K_x) / b.n; });
      if (s.dimension == 2) th.lambda = core::bromberg_meerson_lambda(s);  // a 2D result
    } else {
      th.K_CM_over_Kz = r1;
    }
    a.thermal = th;
  }
  return true;
}

// The fits and verdicts on what was measured (one stream, or replicas pooled).
void finish(RecordAnalysis& a, const core::Scene& s, const AnalysisOptions& opt) {
  fit_spectrum(a, s, opt);
  if (a.plate) plate_derived(*a.plate, a, s);
  if (a.thermal) a.thermal->kcm_rescale = s.mass * a.c * a.c / (4.0 * a.K_CM.value);
  first_band_verdict(a);
  not_steady_is_not_ok(a);
}

// The record's header fields; true unless its stream collapsed and is refused.
bool describe(const SampleRecord& rec, const AnalysisOptions& opt, RecordAnalysis& a) {
  a.dimension = rec.scene().dimension;
  a.end = rec.end;
  a.dt = rec.dt();
  if (rec.end && rec.end->collapsed && !opt.before_collapse) {
    a.refused = true;
    a.message = core::collapse_refusal(*rec.end, "--before-collapse (before_collapse:=true)");
    return false;
  }
  a.gaps = rec.gaps();
  a.lost_samples = rec.lost_samples();
  a.unverified_samples = rec.unverified_samples;
  a.repeated_samples = rec.repeated_samples();
  return true;
}

// One record measured: its whole stream, or with opt.last its window; `length` as in measure.
bool measure_record(const SampleRecord& rec, const AnalysisOptions& opt, std::size_t length, RecordAnalysis& a) {
  if (!describe(rec, opt, a)) return false;
  if (opt.last > 0) {
    const std::optional<StreamAccumulator> w = rec.window_accumulator();
    if (!w) return measure(StreamAccumulator(), rec.scene(), 0.0, 0, a);
    const double t0 = rec.t_first() + double(rec.size() - w->samples()) * rec.dt();
    return measure(*w, rec.scene(), t0, length, a);
  }
  if (!rec.accumulator()) return measure(StreamAccumulator(), rec.scene(), 0.0, 0, a);
  return measure(*rec.accumulator(), rec.scene(), rec.t_first(), length, a);
}

}  // namespace

RecordAnalysis analyze_record(const SampleRecord& rec, const AnalysisOptions& opt) {
  RecordAnalysis a;
  if (measure_record(rec, opt, 0, a)) finish(a, rec.scene(), opt);
  return a;
}

std::string replica_identity(core::Scene s) {
  s.seed = 0, s.duration = 1.0, s.max_events = 0, s.max_wall_seconds = 0.0;
  return core::scene_to_yaml(s);
}

namespace {

// The replicas' measurements pooled as one record: moments with weights by samples, spectra and
// lock-in sums with weights by segments (those with a spectrum on the common grid).
RecordAnalysis merge_replicas(const std::vector<RecordAnalysis>& parts, const core::Scene& s) {
  const double N = [&] {
    double n = 0.0;
    for (const RecordAnalysis& p : parts) n += double(p.samples);
    return n;
  }();
  std::vector<double> w(parts.size()), ws(parts.size(), 0.0);  // moments', spectra's weights
  std::size_t lead = 0;  // the part whose grid the others' spectra share: the longest spectrum
  for (std::size_t r = 0; r < parts.size(); ++r)
    if (parts[r].spectrum.n * std::size_t(parts[r].spectrum.segments) >
        parts[lead].spectrum.n * std::size_t(parts[lead].spectrum.segments))
      lead = r;
  double S = 0.0;
  for (std::size_t r = 0; r < parts.size(); ++r) {
    w[r] = double(parts[r].samples) / N;
    if (parts[r].spectrum.n == parts[lead].spectrum.n) ws[r] = parts[r].spectrum.segments, S += ws[r];
  }
  for (double& x : ws) x /= S;
  const auto pool = [&](auto get) {
    core::Estimate e{0.0, 0.0};
    for (std::size_t r = 0; r < parts.size(); ++r) {
      const core::Estimate x = get(parts[r]);
      e.value += w[r] * x.value, e.error += w[r] * w[r] * x.error * x.error;
    }
    e.error = std::sqrt(e.error);
    return e;
  };
  RecordAnalysis a = parts[lead];
  a.replicas = static_cast<int>(parts.size());
  a.samples = 0, a.sim_time = 0.0, a.gaps = 0, a.lost_samples = 0;
  a.unverified_samples = 0, a.repeated_samples = 0;
  for (const RecordAnalysis& p : parts)
    a.samples += p.samples, a.sim_time += p.sim_time, a.gaps += p.gaps, a.lost_samples += p.lost_samples,
        a.unverified_samples += p.unverified_samples, a.repeated_samples += p.repeated_samples;
  a.E_K = pool([](const RecordAnalysis& p) { return p.E_K; });
  a.E_K_x = pool([](const RecordAnalysis& p) { return p.E_K_x; });
  a.E_K_z = pool([](const RecordAnalysis& p) { return p.E_K_z; });
  a.Z_mean = pool([](const RecordAnalysis& p) { return p.Z_mean; });
  a.K_CM = pool([](const RecordAnalysis& p) { return p.K_CM; });
  a.Z_var = pool([](const RecordAnalysis& p) { return p.Z_var; });
  a.V_var = 0.0;
  for (std::size_t r = 0; r < parts.size(); ++r) {
    const double dz = parts[r].Z_mean.value - a.Z_mean.value;
    a.Z_var.value += w[r] * dz * dz;  // the pooled variance includes the spread of the means
    a.V_var += w[r] * parts[r].V_var;
  }
  a.c = std::sqrt(2.0 * a.E_K.value / s.mass);
  a.kT = 2.0 * a.E_K.value / double(s.dimension);
  a.sim_time_c_over_g = a.sim_time / (a.c / s.gravity);
  a.psd_scale = std::pow(a.c, 5) / (double(s.N) * std::pow(s.gravity, 3));
  accumulate(a.spectrum, a.spectrum, ws[lead] - 1.0);  // the lead part at its weight
  for (std::size_t r = 0; r < parts.size(); ++r)
    if (r != lead && ws[r] > 0.0) accumulate(a.spectrum, parts[r].spectrum, ws[r]);
  a.spectrum.segments = static_cast<int>(S);
  if (a.plate) {
    PlateAnalysis& pl = *a.plate;
    // The replicas' lock-ins by their samples (each covers all its own), the noise as pool's errors.
    pl.lockin_X = pl.lockin_Y = pl.lockin_noise = 0.0;
    for (std::size_t r = 0; r < parts.size(); ++r) {
      const PlateAnalysis& q = *parts[r].plate;
      pl.lockin_X += w[r] * q.lockin_X, pl.lockin_Y += w[r] * q.lockin_Y,
          pl.lockin_noise += w[r] * w[r] * q.lockin_noise;
    }
    pl.zeta.error = pool([](const RecordAnalysis& p) { return p.plate->zeta; }).error;
    pl.theta = {std::atan2(pl.lockin_Y, pl.lockin_X),
                pool([](const RecordAnalysis& p) { return p.plate->theta; }).error};
    pl.P_b = pool([](const RecordAnalysis& p) { return p.plate->P_b; });
    pl.K_CM_over_E_K = pool([](const RecordAnalysis& p) { return p.plate->K_CM_over_E_K; });
  }
  if (a.thermal) {
    a.thermal->K_CM_over_kT_half = pool([](const RecordAnalysis& p) { return p.thermal->K_CM_over_kT_half; });
    a.thermal->K_CM_over_Kz = pool([](const RecordAnalysis& p) { return p.thermal->K_CM_over_Kz; });
  }
  // Steady only if every replica is; the first that is not says why.
  a.steady = core::SteadyState{};
  bool all_known = true, all_steady = true;
  for (std::size_t r = 0; r < parts.size(); ++r) {
    const core::SteadyState& p = parts[r].steady;
    all_known &= p.steady.has_value();
    if (p.steady && !*p.steady && all_steady) {
      all_steady = false;
      a.steady = p;
      a.steady.note = "replica " + std::to_string(r) + ": " + p.note;
    }
  }
  if (all_steady && all_known) a.steady.steady = true;
  return a;
}
}  // namespace

void stream_into(core::SampleStream& stream, SampleRecord& record, std::size_t batch) {
  std::vector<core::Sample> samples;
  std::vector<double> Z, V, EK, EKx, phase, work;
  while (!stream.done()) {
    samples.clear();
    const std::uint64_t first = stream.next_index();
    stream.produce(batch, samples);
    if (samples.empty()) break;
    Z.clear(), V.clear(), EK.clear(), EKx.clear(), phase.clear(), work.clear();
    for (const core::Sample& x : samples)
      Z.push_back(x.Z), V.push_back(x.V_z), EK.push_back(x.E_K), EKx.push_back(x.E_K_x), phase.push_back(x.plate_phase),
          work.push_back(x.plate_work);
    record.append_com(first, samples.front().t, stream.interval(), Z, V, EK);
    if (record.has_plate()) record.append_plate(first, phase, work);
    if (record.has_horizontal()) record.append_horizontal(first, EKx);
  }
}

RecordAnalysis analyze_replicas(const std::vector<SampleRecord>& records, const AnalysisOptions& opt) {
  if (records.empty()) throw std::invalid_argument("no records");
  if (records.size() == 1) return analyze_record(records.front(), opt);
  // Replicas are the same scene apart from seed and length, sampled at the same interval.
  std::map<std::uint64_t, std::size_t> seeds;  // seed -> first record with it
  for (std::size_t k = 0; k < records.size(); ++k) {
    const SampleRecord& r = records[k];
    if (replica_identity(r.scene()) != replica_identity(records.front().scene()))
      throw std::invalid_argument("the records are not replicas of one scene");
    if (r.dt() != records.front().dt() && r.size() > 0 && records.front().size() > 0)
      throw std::invalid_argument("the records have different sample intervals");
    // One seed is one trajectory: a bag given twice (or two runs of one seed) would pool a
    // record with itself and shrink every error bar by sqrt(2) without any new data.
    const auto [first, fresh] = seeds.emplace(r.scene().seed, k);
    if (!fresh)
      throw std::invalid_argument("records " + std::to_string(first->second + 1) + " and " + std::to_string(k + 1) +
                                  " have the same seed " + std::to_string(r.scene().seed) +
                                  ": one trajectory twice, not independent replicas");
  }
  // Before any replica's first segment, each is one held stretch: all cut to the shortest.
  std::size_t length = 0;
  bool segmented = false;
  for (const SampleRecord& r : records) {
    const StreamAccumulator* acc = r.accumulator();
    segmented = segmented || (acc && acc->segments() > 0 && opt.last == 0);
    const std::size_t held = opt.last > 0 ? r.window_samples() : acc ? acc->held() : 0;
    length = length == 0 ? held : std::min(length, held);
  }
  length = segmented || length < 2 ? 0 : length - 1;
  std::vector<RecordAnalysis> parts(records.size());
  for (std::size_t r = 0; r < records.size(); ++r) {
    RecordAnalysis& p = parts[r];
    if (!measure_record(records[r], opt, length, p)) {
      if (p.refused) p.message = "replica " + std::to_string(r) + ": " + p.message;  // as its topics: replica<k>/
      return p;
    }
  }
  RecordAnalysis a = merge_replicas(parts, records.front().scene());
  finish(a, records.front().scene(), opt);
  return a;
}

std::pair<double, double> parse_band(const std::string& text) {
  const auto colon = text.find(':');
  double lo = -1.0, hi = -1.0;
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no colon");
    // Both parts whole numbers: "0.2:8x" and "0.2:8:9" are not read as 0.2:8.
    const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
    std::size_t used_a = 0, used_b = 0;
    lo = std::stod(a, &used_a);
    hi = std::stod(b, &used_b);
    if (used_a != a.size() || used_b != b.size()) throw std::invalid_argument("trailing text");
  } catch (const std::exception&) {
    throw std::invalid_argument("band '" + text + "' is not LO:HI (two numbers, in omega-hat)");
  }
  if (!(lo >= 0.0 && hi > lo && std::isfinite(hi)))
    throw std::invalid_argument("band '" + text + "' must have 0 <= LO < HI < inf (omega-hat)");
  return {lo, hi};
}

nlohmann::json spectrum_json(const RecordAnalysis& a) {
  nlohmann::json j;
  j["w_hat"] = a.display.w;
  j["power"] = a.display.P;
  j["error"] = a.display.P_err;
  j["count"] = a.display.count;
  j["psd_scale"] = a.psd_scale;
  j["dimension"] = a.dimension;
  if (a.thermal) {  // Eq. (pscmhsc-2d_2) scaling
    std::vector<double> p = a.display.P;
    for (double& x : p) x *= a.thermal->kcm_rescale;
    j["power_kcm"] = p;
  }
  return j;
}

std::string model_message(const BandFit& b) {
  const std::optional<bool> model = b.free.model_ok();
  if (!model || *model) return "";
  char text[400];
  std::snprintf(text, sizeof text,
                "the Markovian Langevin model is rejected in this band (chi^2/dof = %.3g over %d dof, p = %.2g < %g): "
                "its estimates are those of the model spectrum nearest the band's, %s",
                b.free.gof_chi2_per_dof, b.free.gof_dof, b.free.gof_p_value, kModelP,
                b.free.misspecified_errors ? "with misspecification-robust errors of those values"
                                           : "and their errors the model's (tapered: no robust errors)");
  return text;
}

// A spectral fit's goodness of fit and, if it is ok, its values (those of its log-parameters
// 0, 1, ..., in scaled units) each with its error: the sandwich's where the goodness of fit
// rejects the fit's own model.
void put_spectral_fit(nlohmann::json& j, const SpectralFit& fit,
                      const std::vector<std::pair<const char*, double>>& values) {
  j["gof_chi2_per_dof"] = fit.gof_chi2_per_dof;
  j["gof_p_value"] = fit.gof_p_value;
  const bool robust = !(fit.gof_p_value >= kModelP);
  j["errors"] = robust ? "sandwich" : "model";
  if (!fit.ok) return;
  const Eigen::MatrixXd& cov = robust ? fit.cov_robust : fit.cov;
  for (std::size_t i = 0; i < values.size(); ++i) {
    j[values[i].first] = values[i].second;
    j[std::string(values[i].first) + "_err"] = values[i].second * std::sqrt(cov(Eigen::Index(i), Eigen::Index(i)));
  }
}

// The GLE comparison in scaled units (rates times c/g, times over c/g).
nlohmann::json gle_json(const GleComparison& c, double c_over_g) {
  nlohmann::json j;
  j["ok"] = c.gle.ok;
  j["message"] = c.gle.ok ? std::string() : c.gle.message;
  j["lr"] = c.lr;
  j["lr_p_value"] = c.lr_p_value;
  j["markov_gof_chi2_per_dof"] = c.markov.gof_chi2_per_dof;
  const GleParams& p = c.gle_params;
  put_spectral_fit(j, c.gle,
                   {{"omega_hat", p.Omega * c_over_g},
                    {"gamma0_hat", p.gamma0 * c_over_g},
                    {"gamma1_hat", p.gamma1 * c_over_g},
                    {"tau_hat", p.tau / c_over_g}});
  if (!c.gle.ok) return j;
  // mu(w) = gamma0 + gamma1 / (1 + w^2 tau^2): at w -> 0, and at the resonance.
  j["mu_hat_at_zero"] = (p.gamma0 + p.gamma1) * c_over_g;
  j["mu_hat_at_resonance"] = p.mu_at(p.Omega) * c_over_g;
  return j;
}

// The partial spectrum's Langevin fit in the band's scaled units (as the band's own fit).
nlohmann::json partial_json(const PartialFit& f, double c_over_g, double amplitude_scale) {
  nlohmann::json j;
  j["ok"] = f.fit.ok;
  j["message"] = f.fit.ok ? std::string() : f.message;
  j["segments"] = f.segments;
  j["coherence"] = f.coherence;
  put_spectral_fit(j, f.fit,  // theta = ln(Omega, mu, A)
                   {{"omega_hat", f.params.Omega * c_over_g},
                    {"mu_hat", f.params.mu * c_over_g},
                    {"amplitude", f.params.A * amplitude_scale}});
  return j;
}

nlohmann::json to_json(const RecordAnalysis& a) {
  using nlohmann::json;
  json j;
  j["ok"] = a.ok;
  if (!a.message.empty()) j["message"] = a.message;
  if (a.end) {  // what the producer said of the stream's end
    json e;
    e["stop_reason"] = a.end->stop_reason;
    e["collapsed"] = a.end->collapsed;
    e["complete"] = a.end->complete;
    e["samples"] = a.end->samples;
    e["time"] = a.end->time;
    e["note"] = a.end->note;
    j["stream_end"] = e;
  }
  j["refused"] = a.refused;
  j["replicas"] = a.replicas;
  j["samples"] = a.samples;
  j["spectrum_samples"] = a.spectrum.n * std::size_t(std::max(1, a.spectrum.segments));
  j["spectrum_segments"] = a.spectrum.segments;
  j["segment_length"] = a.segment_length;
  j["sample_interval"] = a.dt;
  j["sim_time"] = a.sim_time;
  j["sim_time_c_over_g"] = a.sim_time_c_over_g;
  j["gaps"] = a.gaps;
  j["lost_samples"] = a.lost_samples;
  j["unverified_samples"] = a.unverified_samples;
  j["repeated_samples"] = a.repeated_samples;
  core::put_keys(j, a, kRecordEstimates, a.dimension);  // no x in 1D
  core::put_keys(j, a, kRecordValues, a.dimension);
  core::put_steady_state(j, a.steady);
  json fits = json::array();
  for (const BandFit& b : a.fits) {
    json f;
    f["band"] = {b.lo, b.hi};
    f["band_fitted"] = {b.lo, b.hi_fitted};  // the upper edge cut to the Nyquist frequency
    f["ok"] = b.free.ok;
    f["message"] = b.free.ok ? std::string() : b.free.message;  // why this band has no fit
    core::put_keys(f, b, kBandEstimates, a.dimension);
    f["ordinates"] = b.free.ordinates;
    f["gof_chi2_per_dof"] = b.free.gof_chi2_per_dof;
    f["gof_p_value"] = b.free.gof_p_value;
    // Whether the Langevin model describes the band (null: no fit, or too few groups to tell),
    // and if not, what its numbers are.
    const std::optional<bool> model = b.free.model_ok();
    f["model_ok"] = model ? json(*model) : json(nullptr);
    f["model_message"] = model_message(b);
    if (b.gle) f["gle"] = gle_json(*b.gle, b.c_over_g);
    if (b.partial) f["partial"] = partial_json(*b.partial, b.c_over_g, b.amplitude_scale);
    fits.push_back(f);
  }
  j["fits"] = fits;
  if (!a.fits.empty()) {  // the first band's fit at the top level
    for (const core::EstimateKey<BandFit>& k : kBandEstimates)
      for (const std::string& key : {std::string(k.key.name), std::string(k.key.name) + "_err"}) j[key] = fits[0][key];
    for (const char* k : {"gof_chi2_per_dof", "gof_p_value", "model_ok", "model_message"}) j[k] = fits[0][k];
  }
  if (a.plate) {
    core::put_keys(j, *a.plate, kPlateEstimates, a.dimension);
    core::put_keys(j, *a.plate, kPlateValues, a.dimension);
  }
  if (a.thermal) {
    core::put_keys(j, *a.thermal, kThermalEstimates, a.dimension);
    core::put_keys(j, *a.thermal, kThermalValues, a.dimension);
  }
  return j;
}

std::string key_table() {
  std::string t = "| key | unit | scenes | meaning |\n|---|---|---|---|\n";
  core::key_rows(t, core::kRunEstimates, true);
  core::key_rows(t, core::kRunValues, false);
  core::key_rows(t, core::kRunPlateEstimates, true);
  core::key_rows(t, core::kRunPlateValues, false);
  core::key_rows(t, core::kBoxEstimates, true);
  core::key_rows(t, core::kBoxValues, false);
  t += "\n| key | unit | scenes | meaning |\n|---|---|---|---|\n";
  core::key_rows(t, kRecordEstimates, true);
  core::key_rows(t, kRecordValues, false);
  core::key_rows(t, kBandEstimates, true, "fits[i].");
  core::key_rows(t, kPlateEstimates, true);
  core::key_rows(t, kPlateValues, false);
  core::key_rows(t, kThermalEstimates, true);
  core::key_rows(t, kThermalValues, false);
  return t;
}

}  // namespace granular_langevin::analysis
