#include "granular_langevin/analysis/whittle.hpp"

#include <boost/math/special_functions/gamma.hpp>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <functional>
#include <limits>
#include <sstream>
#include <vector>

namespace granular_langevin::analysis {

namespace {

constexpr int kMaxIterations = 200;      // Fisher scoring needs < 20 from a moment start
constexpr int kMaxPasses = 12;           // end-state corrections: 2-4 until the optimum stands still
constexpr double kPassTolerance = 0.01;  // change of every parameter between passes [its error]
constexpr double kStep = 1e-5;           // finite-difference step in the log-parameters
constexpr int kGofGroups = 10;           // log-spaced groups of the goodness-of-fit statistic
// A fit that ends this far outside its band (a factor on either side) walked off, not converged.
constexpr double kRunawayFactor = 1e3;
// The most ln S may vary across one block of ordinates (see build_blocks).
constexpr double kBlockLogSpread = 0.05;
// The rise of -ln L two standard errors out along a principal axis that still counts as
// quadratic (2 exactly for a Gaussian likelihood).
constexpr double kQuadraticRise[2] = {1.0, 4.0};
// The band's edges as limits: a parameter is also held this factor beyond each edge.
constexpr double kEdgeFactor = 3.0;
// How far towards a limit the model is taken to ask whether a parameter is resolved from it
// [standard errors] (see the limit tests). Asking the same rise from there makes the test
// stricter than 4 sigma at the fit; asking 4 - margin sigma instead kept the edge regimes'
// lucky records (10 of 60 at mu 5, Omega 0.8, T 8000, their Omega 1.35 errors high).
constexpr double kIdentificationMargin = 1.0;

using cd = std::complex<double>;

struct Data {
  std::vector<double> w, P, n;                        // block frequency, mean ordinate, ordinate count (x segments)
  std::vector<AliasedPsd::Phase> phase;               // of each w: computed once, not at every evaluation
  std::vector<AliasedPsd::Phase> phase_lo, phase_hi;  // of w -+ one ordinate (Hann)
  std::vector<std::size_t> first;                     // each block's first ordinate, as a position in the band's
  std::vector<std::size_t> block;                     // the block of each of the band's ordinates (by position)
  std::size_t end(std::size_t j) const { return j + 1 < first.size() ? first[j + 1] : block.size(); }
  double dt = 0.0;
  std::size_t record_length = 0;  // samples per segment (0: infinite-record model)
  bool hann = false;
  int segments = 1;  // periodograms averaged per ordinate
  // The model's expectation of block j's mean ordinate: the PSD, or its taper-weighted mean.
  double model(const AliasedPsd& S, std::size_t j) const {
    if (!hann) return S.at(phase[j]);
    return (0.25 * S.at(phase[j]) + 0.0625 * (S.at(phase_lo[j]) + S.at(phase_hi[j]))) / kHannPower;
  }
};

// One of (ln mu, ln Omega) held at a value: a profile of the likelihood.
struct Held {
  int index;  // 0: ln mu, 1: ln Omega
  double value;
};

// -ln L over th = (ln mu, ln Omega, ln A); without ln A when the FDT fixes A, and without a
// held parameter.
class Objective {
 public:
  Objective(const Data& d, const WhittleOptions& o, std::optional<Held> held = std::nullopt)
      : d_(d), o_(o), held_(held) {}
  int dim() const { return (o_.fdt_kappa ? 2 : 3) - (held_ ? 1 : 0); }

  LangevinParams params(const Eigen::VectorXd& th) const {
    double x[2];
    int i = 0;
    for (int a = 0; a < 2; ++a) x[a] = held_ && held_->index == a ? held_->value : th(i++);
    LangevinParams p;
    p.mu = std::exp(x[0]);
    p.Omega = std::exp(x[1]);
    p.A = o_.fdt_kappa ? *o_.fdt_kappa * p.mu : std::exp(th(i));
    return p;
  }
  Eigen::VectorXd theta(const LangevinParams& p) const {
    Eigen::VectorXd th(dim());
    int i = 0;
    if (!held_ || held_->index != 0) th(i++) = std::log(p.mu);
    if (!held_ || held_->index != 1) th(i++) = std::log(p.Omega);
    if (!o_.fdt_kappa) th(i++) = std::log(p.A);
    return th;
  }

  double value(const Eigen::VectorXd& th) const {
    const AliasedPsd S(params(th), d_.dt, d_.record_length);
    double f = 0.0;
    for (std::size_t j = 0; j < d_.w.size(); ++j) {
      const double s = d_.model(S, j);
      if (!(s > 0.0) || !std::isfinite(s)) return std::numeric_limits<double>::infinity();
      f += d_.n[j] * (std::log(s) + d_.P[j] / s);
    }
    return f;
  }

