#include "granular_langevin/analysis/partial.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>

namespace granular_langevin::analysis {

Periodogram partial_periodogram(const Periodogram& p) {
  Periodogram r;
  r.dt = p.dt, r.n = p.n, r.hann = true;
  if (!p.has_cross() || p.segments < 2) return r;
  const double m = double(p.segments);
  r.segments = p.segments - 1;
  // Every other tapered ordinate: neighbours correlate by 4/9, ordinates two apart by 1/36, so
  // the even ones are as good as independent, as the Whittle fit takes them.
  for (std::size_t k = 0; k < p.P_xx_h.size(); k += 2) {
    const double explained = p.P_ee_h[k] > 0.0 ? std::norm(p.P_xe_h[k]) / p.P_ee_h[k] : 0.0;
    r.w.push_back(p.w[k]);
    r.P.push_back(m / (m - 1.0) * std::max(0.0, p.P_xx_h[k] - explained));
  }
  return r;
}

PartialFit fit_partial(const Periodogram& p, const std::vector<bool>& excluded, double lo, double hi,
                       const LangevinParams& start) {
  PartialFit out;
  out.segments = p.segments;
  if (!p.has_cross()) {
    out.message = "no E_K channel in the spectrum";
    return out;
  }
  if (p.segments < 8) {
    // m - 1 degrees of freedom per ordinate: with fewer segments the partial spectrum is mostly
    // the estimate's own bias correction.
    out.message = "the partial spectrum needs >= 8 periodogram segments (" + std::to_string(p.segments) +
                  " so far): a longer record, or a shorter segment_length";
    return out;
  }
  double sum = 0.0;
  int count = 0;
  for (std::size_t k = 1; k < p.w.size(); ++k)
    if (p.w[k] >= lo && p.w[k] <= hi && !(k < excluded.size() && excluded[k]) && p.P_xx_h[k] > 0.0 && p.P_ee_h[k] > 0.0)
      sum += std::norm(p.P_xe_h[k]) / (p.P_xx_h[k] * p.P_ee_h[k]), ++count;
  if (count > 0) out.coherence = sum / count;
  const Periodogram r = partial_periodogram(p);
  // The drive's ordinates on the even grid, with their neighbours: the taper spreads a line to them.
  std::vector<bool> excluded_even;
  for (std::size_t k = 0; k < excluded.size(); k += 2)
    excluded_even.push_back(excluded[k] || (k + 1 < excluded.size() && excluded[k + 1]) || (k > 0 && excluded[k - 1]));
  // The sampled process's PSD: the partial spectrum has no end-state moments to correct with.
  const double dt = p.dt;
  const SpectralModel model = [dt](const Eigen::VectorXd& th) {
    const AliasedPsd S({std::exp(th(1)), std::exp(th(0)), std::exp(th(2))}, dt, 0);
    return std::function<double(double)>([S](double w) { return S(w); });
  };
  Eigen::VectorXd t0(3);
  t0 << std::log(start.Omega), std::log(start.mu), std::log(start.A);
  Eigen::VectorXd t1 = t0;  // E_K took part of the spectrum: a weaker noise, a sharper peak
  t1(1) += std::log(0.5), t1(2) += std::log(0.3);
  out.fit = spectral_fit(r, excluded_even, lo, hi, model, {t0, t1}, {{0, "Omega"}, {1, "mu"}});
  if (!out.fit.ok) {
    out.message = out.fit.message;
    return out;
  }
  out.params = {std::exp(out.fit.theta(1)), std::exp(out.fit.theta(0)), std::exp(out.fit.theta(2))};
  return out;
}

}  // namespace granular_langevin::analysis
