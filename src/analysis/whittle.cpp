#include "granular_langevin/analysis/whittle.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

namespace granular_langevin::analysis {

namespace {

constexpr int kMaxIterations = 200;  // Fisher scoring needs < 20 from a moment start
constexpr double kStep = 1e-5;       // finite-difference step in the log-parameters
constexpr int kGofGroups = 10;       // log-spaced groups of the goodness-of-fit statistic

struct Data {
  std::vector<double> w, P, n;  // block frequency, mean ordinate, ordinate count
  std::vector<AliasedPsd::Phase> phase;  // of each w: computed once, not at every evaluation
  double dt;
  std::size_t record_length;  // samples per periodogram segment (0: infinite-record model)
};

class Objective {
 public:
  Objective(const Data& d, const WhittleOptions& o) : d_(d), o_(o) {}
  int dim() const { return o_.fdt_kappa ? 2 : 3; }

  LangevinParams params(const Eigen::VectorXd& th) const {
    LangevinParams p;
    p.mu = std::exp(th(0));
    p.Omega = std::exp(th(1));
    p.A = o_.fdt_kappa ? *o_.fdt_kappa * p.mu : std::exp(th(2));
    return p;
  }

  double value(const Eigen::VectorXd& th) const {
    const AliasedPsd S(params(th), d_.dt, d_.record_length);
    double f = 0.0;
    for (std::size_t j = 0; j < d_.w.size(); ++j) {
      const double s = S.at(d_.phase[j]);
      if (!(s > 0.0) || !std::isfinite(s)) return std::numeric_limits<double>::infinity();
      f += d_.n[j] * (std::log(s) + d_.P[j] / s);
    }
    return f;
  }

  // Gradient of -ln L and the Fisher matrix sum n_j grad ln S_j grad ln S_j^T.
  void gradient_fisher(const Eigen::VectorXd& th, Eigen::VectorXd& g, Eigen::MatrixXd& F) const {
    const int m = dim();
    std::vector<AliasedPsd> plus, minus;
    for (int a = 0; a < m; ++a) {
      Eigen::VectorXd t = th;
      t(a) += kStep;
      plus.emplace_back(params(t), d_.dt, d_.record_length);
      t(a) -= 2 * kStep;
      minus.emplace_back(params(t), d_.dt, d_.record_length);
    }
    const AliasedPsd S(params(th), d_.dt, d_.record_length);
    g = Eigen::VectorXd::Zero(m);
    F = Eigen::MatrixXd::Zero(m, m);
    Eigen::VectorXd dl(m);
    for (std::size_t j = 0; j < d_.w.size(); ++j) {
      const AliasedPsd::Phase& e = d_.phase[j];
      const double s = S.at(e);
      for (int a = 0; a < m; ++a) dl(a) = std::log(plus[a].at(e) / minus[a].at(e)) / (2 * kStep);
      g += d_.n[j] * (1.0 - d_.P[j] / s) * dl;
      F += d_.n[j] * dl * dl.transpose();
    }
  }

  Eigen::MatrixXd hessian(const Eigen::VectorXd& th) const {
    const int m = dim();
    Eigen::MatrixXd H(m, m), F;
    Eigen::VectorXd gp, gm;
    const double h = 1e-4;
    for (int a = 0; a < m; ++a) {
      Eigen::VectorXd t = th;
      t(a) += h;
      gradient_fisher(t, gp, F);
      t(a) -= 2 * h;
      gradient_fisher(t, gm, F);
      H.col(a) = (gp - gm) / (2 * h);
    }
    return 0.5 * (H + H.transpose());
  }