  // d ln S_j / d theta for every block (column j, central differences) and the model S_j itself.
  // S is proportional to A, so d ln S / d ln A = 1 exactly; the others' central difference of
  // ln S is taken as (S+ - S-) / ((S+ + S-) h), equal to O(h^2) and free of logarithms.
  void log_gradients(const Eigen::VectorXd& th, Eigen::MatrixXd& dl, std::vector<double>& S_j) const {
    const int m = dim(), differenced = o_.fdt_kappa ? m : m - 1;
    std::vector<AliasedPsd> plus, minus;
    for (int a = 0; a < differenced; ++a) {
      Eigen::VectorXd t = th;
      t(a) += kStep;
      plus.emplace_back(params(t), d_.dt, d_.record_length);
      t(a) -= 2 * kStep;
      minus.emplace_back(params(t), d_.dt, d_.record_length);
    }
    const AliasedPsd S(params(th), d_.dt, d_.record_length);
    dl.resize(m, Eigen::Index(d_.w.size()));
    S_j.resize(d_.w.size());
    for (std::size_t j = 0; j < d_.w.size(); ++j) {
      S_j[j] = d_.model(S, j);
      for (int a = 0; a < differenced; ++a) {
        const double up = d_.model(plus[std::size_t(a)], j), down = d_.model(minus[std::size_t(a)], j);
        dl(a, Eigen::Index(j)) = (up - down) / ((up + down) * kStep);
      }
      if (differenced < m) dl(m - 1, Eigen::Index(j)) = 1.0;
    }
  }

  // Gradient of -ln L and the Fisher matrix sum n_j grad ln S_j grad ln S_j^T.
  void gradient_fisher(const Eigen::VectorXd& th, Eigen::VectorXd& g, Eigen::MatrixXd& F) const {
    Eigen::MatrixXd dl;
    std::vector<double> S_j;
    log_gradients(th, dl, S_j);
    const auto J = Eigen::Index(d_.w.size());
    Eigen::VectorXd residual(J), n(J);
    for (Eigen::Index j = 0; j < J; ++j) n(j) = d_.n[j], residual(j) = d_.n[j] * (1.0 - d_.P[j] / S_j[j]);
    g = dl * residual;
    F = dl * n.asDiagonal() * dl.transpose();
  }

