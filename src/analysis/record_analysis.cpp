#include "granular_langevin/analysis/record_analysis.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstddef>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <utility>
#include <vector>

#include "granular_langevin/core/batch_means.hpp"
#include "granular_langevin/core/huge_pages.hpp"

namespace granular_langevin::analysis {

namespace {

// A noise intensity below this fraction of the FDT level is round-off in the samples, not a gas.
constexpr double kRoundOffNoise = 1e-12;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Value over [0, n) and its batch-means standard error over `blocks` equal blocks (lag-1
// corrected: core/batch_means.hpp); the block values into `means` if given (none when too few).
core::Estimate batch_estimate(std::size_t n, int blocks,
                              const std::function<double(std::size_t, std::size_t)>& value,
                              std::vector<double>* block_values = nullptr) {
  core::Estimate e{value(0, n), kNaN};
  if (blocks < 2 || n < 2 * std::size_t(blocks)) return e;
  std::vector<double> means(blocks);
  for (int b = 0; b < blocks; ++b) means[b] = value(n * b / blocks, n * (b + 1) / blocks);
  e.error = core::batch_means_error(means).error;
  if (block_values) *block_values = std::move(means);
  return e;
}

double mean_of(const double* x, std::size_t lo, std::size_t hi) {
  double s = 0.0;
  for (std::size_t j = lo; j < hi; ++j) s += x[j];
  return s / double(hi - lo);
}

double var_of(const double* x, std::size_t lo, std::size_t hi) {
  const double m = mean_of(x, lo, hi);
  double s = 0.0;
  for (std::size_t j = lo; j < hi; ++j) s += (x[j] - m) * (x[j] - m);
  return s / double(hi - lo);
}

double mean_square(const double* x, std::size_t lo, std::size_t hi) {
  double s = 0.0;
  for (std::size_t j = lo; j < hi; ++j) s += x[j] * x[j];
  return s / double(hi - lo);
}


// Display spectrum and Whittle fits per band from a.spectrum, a.excluded and the moments
// (shared by one record and by merged replicas).
void fit_spectrum(RecordAnalysis& a, const core::Scene& s, const AnalysisOptions& opt) {
  const double M = double(s.N) * s.mass, g = s.gravity, N = double(s.N);
  const double c_over_g = a.c / g, dt = a.dt;
  const std::size_t K = a.spectrum.w.size();
  // Display: scaled, log-binned (the ordinates only: the end states are twice their size).
  Periodogram scaled;
  scaled.w.resize(K), scaled.P.resize(K);
  for (std::size_t k = 0; k < K; ++k) scaled.w[k] = a.spectrum.w[k] * c_over_g, scaled.P[k] = a.spectrum.P[k] / a.psd_scale;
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
    b.mu_hat.value = b.free.params.mu * c_over_g, b.mu_hat.error = b.free.mu_err * c_over_g;
    b.omega_hat.value = b.free.params.Omega * c_over_g, b.omega_hat.error = b.free.Omega_err * c_over_g;
    b.amplitude.value = b.free.params.A * N / (a.c * g), b.amplitude.error = b.free.A_err * N / (a.c * g);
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
      b.free.gof_chi2_per_dof = kNone;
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
  a.needed_sim_time = a.ok ? 0.0 : a.fits.empty() ? std::numeric_limits<double>::quiet_NaN()
                                   : a.fits.front().free.record_factor * a.sim_time / double(a.replicas);
}

// A record that is not a steady state is not what the model describes, whatever its fits say:
// not ok, and the steady-state note leads the message.
void not_steady_is_not_ok(RecordAnalysis& a) {
  if (!a.steady.steady || *a.steady.steady) return;
  a.message = a.message.empty() ? a.steady.note : a.steady.note + "; and " + a.message;
  a.ok = false;
}

// zeta, theta, scaled P_b, sigma-hats and K_CM ratios from the lock-in sums, the noise PSD at
// the drive, P_b and the moments (shared by one record and by merged replicas).
void plate_derived(PlateAnalysis& p, const RecordAnalysis& a, const core::Scene& s) {
  const double M = double(s.N) * s.mass, g = s.gravity, m = s.mass, N = double(s.N);
  const double A0 = s.boundary.amplitude, wd = s.boundary.omega;
  p.drive_omega_hat = wd * a.c / g;
  p.A0_omega_over_c = A0 * wd / a.c;
  // T of the lock-in: the periodogram's samples (all replicas' when merged).
  const double X = p.lockin_X, Y = p.lockin_Y, T = double(a.spectrum.n) * a.spectrum.segments * a.dt;
  const double R2 = X * X + Y * Y, bias = 4.0 * p.S_drive / T;
  const double amp = std::sqrt(std::max(0.0, R2 - bias));
  const double amp_err = std::sqrt(2.0 * p.S_drive / T);
  p.zeta = {amp / A0, amp_err / A0};
  p.theta = {std::atan2(Y, X), amp > 0.0 ? amp_err / amp : kNaN};
  p.zeta_bias = R2 > 0.0 ? bias / R2 : 0.0;
  const double scale = M * g * A0 * wd;
  p.P_b_scaled = {p.P_b.value / scale, p.P_b.error / scale};
  p.sigma_hat_zeta = {p.zeta.value * p.drive_omega_hat, p.zeta.error * p.drive_omega_hat};
  const double sp = 2.0 * a.c / (M * g * A0 * A0 * wd * wd);
  p.sigma_hat_P_b = {p.P_b.value * sp, p.P_b.error * sp};
  // excess = k zeta^2 / E_K: d excess / d zeta = 2 k zeta / E_K (no division by zeta, which
  // is 0 when the response is below its noise).
  const double k = N * m * A0 * A0 * wd * wd / 4.0, zeta = p.zeta.value, excess = k * zeta * zeta / a.E_K.value;
  p.K_CM_over_E_K_model = {1.0 + excess, std::hypot(2.0 * k * zeta * p.zeta.error / a.E_K.value,
                                                    excess * a.E_K.error / a.E_K.value)};
}

}  // namespace

// ---- SampleRecord -------------------------------------------------------------------------

bool SampleRecord::has_plate() const { return scene_.boundary.type == core::BoundaryType::VibratingPlate; }

void SampleRecord::clear() {
  Z.clear(), V_z.clear(), E_K.clear(), E_K_x.clear(), phase.clear(), work.clear();
}

void SampleRecord::reserve(std::size_t samples) {
  std::vector<std::vector<double>*> channels = {&Z, &V_z, &E_K};
  if (has_plate()) channels.push_back(&phase), channels.push_back(&work);
  if (has_horizontal()) channels.push_back(&E_K_x);
  for (auto* v : channels) {
    const bool fresh = v->capacity() < samples;  // a new, untouched buffer
    v->reserve(samples);
    if (fresh) core::advise_huge_pages(*v);
  }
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

bool SampleRecord::append_com(std::uint64_t first, double t_first, double dt,
                              const std::vector<double>& z, const std::vector<double>& v,
                              const std::vector<double>& ek) {
  track(0, first, z.size());
  const bool fresh = Z.empty() && phase.empty() && E_K_x.empty();
  bool ok = true;
  if (fresh) {
    first_ = first;
  } else if (first != first_ + Z.size()) {
    // A jump (lost messages) or a restart of the stream (reset): start a new record here.
    ok = false;
    clear();
    first_ = first;
  }
  if (Z.empty()) t_first_ = t_first, dt_ = dt;
  Z.insert(Z.end(), z.begin(), z.end());
  V_z.insert(V_z.end(), v.begin(), v.end());
  E_K.insert(E_K.end(), ek.begin(), ek.end());
  return ok;
}

bool SampleRecord::append_side(std::uint64_t first, std::vector<double>* const* dst,
                               const std::vector<double>* const* src, int channels) {
  // Side channels (plate, horizontal) come in their own messages, possibly before or after the
  // com batch of the same indices. Overlap with what is there is skipped; a side channel that
  // starts later than the record (a late subscriber) trims the record's start to it.
  track(dst[0] == &phase ? 1 : 2, first, src[0]->size());
  const std::uint64_t expected = first_ + dst[0]->size();
  std::size_t skip = 0;
  bool ok = true;
  if (first < expected) {
    skip = static_cast<std::size_t>(expected - first);
    if (skip >= src[0]->size()) return true;  // all seen already
  } else if (first > expected) {
    // A gap in this channel (counted in track), or a late start: the record restarts at it,
    // keeping what the other channels hold from there on.
    ok = dst[0]->empty() && first <= first_ + Z.size();
    if (first > first_ + Z.size()) {
      clear();
      first_ = first;
      t_first_ = 0.0;  // set by the com batch that starts here
    } else {
      drop_front(static_cast<std::size_t>(first - first_));
    }
  }
  for (int c = 0; c < channels; ++c) dst[c]->insert(dst[c]->end(), src[c]->begin() + skip, src[c]->end());
  return ok;
}

bool SampleRecord::append_plate(std::uint64_t first, const std::vector<double>& ph,
                                const std::vector<double>& w) {
  std::vector<double>* dst[2] = {&phase, &work};
  const std::vector<double>* src[2] = {&ph, &w};
  return append_side(first, dst, src, 2);
}

bool SampleRecord::append_horizontal(std::uint64_t first, const std::vector<double>& ekx) {
  std::vector<double>* dst[1] = {&E_K_x};
  const std::vector<double>* src[1] = {&ekx};
  return append_side(first, dst, src, 1);
}

void SampleRecord::drop_front(std::size_t samples) {
  // A channel with fewer (a side channel still behind) is emptied: its next batch overlaps
  // what went and is skipped up to first_ (append_side).
  for (auto* v : {&Z, &V_z, &E_K, &E_K_x, &phase, &work})
    v->erase(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(std::min(samples, v->size())));
  first_ += samples;
  t_first_ += double(samples) * dt_;
}

std::size_t SampleRecord::keep_at_most(std::size_t max_samples) {
  const std::size_t n = size();
  if (n <= max_samples) return 0;
  // Down to half at once: each sample is moved about once however long the stream runs.
  const std::size_t drop = n - max_samples / 2;
  drop_front(drop);
  return drop;
}

std::size_t SampleRecord::size() const {
  std::size_t n = Z.size();
  if (has_plate()) n = std::min(n, phase.size());
  if (has_horizontal()) n = std::min(n, E_K_x.size());
  return n;
}

// ---- analysis -----------------------------------------------------------------------------

namespace {

// The stretch of a record an analysis covers: its first sample, its length (whole plate periods
// where the period is a whole number of samples) and views of its channels (no copies: a
// 1e7-sample record is 80 MB per channel).
struct Stretch {
  std::size_t offset = 0, n = 0, per_period = 1;
  double dt = 0.0;
  const double *Z = nullptr, *V = nullptr, *EK = nullptr, *EKx = nullptr, *phase = nullptr, *work = nullptr;
  std::vector<double> EKz;  // 2D: E_K - E_K_x, built once
};

// The stretch `opt` asks for, or nullopt with a.message saying why the record is too short.
std::optional<Stretch> analysed_stretch(const SampleRecord& rec, const AnalysisOptions& opt, RecordAnalysis& a) {
  const core::Scene& s = rec.scene();
  Stretch st;
  const std::size_t n_all = rec.size();
  st.offset = (opt.last > 0 && opt.last < n_all) ? n_all - opt.last : 0;
  std::size_t n = n_all - st.offset;
  const double dt = st.dt = rec.dt();
  // What a too-short record has, and the duration `need` samples take at its spacing (the
  // stream samples t = 0 too).
  const auto too_few = [&](const char* what, std::size_t have, std::size_t need) {
    std::ostringstream os;
    os << "fewer than 64 samples" << what << ": " << have;
    if (dt > 0.0)
      os << ", one every " << dt << " time units (" << need << " need a duration of at least "
         << double(need - 1) * dt << ")";
    return os.str();
  };
  if (n < 64 || !(dt > 0.0)) {
    a.message = too_few("", n, 64);
    return std::nullopt;
  }
  if (opt.length > 0 && opt.length < n) n = opt.length;
  // Samples per plate period when that is an integer: the record and the periodogram's segments
  // are then whole periods, so that the drive and its harmonics sit on bins.
  if (rec.has_plate()) {
    const double m = s.boundary.period() / dt;
    if (std::abs(m - std::round(m)) < 1e-9 * m) st.per_period = static_cast<std::size_t>(std::llround(m));
  }
  n = n / st.per_period * st.per_period;
  if (n < 64) {
    const std::size_t need = (64 + st.per_period - 1) / st.per_period * st.per_period;
    a.message = too_few(" in whole plate periods", n, need);
    return std::nullopt;
  }
  st.n = n;
  const auto view = [&](const std::vector<double>& x) { return x.data() + st.offset; };
  st.Z = view(rec.Z), st.V = view(rec.V_z), st.EK = view(rec.E_K);
  if (s.dimension == 2) {
    st.EKx = view(rec.E_K_x);
    st.EKz.resize(n);
    for (std::size_t j = 0; j < n; ++j) st.EKz[j] = st.EK[j] - st.EKx[j];
  }
  if (rec.has_plate()) st.phase = view(rec.phase), st.work = view(rec.work);
  return st;
}

// Moments with batch-means errors, the steady-state test on their block means, and the scales
// (c, kT) every later stage uses.
void moments(const Stretch& st, const SampleRecord& rec, const AnalysisOptions& opt, RecordAnalysis& a) {
  const core::Scene& s = rec.scene();
  const std::size_t n = st.n;
  const double M = double(s.N) * s.mass;
  core::SteadyInput in;  // the block means of E_K and Z are also the steady-state test's
  a.E_K = batch_estimate(n, opt.blocks, [&](auto lo, auto hi) { return mean_of(st.EK, lo, hi); }, &in.E_K);
  a.Z_mean = batch_estimate(n, opt.blocks, [&](auto lo, auto hi) { return mean_of(st.Z, lo, hi); }, &in.Z);
  a.Z_var = batch_estimate(n, opt.blocks, [&](auto lo, auto hi) { return var_of(st.Z, lo, hi); });
  a.K_CM = batch_estimate(n, opt.blocks, [&](auto lo, auto hi) { return 0.5 * M * mean_square(st.V, lo, hi); });
  if (s.dimension == 2) {
    a.E_K_x = batch_estimate(n, opt.blocks, [&](auto lo, auto hi) { return mean_of(st.EKx, lo, hi); });
    a.E_K_z = batch_estimate(n, opt.blocks, [&](auto lo, auto hi) { return mean_of(st.EKz.data(), lo, hi); });
  }
  in.block_time = double(n) * st.dt / opt.blocks;
  in.warmup = rec.t_first() + double(st.offset) * st.dt;  // all the stream ran before the record
  in.gas_time = std::sqrt(2.0 * a.E_K.value / s.mass) / s.gravity;  // c/g
  a.steady = core::steady_state(in);
  a.c = std::sqrt(2.0 * a.E_K.value / s.mass);
  a.kT = s.dimension == 1 ? 2.0 * a.E_K.value : a.E_K.value;  // docs/physics.md §0
  a.sim_time_c_over_g = a.sim_time / (a.c / s.gravity);
  a.psd_scale = std::pow(a.c, 5) / (double(s.N) * s.gravity * s.gravity * s.gravity);
  a.V_var = var_of(st.V, 0, n);
}

// The periodogram, and the ordinates left out of fits: k = 0 and the drive, its harmonics and
// their aliases. Its segments are whole plate periods too, and of a length FFTW transforms fast
// (the moments use all n samples; the spectrum the first segments x seg_len of them, a fraction
// of a percent fewer). One sample past the last segment is its end state (the exact
// likelihood's end correction). Returns the ordinate spacing [1/time].
double spectrum(const Stretch& st, const core::Scene& s, const AnalysisOptions& opt, RecordAnalysis& a) {
  const std::size_t n = st.n;
  int segments = std::max(1, opt.segments);
  std::size_t seg_len = fft_length((n - 1) / std::size_t(segments), st.per_period);
  if (seg_len < 64) {
    if (opt.require_segments) {
      std::ostringstream os;
      os << "segments = " << opt.segments << ": each would hold fewer than 64 of the record's " << n
         << " samples; allowed range here [1, " << std::max<std::size_t>(1, n / 64) << "]";
      throw std::invalid_argument(os.str());
    }
    segments = 1, seg_len = fft_length(n - 1, st.per_period);  // live: a short record starts unsegmented
  }
  a.spectrum = averaged_periodogram(st.Z, seg_len * std::size_t(segments), st.dt, segments, opt.hann, st.V);
  const std::size_t K = a.spectrum.w.size();
  a.excluded.assign(K, false);
  a.excluded[0] = true;
  const double dw = 2.0 * M_PI / (double(seg_len) * st.dt), ws = 2.0 * M_PI / st.dt;
  if (st.phase) {
    const double wd = s.boundary.omega;
    for (int j = 1; j <= 64; ++j) {
      double f = std::fmod(j * wd, ws);
      f = std::min(f, ws - f);
      const long k0 = std::lround(f / dw);
      for (long k = k0 - 1; k <= k0 + 1; ++k)
        if (k >= 0 && k < long(K)) a.excluded[k] = true;
    }
  }
  return dw;
}

// K_CM over an energy, per block: the ratio's own batch means (its parts fluctuate together).
core::Estimate kcm_over(const Stretch& st, double M, int blocks, const double* energy) {
  return batch_estimate(st.n, blocks, [&](std::size_t lo, std::size_t hi) {
    return 0.5 * M * mean_square(st.V, lo, hi) / mean_of(energy, lo, hi);
  });
}

PlateAnalysis plate_analysis(const Stretch& st, const core::Scene& s, const AnalysisOptions& opt, double dw,
                             const RecordAnalysis& a) {
  PlateAnalysis p;
  const double wd = s.boundary.omega, dt = st.dt;
  const double *Z = st.Z, *ph = st.phase, *work = st.work;
  // Lock-in (docs/physics.md §3.2), bias-corrected with the noise PSD at the drive, estimated from
  // the ordinates around the drive bin. Over the periodogram's own samples: at high drive
  // frequencies that noise is mostly leakage set by the stretch's end points, so the lock-in
  // and the ordinates must share them.
  const std::size_t n_lock = a.spectrum.n * std::size_t(a.spectrum.segments);
  const double zbar = mean_of(Z, 0, n_lock);
  double X = 0.0, Y = 0.0;
  for (std::size_t j = 0; j < n_lock; ++j) X += (Z[j] - zbar) * std::sin(ph[j]), Y += (Z[j] - zbar) * std::cos(ph[j]);
  p.lockin_X = X * (2.0 / double(n_lock)), p.lockin_Y = Y * (2.0 / double(n_lock));
  const long K = long(a.spectrum.w.size()), kd = std::lround(wd / dw);
  double S_d = 0.0;
  int used = 0;
  for (long q = 2; q <= 21; ++q)
    for (const long k : {kd - q, kd + q})
      if (k > 0 && k < K && !a.excluded[k]) S_d += a.spectrum.P[k], ++used;
  p.S_drive = used ? S_d / used : 0.0;
  // Plate power from the cumulative work, with batch-means errors.
  const auto power = [&](std::size_t lo, std::size_t hi) { return (work[hi - 1] - work[lo]) / (double(hi - 1 - lo) * dt); };
  p.P_b = batch_estimate(st.n, opt.blocks, power);
  p.K_CM_over_E_K = kcm_over(st, double(s.N) * s.mass, opt.blocks, st.EK);
  plate_derived(p, a, s);
  return p;
}

ThermalAnalysis thermal_analysis(const Stretch& st, const core::Scene& s, const AnalysisOptions& opt,
                                 const RecordAnalysis& a) {
  ThermalAnalysis t;
  const double M = double(s.N) * s.mass;
  t.kcm_rescale = s.mass * a.c * a.c / (4.0 * a.K_CM.value);
  // K_CM / (kT / 2): kT = 2 E_K (1D), E_K (2D).
  const double f = s.dimension == 1 ? 1.0 : 2.0;
  const core::Estimate r1 = kcm_over(st, M, opt.blocks, st.EK);
  t.K_CM_over_kT_half = {f * r1.value, f * r1.error};
  if (s.dimension == 2) {
    const core::Estimate r2 = kcm_over(st, M, opt.blocks, st.EKz.data());
    t.K_CM_over_Kz = r2;
    t.lambda = core::bromberg_meerson_lambda(s);
  } else {
    t.K_CM_over_Kz = r1;
  }
  return t;
}

}  // namespace

RecordAnalysis analyze_record(const SampleRecord& rec, const AnalysisOptions& opt) {
  RecordAnalysis a;
  const core::Scene& s = rec.scene();
  a.dimension = s.dimension;
  a.end = rec.end;
  if (rec.end && rec.end->collapsed && !opt.before_collapse) {
    a.refused = true;
    a.message = core::collapse_refusal(*rec.end, "--before-collapse (before_collapse:=true)");
    return a;
  }
  a.gaps = rec.gaps();
  a.lost_samples = rec.lost_samples();
  a.unverified_samples = rec.unverified_samples;
  const std::optional<Stretch> st = analysed_stretch(rec, opt, a);
  if (!st) return a;
  a.samples = st->n;
  a.dt = st->dt;
  a.sim_time = double(st->n) * st->dt;
  moments(*st, rec, opt, a);
  const double dw = spectrum(*st, s, opt, a);
  fit_spectrum(a, s, opt);
  if (st->phase) a.plate = plate_analysis(*st, s, opt, dw, a);
  else if (s.boundary.type == core::BoundaryType::ThermalWall) a.thermal = thermal_analysis(*st, s, opt, a);
  first_band_verdict(a);
  not_steady_is_not_ok(a);
  return a;
}

namespace {
// A scene as replicas share it: everything but the seed and the run length.
std::string replica_identity(core::Scene s) {
  s.seed = 0, s.duration = 1.0, s.max_events = 0, s.max_wall_seconds = 0.0;
  return core::scene_to_yaml(s);
}

// The replicas' analyses (each cut to one length) pooled as one record.
RecordAnalysis merge_replicas(const std::vector<RecordAnalysis>& parts, const core::Scene& s,
                              const AnalysisOptions& opt) {
  if (parts.empty()) throw std::invalid_argument("no replicas");
  if (parts.size() == 1) return parts.front();
  for (std::size_t r = 0; r < parts.size(); ++r)
    if (parts[r].refused) {
      RecordAnalysis refused = parts[r];
      refused.message = "replica " + std::to_string(r) + ": " + refused.message;  // as its topics: replica<k>/
      return refused;
    }
  for (const RecordAnalysis& p : parts)
    if (p.spectrum.P.size() != parts.front().spectrum.P.size())
      throw std::invalid_argument("the replicas were not cut to one length");
  const double R = double(parts.size()), w = 1.0 / R;  // equal lengths: equal weights
  const auto pool = [&](auto get) {
    core::Estimate e{0.0, 0.0};
    for (const RecordAnalysis& p : parts) e.value += w * get(p).value, e.error += w * w * get(p).error * get(p).error;
    e.error = std::sqrt(e.error);
    return e;
  };
  RecordAnalysis a = parts.front();
  a.replicas = static_cast<int>(parts.size());
  a.samples = 0, a.sim_time = 0.0, a.gaps = 0, a.lost_samples = 0;
  a.unverified_samples = 0;
  for (const RecordAnalysis& p : parts)
    a.samples += p.samples, a.sim_time += p.sim_time, a.gaps += p.gaps, a.lost_samples += p.lost_samples,
    a.unverified_samples += p.unverified_samples;
  a.E_K = pool([](const RecordAnalysis& p) { return p.E_K; });
  a.E_K_x = pool([](const RecordAnalysis& p) { return p.E_K_x; });
  a.E_K_z = pool([](const RecordAnalysis& p) { return p.E_K_z; });
  a.Z_mean = pool([](const RecordAnalysis& p) { return p.Z_mean; });
  a.K_CM = pool([](const RecordAnalysis& p) { return p.K_CM; });
  a.Z_var = pool([](const RecordAnalysis& p) { return p.Z_var; });
  a.V_var = 0.0;
  for (const RecordAnalysis& p : parts) {
    const double dz = p.Z_mean.value - a.Z_mean.value;
    a.Z_var.value += w * dz * dz;  // the pooled variance includes the spread of the means
    a.V_var += w * p.V_var;
  }
  a.c = std::sqrt(2.0 * a.E_K.value / s.mass);
  a.kT = s.dimension == 1 ? 2.0 * a.E_K.value : a.E_K.value;
  a.sim_time_c_over_g = a.sim_time / (a.c / s.gravity);
  a.psd_scale = std::pow(a.c, 5) / (double(s.N) * std::pow(s.gravity, 3));
  accumulate(a.spectrum, a.spectrum, w - 1.0);  // the first part at its weight
  for (std::size_t r = 1; r < parts.size(); ++r) accumulate(a.spectrum, parts[r].spectrum, w);
  a.spectrum.segments = 0;
  for (const RecordAnalysis& p : parts) a.spectrum.segments += p.spectrum.segments;
  fit_spectrum(a, s, opt);
  if (a.plate) {
    PlateAnalysis& pl = *a.plate;
    pl.lockin_X = pl.lockin_Y = pl.S_drive = 0.0;
    for (const RecordAnalysis& p : parts)
      pl.lockin_X += w * p.plate->lockin_X, pl.lockin_Y += w * p.plate->lockin_Y, pl.S_drive += w * p.plate->S_drive;
    pl.P_b = pool([](const RecordAnalysis& p) { return p.plate->P_b; });
    pl.K_CM_over_E_K = pool([](const RecordAnalysis& p) { return p.plate->K_CM_over_E_K; });
    plate_derived(pl, a, s);
  }
  if (a.thermal) {
    ThermalAnalysis& t = *a.thermal;
    const core::Estimate r1 = pool([](const RecordAnalysis& p) {
      return p.thermal->K_CM_over_kT_half;
    });
    const core::Estimate r2 = pool([](const RecordAnalysis& p) {
      return p.thermal->K_CM_over_Kz;
    });
    t.K_CM_over_kT_half = r1, t.K_CM_over_Kz = r2;
    t.kcm_rescale = s.mass * a.c * a.c / (4.0 * a.K_CM.value);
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
  first_band_verdict(a);
  not_steady_is_not_ok(a);
  return a;
}
}  // namespace

RecordAnalysis analyze_replicas(const std::vector<SampleRecord>& records, const AnalysisOptions& opt) {
  if (records.empty()) throw std::invalid_argument("no records");
  return analyze_replicas(
      [&](const std::function<void(const SampleRecord&)>& use) {
        for (const SampleRecord& r : records) use(r);
      },
      opt);
}

RecordAnalysis analyze_replicas(const RecordVisitor& visit, const AnalysisOptions& opt) {
  // Pass 1: replicas are the same scene apart from seed and length, sampled at the same
  // interval; the shortest sets the common length.
  std::optional<core::Scene> scene;
  double dt = 0.0;
  std::size_t n_min = 0, count = 0;
  std::map<std::uint64_t, std::size_t> seeds;  // seed -> first record with it
  visit([&](const SampleRecord& r) {
    if (!scene) {
      scene = r.scene(), dt = r.dt(), n_min = r.size();
    } else {
      if (replica_identity(r.scene()) != replica_identity(*scene))
        throw std::invalid_argument("the records are not replicas of one scene");
      if (r.dt() != dt) throw std::invalid_argument("the records have different sample intervals");
    }
    // One seed is one trajectory: a bag given twice (or two runs of one seed) would pool a
    // record with itself and shrink every error bar by sqrt(2) without any new data.
    const auto [first, fresh] = seeds.emplace(r.scene().seed, count);
    if (!fresh)
      throw std::invalid_argument("records " + std::to_string(first->second + 1) + " and " +
                                  std::to_string(count + 1) + " have the same seed " +
                                  std::to_string(r.scene().seed) +
                                  ": one trajectory twice, not independent replicas");
    n_min = std::min(n_min, r.size());
    ++count;
  });
  if (!scene) throw std::invalid_argument("no records");
  // Pass 2: each replica cut to the common length (one record alone: as it is), then merged.
  AnalysisOptions part_opt = opt;
  if (count > 1) part_opt.length = n_min;
  std::vector<RecordAnalysis> parts;
  visit([&](const SampleRecord& r) { parts.push_back(analyze_record(r, part_opt)); });
  return merge_replicas(parts, *scene, opt);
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
  j["omega_hat"] = a.display.w;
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

nlohmann::json to_json(const RecordAnalysis& a) {
  using nlohmann::json;
  json j;
  const auto put = [&j](const std::string& key, const core::Estimate& e) { core::put_estimate(j, key, e); };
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
  j["sample_interval"] = a.dt;
  j["sim_time"] = a.sim_time;
  j["sim_time_c_over_g"] = a.sim_time_c_over_g;
  j["gaps"] = a.gaps;
  j["lost_samples"] = a.lost_samples;
  j["unverified_samples"] = a.unverified_samples;
  put("E_K", a.E_K);
  put("Z_mean", a.Z_mean);
  put("Z_var", a.Z_var);
  put("K_CM", a.K_CM);
  j["c"] = a.c;
  j["kT"] = a.kT;
  core::put_steady_state(j, a.steady);
  if (a.dimension == 2) {  // no x in 1D
    put("E_K_x", a.E_K_x);
    put("E_K_z", a.E_K_z);
  }
  json fits = json::array();
  for (const BandFit& b : a.fits) {
    json f;
    f["band"] = {b.lo, b.hi};
    f["ok"] = b.free.ok;
    f["message"] = b.free.ok ? std::string() : b.free.message;  // why this band has no fit
    for_each_estimate(b, [&f](const char* key, const core::Estimate& e) { core::put_estimate(f, key, e); });
    f["ordinates"] = b.free.ordinates;
    f["gof_chi2_per_dof"] = b.free.gof_chi2_per_dof;
    fits.push_back(f);
  }
  j["fits"] = fits;
  if (!a.fits.empty()) {  // the first band's fit at the top level
    for (const char* k : {"mu_hat", "mu_hat_err", "omega_hat", "omega_hat_err", "amplitude",
                          "amplitude_err", "fdr_ratio", "fdr_ratio_err", "gof_chi2_per_dof"})
      j[k] = fits[0][k];
  }
  if (a.plate) {
    const PlateAnalysis& p = *a.plate;
    put("zeta", p.zeta);
    put("theta", p.theta);
    put("P_b", p.P_b);
    put("P_b_scaled", p.P_b_scaled);
    j["zeta_bias_correction"] = p.zeta_bias;
    put("sigma_hat", p.sigma_hat_zeta);
    put("sigma_hat_P_b", p.sigma_hat_P_b);
    j["drive_omega_hat"] = p.drive_omega_hat;
    j["A0_omega_over_c"] = p.A0_omega_over_c;
    put("K_CM_over_E_K", p.K_CM_over_E_K);
    put("K_CM_over_E_K_model", p.K_CM_over_E_K_model);
  }
  if (a.thermal) {
    const ThermalAnalysis& t = *a.thermal;
    put("K_CM_over_kT_half", t.K_CM_over_kT_half);
    put("K_CM_over_Kz", t.K_CM_over_Kz);
    if (t.lambda > 0.0) j["lambda"] = t.lambda, j["lambda_c"] = t.lambda_c;
    j["kcm_rescale"] = t.kcm_rescale;
  }
  return j;
}

}  // namespace granular_langevin::analysis