 private:
  const Data& d_;
  const WhittleOptions& o_;
};

// Under the model each ordinate over S is exponential with mean 1, so a group's weighted mean
// ratio R_g over N_g ordinates (segments counted) has variance 1 / N_g, and sum_g N_g (R_g -
// 1)^2 is chi^2 with (groups - parameters) degrees of freedom. Log-spaced groups, so that a
// misfit in the few low-frequency ordinates (a low-frequency excess) weighs like one near the
// peak or in the tail.
double gof_chi2_per_dof(const Data& d, const AliasedPsd& S, int parameters) {
  const double lo = std::log(d.w.front()), span = std::log(d.w.back()) - lo;
  std::vector<double> sum(kGofGroups, 0.0), count(kGofGroups, 0.0);
  for (std::size_t j = 0; j < d.w.size(); ++j) {
    const int g = span > 0.0
                      ? std::min(kGofGroups - 1, static_cast<int>((std::log(d.w[j]) - lo) / span * kGofGroups))
                      : 0;
    sum[g] += d.n[j] * d.P[j] / S.at(d.phase[j]);
    count[g] += d.n[j];
  }
  double chi2 = 0.0;
  int groups = 0;
  for (int g = 0; g < kGofGroups; ++g) {
    if (count[g] == 0.0) continue;
    const double R = sum[g] / count[g];
    chi2 += count[g] * (R - 1.0) * (R - 1.0);
    ++groups;
  }
  const int dof = groups - parameters;
  return dof > 0 ? chi2 / dof : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

WhittleFit whittle_fit(const Periodogram& p, const std::vector<bool>& excluded,
                       const WhittleOptions& options, const LangevinParams& start) {
  WhittleFit fit;
  Data d;
  d.dt = p.dt;
  d.record_length = options.finite_record ? p.n : 0;
  std::vector<std::size_t> ks;
  for (std::size_t k = 1; k + 1 < p.w.size(); ++k) {  // no k = 0, no Nyquist
    if (p.w[k] < options.w_lo || p.w[k] > options.w_hi) continue;
    if (k < excluded.size() && excluded[k]) continue;
    ks.push_back(k);
  }
  fit.ordinates = ks.size();
  if (ks.size() < 8) {
    fit.message = "fewer than 8 ordinates in the band";
    return fit;
  }
  // Blocks of consecutive ordinates (Gamma likelihood of their mean) keep large records cheap.
  const std::size_t nb = (ks.size() + options.max_raw_ordinates - 1) / options.max_raw_ordinates;
  for (std::size_t a = 0; a < ks.size(); a += nb) {
    const std::size_t b = std::min(ks.size(), a + nb);
    double w = 0.0, P = 0.0;
    for (std::size_t q = a; q < b; ++q) w += p.w[ks[q]], P += p.P[ks[q]];
    d.w.push_back(w / double(b - a));
    d.P.push_back(P / double(b - a));
    d.n.push_back(double(b - a) * p.segments);  // each ordinate is a mean of `segments`
    d.phase.push_back(AliasedPsd::Phase::of(d.w.back(), d.dt));
  }
  fit.blocks = d.w.size();

  const Objective f(d, options);
  const int m = f.dim();
  Eigen::VectorXd th(m);
  th(0) = std::log(start.mu);
  th(1) = std::log(start.Omega);
  if (m == 3) th(2) = std::log(start.A);
  double value = f.value(th);
  Eigen::VectorXd g;
  Eigen::MatrixXd F;
  for (fit.iterations = 0; fit.iterations < kMaxIterations; ++fit.iterations) {
    f.gradient_fisher(th, g, F);
    const Eigen::VectorXd step = F.ldlt().solve(-g);
    if (!step.allFinite()) break;
    double lambda = 1.0, trial = f.value(th + step);
    for (int b = 0; b < 40 && !(trial <= value); ++b) lambda *= 0.5, trial = f.value(th + lambda * step);
    if (!(trial <= value)) break;
    th += lambda * step;
    const double gain = value - trial;
    value = trial;
    if (step.norm() * lambda < 1e-9 || gain < 1e-12 * std::abs(value)) break;
  }
  const Eigen::MatrixXd H = f.hessian(th);
  const Eigen::LLT<Eigen::MatrixXd> llt(H);
  if (llt.info() != Eigen::Success) {
    fit.message = "Hessian of -ln L not positive definite at the optimum (band too narrow?)";
    fit.cov_log = F.inverse();
  } else {
    fit.cov_log = H.inverse();
    fit.ok = true;
  }
  // A fit that converged to a flat valley is not a measurement: in a strongly overdamped
  // spectrum seen only below w ~ mu, the data fix the corner Omega^2/mu and A/mu^2 but not mu
  // and Omega apart, and the Hessian is singular to round-off.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(H);
  const double lo = eig.eigenvalues().minCoeff(), hi = eig.eigenvalues().maxCoeff();
  bool identifiable = fit.cov_log.allFinite() && lo > 1e-9 * hi;
  for (int a = 0; a < m; ++a) identifiable &= fit.cov_log(a, a) > 0.0;
  if (!identifiable) {
    fit.ok = false;
    char condition[32];  // std::to_string printed a 1e300 as its 300 digits
    std::snprintf(condition, sizeof condition, "%.3g", hi / std::max(lo, 1e-300));
    fit.message = std::string("parameters not separately identifiable in this band (Hessian condition ") +
                  condition + "): a strongly overdamped spectrum shows only its corner Omega^2/mu; widen the band past mu";
  }
  fit.params = f.params(th);
  fit.neg_log_likelihood = value;
  fit.gof_chi2_per_dof = gof_chi2_per_dof(d, AliasedPsd(fit.params, d.dt, d.record_length), m);
  fit.mu_err = fit.params.mu * std::sqrt(fit.cov_log(0, 0));
  fit.Omega_err = fit.params.Omega * std::sqrt(fit.cov_log(1, 1));
  fit.A_err = m == 3 ? fit.params.A * std::sqrt(fit.cov_log(2, 2)) : fit.mu_err * *options.fdt_kappa;
  return fit;
}

}  // namespace granular_langevin::analysis