 private:
  const Data& d_;
  const WhittleOptions& o_;
  std::optional<Held> held_;
};

struct Optimum {
  Eigen::VectorXd th;
  double value = std::numeric_limits<double>::infinity();
  int iterations = 0;
};

// Fisher scoring with step halving from th; at most max_iterations steps, and none once the
// value is below stop_below (a question already answered).
Optimum scoring(const Objective& f, Eigen::VectorXd th, int max_iterations = kMaxIterations,
                double stop_below = -std::numeric_limits<double>::infinity()) {
  Optimum o;
  double value = f.value(th);
  Eigen::VectorXd g;
  Eigen::MatrixXd F;
  for (o.iterations = 0; o.iterations < max_iterations && std::isfinite(value) && !(value < stop_below);
       ++o.iterations) {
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
  o.th = th;
  o.value = value;
  return o;
}

// Covariances of the band's raw ordinates under the model at the optimum, in units where each
// has mean 1 in its block's model: c[L][i] = Cov(P_i, P_{i+L}) / (S_j(i) S_j(i+L)) for lags
// L = 0, 1, 2 (positions in ks, zero unless the ordinates are neighbours), times `segments`.
// Untapered, the corrected ordinates are independent; tapered, X_k / 2 - (X_{k-1} + X_{k+1}) / 4
// correlates them to lag 2.
struct OrdinateCovariance {
  std::vector<double> c[3];
};
OrdinateCovariance ordinate_covariance(const Data& d, const std::vector<std::size_t>& ks, const Periodogram& p,
                                       const AliasedPsd& S, const std::vector<double>& S_j) {
  OrdinateCovariance cov;
  const std::size_t m = ks.size();
  for (auto& c : cov.c) c.assign(m, 0.0);
  const std::vector<std::size_t>& block = d.block;
  const double dw = 2.0 * M_PI / (double(p.n) * p.dt);
  const auto psd = [&](std::size_t k) { return S(dw * double(k)); };
  for (std::size_t i = 0; i < m; ++i) {
    const std::size_t k = ks[i];
    const double Sk = psd(k), s_i = S_j[block[i]];
    if (!d.hann) {
      cov.c[0][i] = Sk * Sk / (s_i * s_i);
      continue;
    }
    const double Slo = psd(k - 1), Shi = psd(k + 1);
    const double v0 = (0.25 * Sk + 0.0625 * (Slo + Shi)) / kHannPower;
    cov.c[0][i] = v0 * v0 / (s_i * s_i);
    if (i + 1 < m && ks[i + 1] == k + 1) {
      const double v1 = 0.125 * (Sk + Shi) / kHannPower;
      cov.c[1][i] = v1 * v1 / (s_i * S_j[block[i + 1]]);
    }
    if (i + 2 < m && ks[i + 2] == k + 2) {
      const double v2 = 0.0625 * Shi / kHannPower;
      cov.c[2][i] = v2 * v2 / (s_i * S_j[block[i + 2]]);
    }
  }
  return cov;
}

// The group of each frequency: kGofGroups log-spaced groups over [w.front(), w.back()], so that a
// misfit in the few low-frequency ordinates (a low-frequency excess) weighs like one near the
// peak or in the tail.
std::vector<int> gof_groups(const std::vector<double>& w) {
  const double lo = std::log(w.front()), span = std::log(w.back()) - lo;
  std::vector<int> g(w.size(), 0);
  if (span > 0.0)
    for (std::size_t j = 0; j < w.size(); ++j)
      g[j] = std::min(kGofGroups - 1, static_cast<int>((std::log(w[j]) - lo) / span * kGofGroups));
  return g;
}

// chi^2 per dof of the groups' mean ratios R_g (sum / count) against 1, with variances var_g.
double grouped_chi2(const std::vector<double>& sum, const std::vector<double>& count, const std::vector<double>& var,
                    int parameters, int& dof) {
  double chi2 = 0.0;
  int groups = 0;
  for (std::size_t g = 0; g < sum.size(); ++g) {
    if (count[g] == 0.0) continue;
    const double R = sum[g] / count[g];
    chi2 += (R - 1.0) * (R - 1.0) / var[g];
    ++groups;
  }
  dof = std::max(0, groups - parameters);
  return dof > 0 ? chi2 / dof : std::numeric_limits<double>::quiet_NaN();
}

// Under the model each ordinate over S has mean 1, so a group's mean ratio R_g over its
// ordinates has variance Var_g (from the ordinates' covariances: 1 / N_g when independent), and
// sum_g (R_g - 1)^2 / Var_g is chi^2 with (groups - parameters) degrees of freedom.
// `dof` receives the degrees of freedom (0 with too few groups).
double gof_chi2_per_dof(const Data& d, const std::vector<double>& S_j, const OrdinateCovariance* cov, int parameters,
                        int& dof) {
  if (!cov) {
    std::vector<double> ratio(d.w.size());
    for (std::size_t j = 0; j < d.w.size(); ++j) ratio[j] = d.P[j] / S_j[j];
    return analysis::gof_chi2_per_dof(d.w, d.n, ratio, parameters, dof);
  }
  const std::vector<int> group = gof_groups(d.w);
  std::vector<double> sum(kGofGroups, 0.0), count(kGofGroups, 0.0), var(kGofGroups, 0.0);
  for (std::size_t j = 0; j < d.w.size(); ++j) {
    sum[group[j]] += d.n[j] * d.P[j] / S_j[j];
    count[group[j]] += d.n[j];
  }
  // Sum over pairs within a group of Cov(P_k, P_l) / (S S), per segment.
  const std::size_t m = cov->c[0].size();
  std::vector<int> g_of(m);
  for (std::size_t i = 0; i < m; ++i) g_of[i] = group[d.block[i]];
  for (std::size_t i = 0; i < m; ++i) {
    var[g_of[i]] += cov->c[0][i];
    for (std::size_t L = 1; L <= 2; ++L)
      if (i + L < m && g_of[i + L] == g_of[i]) var[g_of[i]] += 2.0 * cov->c[L][i];
  }
  // count is ordinates x segments, and the covariances are per segment.
  for (int g = 0; g < kGofGroups; ++g)
    if (count[g] > 0.0) var[g] *= d.segments / (count[g] * count[g]);
  return grouped_chi2(sum, count, var, parameters, dof);
}

std::string format(const char* fmt, double a, double b = 0.0, double c = 0.0, double e = 0.0) {
  char text[512];  // std::to_string printed a 1e300 as its 300 digits
  std::snprintf(text, sizeof text, fmt, a, b, c, e);
  return text;
}

// Where the model is rejected, the estimates are the Whittle projection's, and their errors are
// those of the pseudo-true values it converges to: the sandwich H^-1 J H^-1, with H the observed
// curvature of -ln L (its expectation is the Fisher matrix only where E P = S) and J the
// variance of the score, sum_j n_j f_j^2 / S_j^2 u_j u_j^T, each block's f_j^2 estimated
// without bias by P_j^2 n_j / (n_j + 1) (a mean of n_j exponentials of mean f_j).
void sandwich_for_misspecification(const Objective& f, const Data& d, const Eigen::VectorXd& th, WhittleFit& fit) {
  constexpr double h = 1e-3;  // step of the gradient's differences in the log-parameters
  const int m = f.dim();
  Eigen::MatrixXd H(m, m), F;
  Eigen::VectorXd g_up, g_down;
  for (int a = 0; a < m; ++a) {
    Eigen::VectorXd t = th;
    t(a) += h;
    f.gradient_fisher(t, g_up, F);
    t(a) -= 2 * h;
    f.gradient_fisher(t, g_down, F);
    H.col(a) = (g_up - g_down) / (2 * h);
  }
  H = 0.5 * (H + H.transpose()).eval();
  Eigen::MatrixXd dl;
  std::vector<double> S_j;
  f.log_gradients(th, dl, S_j);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, m);
  for (std::size_t j = 0; j < d.w.size(); ++j) {
    const double ratio = d.P[j] / S_j[j];
    J += d.n[j] * d.n[j] / (d.n[j] + 1.0) * ratio * ratio * dl.col(Eigen::Index(j)) *
         dl.col(Eigen::Index(j)).transpose();
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(H);
  if (llt.info() != Eigen::Success) {
    fit.ok = false;
    fit.message = "the rejected model's nearest spectrum is no minimum of -ln L here (its curvature is not positive)";
    return;
  }
  const Eigen::MatrixXd H_inv = H.inverse();
  fit.cov_log = H_inv * J * H_inv;
  fit.misspecified_errors = true;
  fit.mu_err = fit.params.mu * std::sqrt(fit.cov_log(0, 0));
  fit.Omega_err = fit.params.Omega * std::sqrt(fit.cov_log(1, 1));
  fit.A_err = m == 3 ? fit.params.A * std::sqrt(fit.cov_log(2, 2)) : fit.mu_err * (fit.params.A / fit.params.mu);
}

}  // namespace

double gof_chi2_per_dof(const std::vector<double>& w, const std::vector<double>& n, const std::vector<double>& ratio,
                        int parameters, int& dof) {
  const std::vector<int> group = gof_groups(w);
  std::vector<double> sum(kGofGroups, 0.0), count(kGofGroups, 0.0), var(kGofGroups, 0.0);
  for (std::size_t j = 0; j < w.size(); ++j) sum[group[j]] += n[j] * ratio[j], count[group[j]] += n[j];
  for (int g = 0; g < kGofGroups; ++g)
    if (count[g] > 0.0) var[g] = 1.0 / count[g];
  return grouped_chi2(sum, count, var, parameters, dof);
}

double gof_p_value(double chi2_per_dof, int dof) {
  if (dof <= 0 || !std::isfinite(chi2_per_dof)) return std::numeric_limits<double>::quiet_NaN();
  return boost::math::gamma_q(0.5 * dof, 0.5 * chi2_per_dof * dof);
}

// With z = e^{-i w dt},
// Phi the propagator and den = det(1 - z Phi) = 1 - tr z + det z^2, the first row of
// (1 - z Phi)^-1 is b = (1 - Phi_11 z, Phi_01 z) / den; tapered, B_k = b_k / 2 - (b_{k-1} +
// b_{k+1}) / 4; and q |X_k - B_k . Delta|^2 expands into the stored moments.
std::vector<double> end_corrected(const Periodogram& p, const std::vector<std::size_t>& ks,
                                  const LangevinParams& params) {
  const Eigen::Matrix2d Phi = propagator(params, p.dt);
  const double tr = Phi.trace(), det = Phi.determinant();
  const double step = -2.0 * M_PI / double(p.n);  // the phase of z_k is k * step
  const cd z1 = std::polar(1.0, step);
  const auto b = [&](const cd& z) {
    const cd den = 1.0 - tr * z + det * z * z;
    const cd inv = std::conj(den) / std::norm(den);  // not libgcc's general complex division
    return std::pair<cd, cd>((1.0 - Phi(1, 1) * z) * inv, Phi(0, 1) * z * inv);
  };
  std::vector<double> out(ks.size());
  cd z;
  for (std::size_t i = 0; i < ks.size(); ++i) {
    const std::size_t k = ks[i];
    // z_k by rotation from its neighbour, exact again every kResync steps (the rotations' round-off
    // grows by ~1e-16 each, and a sharp peak's denominator keeps only ~7 digits of it).
    constexpr std::size_t kResync = 256;
    z = i > 0 && ks[i - 1] + 1 == k && k % kResync != 0 ? z * z1 : std::polar(1.0, step * double(k));
    auto [b0, b1] = b(z);
    if (p.hann) {
      const auto [l0, l1] = b(z * std::conj(z1));
      const auto [h0, h1] = b(z * z1);
      b0 = 0.5 * b0 - 0.25 * (l0 + h0);
      b1 = 0.5 * b1 - 0.25 * (l1 + h1);
    }
    out[i] = p.P[k] - 2.0 * (p.X_dZ[k] * std::conj(b0) + p.X_dV[k] * std::conj(b1)).real() + std::norm(b0) * p.dZdZ +
             2.0 * (b0 * std::conj(b1)).real() * p.dZdV + std::norm(b1) * p.dVdV;
  }
  return out;
}

WhittleFit whittle_fit(const Periodogram& p, const std::vector<bool>& excluded, const WhittleOptions& options,
                       const LangevinParams& start) {
  WhittleFit fit;
  Data d;
  d.dt = p.dt;
  d.hann = p.hann;
  d.segments = p.segments;
  fit.end_corrected = p.has_end_states();
  d.record_length = (!fit.end_corrected && !p.hann && options.finite_record) ? p.n : 0;
  // No k = 0 and no Nyquist; tapered, not their neighbours either (they mix in k = 0, which
  // the mean removed, and the real Nyquist coefficient).
  const std::size_t edge = p.hann ? 2 : 1;
  std::vector<std::size_t> ks;
  for (std::size_t k = edge; k + edge < p.w.size(); ++k) {
    if (p.w[k] < options.w_lo || p.w[k] > options.w_hi) continue;
    if (k < excluded.size() && excluded[k]) continue;
    ks.push_back(k);
  }
  fit.ordinates = ks.size();
  if (ks.size() < 8) {
    fit.record_factor = 8.0 / double(std::max<std::size_t>(ks.size(), 1));
    fit.message = "fewer than 8 ordinates in the band (too few to fit: a longer record or a wider band has more)";
    return fit;
  }
  // Blocks of consecutive ordinates (Gamma likelihood of their mean) keep large records cheap,
  // but only where the model is nearly flat across a block: a block is the model at its mean
  // frequency, which a sharp peak (high Q) would smear. So a block ends after nb ordinates or
  // where ln S (of the parameters the pass starts from) has moved by kBlockLogSpread.
  const std::size_t nb = (ks.size() + options.max_raw_ordinates - 1) / options.max_raw_ordinates;
  const double dw = 2.0 * M_PI / (double(p.n) * p.dt);
  const auto build_blocks = [&](const LangevinParams& model) {
    d.w.clear(), d.n.clear(), d.first.clear(), d.phase.clear(), d.phase_lo.clear(), d.phase_hi.clear();
    d.block.resize(ks.size());
    const AliasedPsd S(model, d.dt, d.record_length);
    const auto log_S = [&](std::size_t q) { return std::log(S(p.w[ks[q]])); };
    for (std::size_t a = 0; a < ks.size();) {
      // A whole block of nb when ln S at its ends and middle stays within the spread (cheap:
      // three evaluations); else ordinate by ordinate up to where it leaves it.
      std::size_t q = std::min(ks.size(), a + nb);
      if (q - a > 1) {
        const double first = log_S(a);
        const bool flat = std::abs(log_S(q - 1) - first) < kBlockLogSpread &&
                          std::abs(log_S(a + (q - a) / 2) - first) < kBlockLogSpread;
        if (!flat) {
          q = a + 1;
          while (q < std::min(ks.size(), a + nb) && std::abs(log_S(q) - first) < kBlockLogSpread) ++q;
        }
      }
      double w = 0.0;
      for (std::size_t i = a; i < q; ++i) w += p.w[ks[i]];
      d.w.push_back(w / double(q - a));
      d.n.push_back(double(q - a) * p.segments);  // each ordinate is a mean of `segments`
      std::fill(d.block.begin() + std::ptrdiff_t(a), d.block.begin() + std::ptrdiff_t(q), d.first.size());
      d.first.push_back(a);
      d.phase.push_back(AliasedPsd::Phase::of(d.w.back(), d.dt));
      if (d.hann) {
        d.phase_lo.push_back(AliasedPsd::Phase::of(d.w.back() - dw, d.dt));
        d.phase_hi.push_back(AliasedPsd::Phase::of(d.w.back() + dw, d.dt));
      }
      a = q;
    }
  };
  const auto block_means = [&](const std::vector<double>& ordinates) {  // ordinates over ks
    d.P.clear();
    for (std::size_t j = 0; j < d.first.size(); ++j) {
      double P = 0.0;
      for (std::size_t q = d.first[j]; q < d.end(j); ++q) P += ordinates[q];
      d.P.push_back(P / double(d.end(j) - d.first[j]));
    }
  };

  const Objective f(d, options);
  const int m = f.dim();
  // Starts: the given one, the caller's others, and the given one 4x less and more damped at
  // the same Var V = A / (2 mu): from a single start the free fit of an overdamped band could
  // walk off to Omega -> 0.
  std::vector<LangevinParams> starts = {start};
  starts.insert(starts.end(), options.more_starts.begin(), options.more_starts.end());
  for (const double factor : {0.25, 4.0}) starts.push_back({start.mu * factor, start.Omega, start.A * factor});
  Optimum best;
  // The expected information at the kept optimum, sum n_j grad ln S_j grad ln S_j^T, not the
  // observed Hessian: a sharp peak's model holds ~9 digits at best (its denominator cancels),
  // and a second finite difference of it is noise (docs/analysis.md §4.1).
  Eigen::MatrixXd H;
  LangevinParams reference = start;  // the parameters the end correction assumes
  for (fit.passes = 1;; ++fit.passes) {
    build_blocks(reference);
    if (fit.end_corrected) {
      block_means(end_corrected(p, ks, reference));
    } else {
      std::vector<double> raw(ks.size());
      for (std::size_t q = 0; q < ks.size(); ++q) raw[q] = p.P[ks[q]];
      block_means(raw);
    }
    Optimum pass;
    if (fit.passes == 1) {
      for (const LangevinParams& s : starts) {
        if (!(s.mu > 0.0 && s.Omega > 0.0 && s.A > 0.0) || !std::isfinite(s.mu * s.Omega * s.A)) continue;
        Optimum o = scoring(f, f.theta(s));
        if (o.value < pass.value) pass = o;
      }
      if (!std::isfinite(pass.value)) {
        fit.message = "no starting point gives a finite likelihood";
        return fit;
      }
    } else {
      pass = scoring(f, best.th);
    }
    pass.iterations += best.iterations;
    // Still: every parameter moved by under kPassTolerance of its standard error.
    Eigen::VectorXd g;
    f.gradient_fisher(pass.th, g, H);
    const Eigen::VectorXd sigma = H.inverse().diagonal().cwiseMax(0.0).cwiseSqrt();
    const bool still =
        fit.passes > 1 && ((pass.th - best.th).cwiseAbs().array() <= kPassTolerance * sigma.array()).all();
    best = pass;
    if (still || fit.passes == kMaxPasses) break;
    reference = f.params(best.th);
    if (!fit.end_corrected && fit.passes > 1) break;  // only the blocks follow the optimum
  }
  fit.blocks = d.w.size();
  const Eigen::VectorXd& th = best.th;
  fit.iterations = best.iterations;
  fit.params = f.params(th);
  fit.neg_log_likelihood = best.value;

  const Eigen::LLT<Eigen::MatrixXd> llt(H);
  const AliasedPsd S(fit.params, d.dt, d.record_length);
  Eigen::MatrixXd dl;
  std::vector<double> S_j;
  f.log_gradients(th, dl, S_j);
  std::optional<OrdinateCovariance> cov;
  if (d.hann) cov = ordinate_covariance(d, ks, p, S, S_j);
  if (llt.info() != Eigen::Success) {
    fit.message = "the band's ordinates do not depend on every parameter here (singular information at the best of " +
                  std::to_string(starts.size()) + " starts)";
    fit.cov_log = H.completeOrthogonalDecomposition().pseudoInverse();
  } else {
    fit.cov_log = H.inverse();
    fit.ok = true;
    if (cov) {
      // Sandwich: J = segments sum_{k,l} u_k u_l^T c_kl, u = d ln S_j / d theta of each ordinate's block.
      Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, m);
      const std::size_t mk = ks.size();
      const std::vector<std::size_t>& block = d.block;
      for (std::size_t i = 0; i < mk; ++i) {
        const Eigen::VectorXd u = dl.col(Eigen::Index(block[i]));
        J += cov->c[0][i] * u * u.transpose();
        for (std::size_t L = 1; L <= 2; ++L) {
          if (i + L >= mk || cov->c[L][i] == 0.0) continue;
          const Eigen::VectorXd v = dl.col(Eigen::Index(block[i + L]));
          J += cov->c[L][i] * (u * v.transpose() + v * u.transpose());
        }
      }
      J *= double(p.segments);
      fit.cov_log = fit.cov_log * J * fit.cov_log;
    }
  }
  fit.mu_err = fit.params.mu * std::sqrt(fit.cov_log(0, 0));
  fit.Omega_err = fit.params.Omega * std::sqrt(fit.cov_log(1, 1));
  fit.A_err = m == 3 ? fit.params.A * std::sqrt(fit.cov_log(2, 2)) : fit.mu_err * *options.fdt_kappa;
  fit.gof_chi2_per_dof = gof_chi2_per_dof(d, S_j, cov ? &*cov : nullptr, m, fit.gof_dof);
  fit.gof_p_value = gof_p_value(fit.gof_chi2_per_dof, fit.gof_dof);
  if (!fit.ok) return fit;

