#include "granular_langevin/analysis/periodogram.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <memory>
#include <mutex>

#include "granular_langevin/core/platform/huge_pages.hpp"

namespace granular_langevin::analysis {

namespace {
std::mutex fftw_planner;  // FFTW's planner is not thread-safe; execution is

// One plan and its buffers per thread, kept for the next transform of the same length: a
// streamed analysis transforms one length segment after segment, and planning (its twiddle
// factors) and the fresh pages of new buffers cost more than the transform itself.
struct FftWorkspace {
  std::size_t n = 0;
  fftw_plan plan = nullptr;
  double* in = nullptr;
  fftw_complex* out = nullptr;
  void prepare(std::size_t m) {
    if (m == n && plan) return;
    release();
    in = fftw_alloc_real(m);
    out = fftw_alloc_complex(m / 2 + 1);
    core::advise_huge_pages(in, m * sizeof(double));
    core::advise_huge_pages(out, (m / 2 + 1) * sizeof(fftw_complex));
    std::lock_guard<std::mutex> lock(fftw_planner);
    plan = fftw_plan_dft_r2c_1d(static_cast<int>(m), in, out, FFTW_ESTIMATE);
    n = m;
  }
  void release() {
    if (plan) {
      std::lock_guard<std::mutex> lock(fftw_planner);
      fftw_destroy_plan(plan);
    }
    if (in) fftw_free(in);
    if (out) fftw_free(out);
    plan = nullptr, in = nullptr, out = nullptr, n = 0;
  }
  ~FftWorkspace() { release(); }
};
thread_local FftWorkspace workspace;
}  // namespace

std::size_t fft_length(std::size_t n, std::size_t multiple_of) {
  if (multiple_of == 0 || n < multiple_of) return 0;
  const std::size_t k_max = n / multiple_of;
  // Every 7-smooth k = 2^a 3^b 5^c 7^d <= k_max (a few thousand at most); the guards divide
  // instead of multiplying, so no product can overflow.
  std::size_t best = 1;
  for (std::size_t p7 = 1;; p7 *= 7) {
    for (std::size_t p5 = p7;; p5 *= 5) {
      for (std::size_t p3 = p5;; p3 *= 3) {
        std::size_t k = p3;
        while (k <= k_max / 2) k *= 2;  // its largest power-of-two multiple <= k_max
        best = std::max(best, k);
        if (p3 > k_max / 3) break;
      }
      if (p5 > k_max / 5) break;
    }
    if (p7 > k_max / 7) break;
  }
  return best * multiple_of;
}

namespace {
// x less its mean, Hann-tapered or not, into the workspace's input; the taper's mean power.
double load_segment(const double* x, std::size_t n, bool hann, double* in) {
  double mean = 0.0;
  for (std::size_t j = 0; j < n; ++j) mean += x[j];
  mean /= double(n);
  if (!hann) {
    for (std::size_t j = 0; j < n; ++j) in[j] = x[j] - mean;
    return 1.0;
  }
  double s2 = 0.0;
  for (std::size_t j = 0; j < n; ++j) {
    const double h = 0.5 - 0.5 * std::cos(2.0 * M_PI * double(j) / double(n));
    in[j] = (x[j] - mean) * h;
    s2 += h * h;
  }
  return s2 / double(n);
}
}  // namespace

Periodogram periodogram(const double* x, std::size_t n, double dt, bool hann, const double* v, const double* e) {
  Periodogram out;
  out.dt = dt;
  out.n = n;
  out.hann = hann;
  if (n < 2) return out;
  workspace.prepare(n);
  fftw_complex* spec = workspace.out;
  std::vector<std::complex<double>> E;  // e's transform, taken first: the workspace then takes x's
  if (e != nullptr) {
    load_segment(e, n, false, workspace.in);
    fftw_execute(workspace.plan);
    E.resize(n / 2 + 1);
    for (std::size_t k = 0; k <= n / 2; ++k) E[k] = {spec[k][0], spec[k][1]};
  }
  const double window_power = load_segment(x, n, hann, workspace.in);
  fftw_execute(workspace.plan);
  for (auto* v : {&out.w, &out.P}) {
    v->reserve(n / 2 + 1);
    core::advise_huge_pages(*v);
    v->resize(n / 2 + 1);
  }
  const double scale = dt / (double(n) * window_power);
  for (std::size_t k = 0; k <= n / 2; ++k) {
    out.w[k] = 2.0 * M_PI * double(k) / (double(n) * dt);
    out.P[k] = scale * (spec[k][0] * spec[k][0] + spec[k][1] * spec[k][1]);
  }
  if (e != nullptr) {
    // The periodic Hann taper in frequency: X_h,k = X_k / 2 - (X_{k-1} + X_{k+1}) / 4, with the
    // real input's X_{-k} = conj(X_k); x's own coefficients are tapered already with `hann`.
    const std::size_t K = n / 2 + 1;
    const auto at = [&](const auto& X, long k) -> std::complex<double> {
      if (k < 0) return std::conj(X(-k));
      if (std::size_t(k) >= K) return std::conj(X(long(n) - k));
      return X(k);
    };
    const auto raw_x = [&](long k) { return std::complex<double>(spec[k][0], spec[k][1]); };
    const auto raw_e = [&](long k) { return E[std::size_t(k)]; };
    const auto tapered = [&](const auto& X, long k) { return 0.5 * at(X, k) - 0.25 * (at(X, k - 1) + at(X, k + 1)); };
    const double q = dt / (double(n) * kHannPower);
    out.P_xx_h.resize(K), out.P_ee_h.resize(K), out.P_xe_h.resize(K);
    for (std::size_t k = 0; k < K; ++k) {
      const std::complex<double> xh = hann ? raw_x(long(k)) : tapered(raw_x, long(k)), eh = tapered(raw_e, long(k));
      out.P_xx_h[k] = q * std::norm(xh);
      out.P_ee_h[k] = q * std::norm(eh);
      out.P_xe_h[k] = q * xh * std::conj(eh);
    }
  }
  if (v != nullptr) {
    const double dZ = x[0] - x[n], dV = v[0] - v[n];
    for (auto* e : {&out.X_dZ, &out.X_dV}) {
      e->reserve(n / 2 + 1);
      core::advise_huge_pages(*e);
    }
    for (std::size_t k = 0; k <= n / 2; ++k) {
      const std::complex<double> X(scale * spec[k][0], scale * spec[k][1]);
      out.X_dZ.push_back(X * dZ), out.X_dV.push_back(X * dV);
    }
    out.dZdZ = scale * dZ * dZ, out.dZdV = scale * dZ * dV, out.dVdV = scale * dV * dV;
  }
  return out;
}

Periodogram averaged_periodogram(const double* x, std::size_t n, double dt, int segments, bool hann, const double* v,
                                 const double* e) {
  if (segments <= 1) return periodogram(x, n, dt, hann, v, e);
  const std::size_t m = n / std::size_t(segments);
  const double w = 1.0 / segments;
  Periodogram sum = periodogram(x, m, dt, hann, v, e);
  accumulate(sum, sum, w - 1.0);  // scaled to its weight
  for (int s = 1; s < segments; ++s) {
    const std::size_t at = std::size_t(s) * m;
    accumulate(sum, periodogram(x + at, m, dt, hann, v ? v + at : nullptr, e ? e + at : nullptr), w);
  }
  sum.segments = segments;
  return sum;
}

void accumulate(Periodogram& sum, const Periodogram& other, double w) {
  for (std::size_t k = 0; k < sum.P.size(); ++k) sum.P[k] += w * other.P[k];
  if (sum.has_cross() && !other.has_cross())  // no second channel in one
    sum.P_xx_h.clear(), sum.P_ee_h.clear(), sum.P_xe_h.clear();
  for (std::size_t k = 0; k < sum.P_ee_h.size(); ++k)
    sum.P_xx_h[k] += w * other.P_xx_h[k], sum.P_ee_h[k] += w * other.P_ee_h[k], sum.P_xe_h[k] += w * other.P_xe_h[k];
  if (!sum.has_end_states()) return;
  if (!other.has_end_states()) {  // a record without velocities: no end-state moments at all
    sum.X_dZ.clear(), sum.X_dV.clear();
    return;
  }
  for (std::size_t k = 0; k < sum.X_dZ.size(); ++k) sum.X_dZ[k] += w * other.X_dZ[k], sum.X_dV[k] += w * other.X_dV[k];
  sum.dZdZ += w * other.dZdZ, sum.dZdV += w * other.dZdV, sum.dVdV += w * other.dVdV;
}

BinnedSpectrum log_bin(const Periodogram& p, const std::vector<bool>& excluded, int bins_per_decade) {
  BinnedSpectrum b;
  if (p.w.size() < 2) return b;
  const double w1 = p.w[1];
  int current = -1;
  double sum = 0.0, log_w = 0.0;
  int count = 0;
  const auto flush = [&] {
    if (count == 0) return;
    b.w.push_back(std::exp(log_w / count));
    b.P.push_back(sum / count);
    b.P_err.push_back(sum / count / std::sqrt(double(count)));
    b.count.push_back(count);
    sum = log_w = 0.0;
    count = 0;
  };
  for (std::size_t k = 1; k < p.w.size(); ++k) {
    if (k < excluded.size() && excluded[k]) continue;
    const int bin = static_cast<int>(std::floor(bins_per_decade * std::log10(p.w[k] / w1) + 1e-9));
    if (bin != current) flush(), current = bin;
    sum += p.P[k];
    log_w += std::log(p.w[k]);
    ++count;
  }
  flush();
  return b;
}

BinnedSpectrum grid_bin(const Periodogram& p, const std::vector<bool>& excluded, double w_scale, double P_scale,
                        int lo_decade, int hi_decade, int bins_per_decade) {
  const int bins = (hi_decade - lo_decade) * bins_per_decade;
  BinnedSpectrum b;
  b.w.resize(bins), b.P.assign(bins, 0.0), b.P_err.resize(bins), b.count.assign(bins, 0);
  for (std::size_t k = 1; k < p.w.size(); ++k) {
    if (k < excluded.size() && excluded[k]) continue;
    const double bin = std::floor(bins_per_decade * (std::log10(p.w[k] * w_scale) - lo_decade));
    if (!(bin >= 0.0 && bin < double(bins))) continue;
    const auto i = static_cast<std::size_t>(bin);
    b.P[i] += p.P[k] / P_scale;
    ++b.count[i];
  }
  for (int i = 0; i < bins; ++i) {
    b.w[i] = std::pow(10.0, lo_decade + (i + 0.5) / bins_per_decade);
    const int n = b.count[i];
    b.P[i] = n > 0 ? b.P[i] / n : std::numeric_limits<double>::quiet_NaN();
    b.P_err[i] = n > 0 ? b.P[i] / std::sqrt(double(n)) : std::numeric_limits<double>::quiet_NaN();
  }
  return b;
}

}  // namespace granular_langevin::analysis