  // A fit is a measurement only where its error bars mean what they say.
  const double band_lo = p.w[ks.front()], band_hi = p.w[ks.back()];
  const auto outside = [&](double x) { return x < band_lo / kRunawayFactor || x > band_hi * kRunawayFactor; };
  if (outside(fit.params.mu) || outside(fit.params.Omega)) {
    fit.ok = false;
    fit.message = format(
        "runaway: from every start the fit walked to mu = %.3g, Omega = %.3g [1/time], "
        "far outside the band's %.3g-%.3g, where its ordinates cannot pin them",
        fit.params.mu, fit.params.Omega, band_lo, band_hi);
    return fit;
  }
  // The error bars are the likelihood's curvature: they mean what they say only where -ln L is
  // close to its quadratic. Along each principal axis of the information H, two standard errors out must raise
  // it by 2 (its quadratic value) within a factor of 2 on each side; a valley that flattens
  // or walls off sooner (a degenerate optimum, round-off in the model) is no measurement.
  {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> axes(H);
    for (int i = 0; i < m && fit.ok; ++i) {
      const double lambda = axes.eigenvalues()(i);
      for (const double side : {-1.0, 1.0}) {
        const double rise = f.value(th + side * (2.0 / std::sqrt(lambda)) * axes.eigenvectors().col(i)) - best.value;
        if (rise >= kQuadraticRise[0] && rise <= kQuadraticRise[1]) continue;
        const Eigen::VectorXd dir = axes.eigenvectors().col(i);
        fit.ok = false;
        fit.message =
            format("not a quadratic optimum: two standard errors along (%.2f ln mu, %.2f ln Omega", dir(0), dir(1)) +
            (m == 3 ? format(", %.2f ln A", dir(2)) : std::string()) +
            format(
                ") raise -ln L by %.3g, not 2, so the error bars would not mean what they say "
                "(fitted mu = %.3g, Omega = %.3g [1/time])",
                rise, fit.params.mu, fit.params.Omega);
        break;
      }
    }
    if (!fit.ok) return fit;
  }
  // A mu or Omega the band cannot tell from its limits (0 or infinity): an overdamped spectrum
  // seen only above its corner Omega^2 / mu looks like a free particle's (Omega -> 0), one seen
  // only below mu like a spectrum without that corner (mu -> infinity), a resonance above the
  // band like white noise (Omega -> infinity). A fit there sits on a shallow bump whose curvature
  // says nothing: the likelihood's maximum is at the limit in most replicas, and the few
  // interior ones scattered far beyond their error bars. Held at 1000 times less and more, the
  // best of the other parameters must be worse by half of what the error bar claims there (for
  // 0, (x / sigma)^2 / 2), and by kResolvedRise (4 sigma) once that claims more. A tapered
  // -ln L counts each ordinate's information more than once: its rise is divided by the
  // sandwich's inflation of the variance.
  {
    const char* names[2] = {"mu", "Omega"};
    const double values[2] = {fit.params.mu, fit.params.Omega}, errors[2] = {fit.mu_err, fit.Omega_err};
    const Eigen::MatrixXd H_inv = H.inverse();
    // The limits, and the band's own edges: a feature claimed just inside the band (a resonance
    // at its upper edge) must also be told from one beyond it.
    struct Limit {
      double value;  // where the parameter is held [1/time]
      const char* what;
    };
    for (int a = 0; a < 2; ++a) {
      const double inflation = std::max(1.0, fit.cov_log(a, a) / H_inv(a, a));
      const double x = values[a];
      std::vector<Limit> limits = {{x / kRunawayFactor, "0"}, {x * kRunawayFactor, "infinity"}};
      if (x > band_lo / kEdgeFactor) limits.push_back({band_lo / kEdgeFactor, "a value below the band"});
      if (x < band_hi * kEdgeFactor) limits.push_back({band_hi * kEdgeFactor, "a value above the band"});
      for (const Limit& limit : limits) {
        // The question is put to the ordinates the model expects, not to this record's: asked of
        // the record, it passes the replicas whose noise happens to resolve the parameter, and
        // those are the ones that lie beyond the truth. The model is taken kIdentificationMargin
        // standard errors towards the limit (the others following along the covariance), so
        // that a fit whose confidence region reaches where the band cannot tell is refused.
        const double toward = limit.value < x ? -1.0 : 1.0;
        const Eigen::VectorXd th_c =
            th + toward * kIdentificationMargin * fit.cov_log.col(a) / std::sqrt(fit.cov_log(a, a));
        const AliasedPsd S_c(f.params(th_c), d.dt, d.record_length);
        Data expected = d;
        for (std::size_t j = 0; j < d.w.size(); ++j) expected.P[j] = d.model(S_c, j);
        const double floor = Objective(expected, options).value(th_c);
        const Objective profile(expected, options, Held{a, std::log(limit.value)});
        // The error bar claims |x - held| / sigma standard errors to there (to a limit at
        // infinity, any number: then kResolvedRise).
        const bool infinite = limit.value > x * (kRunawayFactor / 2);
        const double z = std::max(0.0, std::abs(x - limit.value) / errors[a] - kIdentificationMargin);
        const double needed = infinite ? kResolvedRise : std::min(kResolvedRise, 0.25 * z * z);
        // A profile that stays above the bar for kProfileIterations steps is taken as above it:
        // those that fall below (a band that cannot tell) get there within a few.
        const Optimum o =
            scoring(profile, profile.theta(f.params(th_c)), kProfileIterations, floor + needed * inflation);
        const double rise = (o.value - floor) / inflation;
        if (rise > needed) continue;
        fit.ok = false;
        // The rise grows as the record; a bar set by z grows with it too, so at least a
        // quarter more record, the parameters settling meanwhile.
        fit.record_factor = std::max(1.25, needed / std::max(rise, 1e-3 * needed));
        std::ostringstream os;
        os.precision(3);
        os << names[a] << " not resolved: this band cannot tell " << names[a] << " = " << x << " from " << limit.what
           << " (held at " << limit.value << ", -ln L rises by only " << rise << ", where a resolved value needs > "
           << needed << "): the band does not reach across the features that fix it (the corner Omega^2 / mu = "
           << fit.params.Omega * fit.params.Omega / fit.params.mu << " and mu of an overdamped spectrum, or "
           << "the resonance at Omega), or the record is too short to: a band that does, or a longer "
              "record, resolves it";
        fit.message = os.str();
        return fit;
      }
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(fit.cov_log);
  const double worst = std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
  if (!fit.cov_log.allFinite() || !(worst <= kMaxLogError)) {
    fit.ok = false;
    if (std::isfinite(worst)) fit.record_factor = std::max(1.25, (worst / kMaxLogError) * (worst / kMaxLogError));
    const Eigen::VectorXd dir = eig.eigenvectors().col(m - 1);
    fit.message = format("weakly identified: along (%.2f ln mu, %.2f ln Omega", dir(0), dir(1)) +
                  (m == 3 ? format(", %.2f ln A", dir(2)) : std::string()) +
                  format(
                      ") the likelihood is so flat that the error is %.2g in the log (a measurement needs "
                      "< %.2g): a longer record narrows it",
                      worst, kMaxLogError);
    if (band_hi < fit.params.mu)
      fit.message += format(
          "; the band ends below mu = %.3g, where an overdamped spectrum shows only its "
          "corner Omega^2 / mu, so a band reaching past mu also separates them",
          fit.params.mu);
  }
  if (fit.ok && !d.hann && fit.model_ok() == std::optional<bool>(false)) sandwich_for_misspecification(f, d, th, fit);
  return fit;
}

LangevinParams whittle_projection(const std::function<double(double)>& psd, double dt, const WhittleOptions& options,
                                  const LangevinParams& start) {
  // The band as a fine grid of unit ordinates whose values are the true spectrum: -ln L is then
  // the Whittle divergence of the model from it (up to a constant), whose minimum a fit of an
  // ever longer record approaches.
  constexpr std::size_t kGrid = 20000;
  Data d;
  d.dt = dt;
  const double lo = std::max(options.w_lo, 1e-12), hi = std::min(options.w_hi, M_PI / dt);
  for (std::size_t k = 0; k < kGrid; ++k) {
    const double w = lo + (hi - lo) * (double(k) + 0.5) / double(kGrid);
    d.w.push_back(w);
    d.P.push_back(psd(w));
    d.n.push_back(1.0);
    d.phase.push_back(AliasedPsd::Phase::of(w, dt));
  }
  const Objective f(d, options);
  Optimum best;
  for (const double factor : {1.0, 0.25, 4.0}) {
    const Optimum o = scoring(f, f.theta({start.mu * factor, start.Omega, start.A * factor}));
    if (o.value < best.value) best = o;
  }
  return f.params(best.th);
}

}  // namespace granular_langevin::analysis
