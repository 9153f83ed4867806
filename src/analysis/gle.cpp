#include "granular_langevin/analysis/gle.hpp"

#include <boost/math/special_functions/gamma.hpp>
#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <complex>

#include "granular_langevin/analysis/whittle.hpp"
#include "granular_langevin/core/engine/random.hpp"

namespace granular_langevin::analysis {

namespace {

constexpr std::size_t kBlocks = 1500;  // log-spaced blocks across a band, at most
constexpr double kStep = 1e-5;         // finite-difference step in the log-parameters
constexpr int kMaxIterations = 300;
constexpr double kLimitFactor = 1e3;  // a parameter's limits 0 and infinity, as held in the limit tests

// A block's model is the PSD at its mean frequency: blocks at most this wide in ln w, so that
// a resonance of quality Q < 1 / kBlockWidth is resolved.
constexpr double kBlockWidth = 0.01;

struct Blocks {
  std::vector<double> w, P, n;  // mean frequency, mean ordinate, ordinates x segments
};

Blocks blocks_of(const Periodogram& p, const std::vector<bool>& excluded, double lo, double hi) {
  Blocks b;
  std::size_t k = 1;
  while (k + 1 < p.w.size() && p.w[k] < lo) ++k;
  const double width = std::max(kBlockWidth, std::log(hi / std::max(lo, p.w[1])) / double(kBlocks));
  while (k + 1 < p.w.size() && p.w[k] <= hi) {
    const double end = p.w[k] * std::exp(width);
    double w = 0.0, P = 0.0;
    std::size_t count = 0;
    for (; k + 1 < p.w.size() && p.w[k] <= hi && (count == 0 || p.w[k] < end); ++k) {
      if (k < excluded.size() && excluded[k]) continue;
      w += p.w[k], P += p.P[k], ++count;
    }
    if (count == 0) continue;
    b.w.push_back(w / double(count));
    b.P.push_back(P / double(count));
    b.n.push_back(double(count) * p.segments);
  }
  return b;
}

double neg_log_likelihood(const Blocks& b, const std::function<double(double)>& S) {
  double f = 0.0;
  for (std::size_t j = 0; j < b.w.size(); ++j) {
    const double s = S(b.w[j]);
    if (!(s > 0.0) || !std::isfinite(s)) return std::numeric_limits<double>::infinity();
    f += b.n[j] * (std::log(s) + b.P[j] / s);
  }
  return f;
}

// d ln S_j / d theta (central differences, rows) and S_j.
void log_gradients(const Blocks& b, const SpectralModel& model, const Eigen::VectorXd& th, Eigen::MatrixXd& dl,
                   std::vector<double>& S_j) {
  const Eigen::Index m = th.size(), J = Eigen::Index(b.w.size());
  dl.resize(m, J);
  const auto S = model(th);
  S_j.resize(b.w.size());
  for (Eigen::Index j = 0; j < J; ++j) S_j[std::size_t(j)] = S(b.w[std::size_t(j)]);
  for (Eigen::Index a = 0; a < m; ++a) {
    Eigen::VectorXd t = th;
    t(a) += kStep;
    const auto up = model(t);
    t(a) -= 2 * kStep;
    const auto down = model(t);
    for (Eigen::Index j = 0; j < J; ++j) {
      const double u = up(b.w[std::size_t(j)]), d = down(b.w[std::size_t(j)]);
      dl(a, j) = (u - d) / ((u + d) * kStep);
    }
  }
}

// The gradient of -ln L, sum_j n_j (1 - P_j / S_j) d ln S_j / d theta, from log_gradients' output.
Eigen::VectorXd score(const Blocks& b, const Eigen::MatrixXd& dl, const std::vector<double>& S_j) {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(dl.rows());
  for (std::size_t j = 0; j < b.w.size(); ++j) g += b.n[j] * (1.0 - b.P[j] / S_j[j]) * dl.col(Eigen::Index(j));
  return g;
}

// Fisher scoring with step halving from th: at most max_iterations steps, and none once -ln L
// is below stop_below (a question already answered). The optimum and -ln L there.
std::pair<Eigen::VectorXd, double> scoring(const Blocks& b, const SpectralModel& model, Eigen::VectorXd th,
                                           int max_iterations,
                                           double stop_below = -std::numeric_limits<double>::infinity()) {
  const auto value = [&](const Eigen::VectorXd& t) { return neg_log_likelihood(b, model(t)); };
  const Eigen::VectorXd n = Eigen::Map<const Eigen::VectorXd>(b.n.data(), Eigen::Index(b.n.size()));
  Eigen::MatrixXd dl, F;
  std::vector<double> S_j;
  double f = value(th);
  for (int it = 0; it < max_iterations && std::isfinite(f) && !(f < stop_below); ++it) {
    log_gradients(b, model, th, dl, S_j);
    const Eigen::VectorXd g = score(b, dl, S_j);
    F = dl * n.asDiagonal() * dl.transpose();
    // A little Levenberg damping: a memory that the band cannot see leaves F near singular.
    F.diagonal() *= 1.0 + 1e-9;
    const Eigen::VectorXd step = F.ldlt().solve(-g);
    if (!step.allFinite()) break;
    double lambda = 1.0, trial = value(th + step);
    for (int h = 0; h < 40 && !(trial <= f); ++h) lambda *= 0.5, trial = value(th + lambda * step);
    if (!(trial <= f)) break;
    th += lambda * step;
    const double gain = f - trial;
    f = trial;
    if (lambda * step.norm() < 1e-9 || gain < 1e-12 * std::abs(f)) break;
  }
  return {th, f};
}

}  // namespace

Eigen::Matrix3d gle_drift(const GleParams& p) {
  Eigen::Matrix3d M;
  M << 0.0, 1.0, 0.0, -p.Omega * p.Omega, -p.gamma0, 1.0, 0.0, -p.gamma1 / p.tau, -1.0 / p.tau;
  return M;
}

Eigen::Matrix3d gle_stationary_covariance(const GleParams& p) {
  // M C + C M^T = -Q as a 9 x 9 linear system in vec(C) (column-major): (I (x) M + M (x) I).
  const Eigen::Matrix3d M = gle_drift(p);
  Eigen::Matrix<double, 9, 9> K = Eigen::Matrix<double, 9, 9>::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      K.block<3, 3>(3 * j, 3 * j) += (i == j ? 1.0 : 0.0) * M;               // I (x) M
      K.block<3, 3>(3 * i, 3 * j) += M(i, j) * Eigen::Matrix3d::Identity();  // M (x) I
    }
  Eigen::Matrix<double, 9, 1> q = Eigen::Matrix<double, 9, 1>::Zero();
  q(4) = -p.A, q(8) = -p.B;
  const Eigen::Matrix<double, 9, 1> c = K.partialPivLu().solve(q);
  Eigen::Matrix3d C = Eigen::Map<const Eigen::Matrix3d>(c.data());
  return 0.5 * (C + C.transpose());
}

GlePsd::GlePsd(const GleParams& p, double dt, std::size_t record_length) : dt_(dt), Phi_((gle_drift(p) * dt).exp()) {
  const Eigen::Matrix3d C = gle_stationary_covariance(p);
  PhiC0_ = Phi_ * C.col(0);
  c00_ = C(0, 0);
  if (record_length > 0) {
    // Phi^n by squaring (see AliasedPsd), and (1 - Phi^n) C's first column.
    Eigen::Matrix3d power = Eigen::Matrix3d::Identity(), base = Phi_;
    for (std::size_t n = record_length; n > 0; n >>= 1) {
      if (n & 1) power = power * base;
      base = base * base;
    }
    end_ = (Eigen::Matrix3d::Identity() - power) * C.col(0);
    inv_n_ = 1.0 / double(record_length);
  }
}

double GlePsd::operator()(double w) const {
  using cd = std::complex<double>;
  const cd z = std::polar(1.0, -w * dt_);
  const Eigen::Matrix3cd R_inv = (Eigen::Matrix3cd::Identity() - z * Phi_.cast<cd>()).inverse();
  // [(1 - z Phi)^-1 z Phi C]_zz: the first row of the inverse times z Phi C e_z.
  double s = c00_ + 2.0 * (z * (R_inv.row(0) * PhiC0_.cast<cd>())(0)).real();
  if (inv_n_ > 0.0) {
    // An n-sample record's expected periodogram at its Fourier frequencies (z^n = 1):
    // less (2 / n) Re[z Phi (1 - z Phi)^-2 (1 - Phi^n) C]_zz, as for the Langevin model.
    const Eigen::Vector3cd v = R_inv * (R_inv * end_.cast<cd>());
    s -= 2.0 * inv_n_ * (z * (Phi_.row(0).cast<cd>() * v)(0)).real();
  }
  return dt_ * s;
}

SyntheticRecord simulate_gle(const GleParams& p, double dt, std::size_t n, std::uint64_t seed) {
  const Eigen::Matrix3d Phi = (gle_drift(p) * dt).exp(), C = gle_stationary_covariance(p);
  const Eigen::Matrix3d Sigma = C - Phi * C * Phi.transpose();
  // The one-step noise's square root from its eigen-decomposition: Z's share is tiny at small
  // dt, and a Cholesky factor of the nearly singular matrix loses it.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (Sigma + Sigma.transpose()));
  const Eigen::Matrix3d L = es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> ec(C);
  const Eigen::Matrix3d L0 = ec.eigenvectors() * ec.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  core::Rng rng = core::make_rng(seed, 11);
  const auto normals = [&] {
    return Eigen::Vector3d(core::standard_normal(rng), core::standard_normal(rng), core::standard_normal(rng));
  };
  Eigen::Vector3d x = L0 * normals();
  SyntheticRecord r;
  r.Z.resize(n);
  r.V.resize(n);
  r.Y.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    r.Z[j] = x(0), r.V[j] = x(1), r.Y[j] = x(2);
    x = Phi * x + L * normals();
  }
  return r;
}

SpectralFit spectral_fit(const Periodogram& p, const std::vector<bool>& excluded, double lo, double hi,
                         const SpectralModel& model, const std::vector<Eigen::VectorXd>& starts,
                         const std::vector<std::pair<int, std::string>>& resolved) {
  SpectralFit fit;
  const Blocks b = blocks_of(p, excluded, lo, hi);
  for (double n : b.n) fit.ordinates += std::size_t(n / p.segments);
  if (b.w.size() < 12) {
    fit.message = "fewer than 12 blocks of ordinates in the band";
    return fit;
  }
  Eigen::VectorXd best_th;
  double best = std::numeric_limits<double>::infinity();
  for (const Eigen::VectorXd& start : starts) {
    const auto [th, f] = scoring(b, model, start, kMaxIterations);
    if (f < best) best = f, best_th = th;
  }
  if (!std::isfinite(best)) {
    fit.message = "no start gives a finite likelihood";
    return fit;
  }
  fit.theta = best_th;
  fit.neg_log_likelihood = best;
  Eigen::MatrixXd dl, F;
  std::vector<double> S_j;
  log_gradients(b, model, best_th, dl, S_j);
  const Eigen::Index m = best_th.size();
  F = Eigen::MatrixXd::Zero(m, m);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, m);
  std::vector<double> ratio(b.w.size());
  for (std::size_t j = 0; j < b.w.size(); ++j) {
    const Eigen::VectorXd u = dl.col(Eigen::Index(j));
    ratio[j] = b.P[j] / S_j[j];
    F += b.n[j] * u * u.transpose();
    J += b.n[j] * b.n[j] / (b.n[j] + 1.0) * ratio[j] * ratio[j] * u * u.transpose();  // as whittle.cpp's sandwich
  }
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(F);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0.0).all()) {
    fit.message = "singular information: the band does not fix every parameter";
    return fit;
  }
  fit.cov = F.inverse();
  // The observed curvature, for the sandwich: differences of the score.
  Eigen::MatrixXd H(m, m);
  constexpr double h = 1e-3;
  for (Eigen::Index a = 0; a < m; ++a) {
    Eigen::VectorXd g[2];
    for (int side = 0; side < 2; ++side) {
      Eigen::VectorXd t = best_th;
      t(a) += side ? -h : h;
      Eigen::MatrixXd dl_t;
      std::vector<double> S_t;
      log_gradients(b, model, t, dl_t, S_t);
      g[side] = score(b, dl_t, S_t);
    }
    H.col(a) = (g[0] - g[1]) / (2 * h);
  }
  H = 0.5 * (H + H.transpose()).eval();
  const Eigen::LLT<Eigen::MatrixXd> llt(H);
  fit.cov_robust = llt.info() == Eigen::Success ? Eigen::MatrixXd(H.inverse() * J * H.inverse()) : fit.cov;
  fit.gof_chi2_per_dof = gof_chi2_per_dof(b.w, b.n, ratio, int(m), fit.gof_dof);
  fit.gof_p_value = gof_p_value(fit.gof_chi2_per_dof, fit.gof_dof);
  // As for the Langevin fits (whittle.hpp): an error above kMaxLogError in a log-parameter is no
  // measurement (a memory too fast or too weak for the band to see).
  const double worst = fit.cov.diagonal().cwiseMax(0.0).cwiseSqrt().maxCoeff();
  fit.ok = fit.cov.allFinite() && worst <= kMaxLogError;
  if (!fit.ok) {
    fit.message = "weakly identified: a log-parameter's error is " + std::to_string(worst) +
                  " (a measurement needs < 1/3): the band does not fix every parameter";
    return fit;
  }
  // Each parameter in `resolved` held at 1000 times less and more, the others refitted, must
  // raise -ln L by kResolvedRise, as the Langevin fit's limit tests ask (whittle.cpp): a curvature
  // can look firm on a degenerate optimum (a long memory standing in for the spring, Omega -> 0).
  for (const auto& limit_test : resolved) {
    const Eigen::Index a = limit_test.first;  // not a structured binding: a lambda captures it
    const std::string& name = limit_test.second;
    for (const double side : {-1.0, 1.0}) {
      const double held = best_th(a) + side * std::log(kLimitFactor);
      const SpectralModel profile = [&](const Eigen::VectorXd& others) {
        Eigen::VectorXd t(m);
        for (Eigen::Index i = 0, k = 0; i < m; ++i) t(i) = i == a ? held : others(k++);
        return model(t);
      };
      Eigen::VectorXd start(m - 1);
      for (Eigen::Index i = 0, k = 0; i < m; ++i)
        if (i != a) start(k++) = best_th(i);
      const double rise = scoring(b, profile, start, kProfileIterations, best + kResolvedRise).second - best;
      if (rise > kResolvedRise) continue;
      fit.ok = false;
      fit.message = name + " not resolved from " + (side < 0 ? "0" : "infinity") + ": held 1000 times " +
                    (side < 0 ? "less" : "more") + ", -ln L rises by only " + std::to_string(rise) +
                    " (a resolved value needs > 8)";
      return fit;
    }
  }
  return fit;
}

GleParams gle_params(const Eigen::VectorXd& th) {
  GleParams p;
  p.Omega = std::exp(th(0)), p.gamma0 = std::exp(th(1)), p.gamma1 = std::exp(th(2));
  p.tau = std::exp(th(3)), p.A = std::exp(th(4));
  p.B = p.A * p.gamma1 / (p.gamma0 * p.tau * p.tau);  // the FDT of the second kind
  return p;
}

GleComparison compare_gle(const Periodogram& p, const std::vector<bool>& excluded, double lo, double hi,
                          const LangevinParams& start) {
  GleComparison c;
  const double dt = p.dt;
  const std::size_t n = p.n;  // each segment's expected periodogram, end effects included
  const SpectralModel markov = [dt, n](const Eigen::VectorXd& th) {
    const AliasedPsd S({std::exp(th(1)), std::exp(th(0)), std::exp(th(2))}, dt, n);
    return std::function<double(double)>([S](double w) { return S(w); });
  };
  Eigen::VectorXd m0(3);
  m0 << std::log(start.Omega), std::log(start.mu), std::log(start.A);
  c.markov = spectral_fit(p, excluded, lo, hi, markov, {m0}, {});
  if (!c.markov.ok) return c;
  const Eigen::VectorXd& mt = c.markov.theta;
  c.markov_params = {std::exp(mt(0)), std::exp(mt(1)), 0.0, 1.0, std::exp(mt(2)), 0.0};
  const SpectralModel gle = [dt, n](const Eigen::VectorXd& th) {
    const GlePsd S(gle_params(th), dt, n);
    return std::function<double(double)>([S](double w) { return S(w); });
  };
  // Starts: the Markovian fit itself (a memory too weak to matter), and with a memory of a
  // third of its friction over times around the resonance's period.
  std::vector<Eigen::VectorXd> starts;
  const double Om = c.markov_params.Omega, g0 = c.markov_params.gamma0, A = c.markov_params.A;
  Eigen::VectorXd nested(5);
  nested << std::log(Om), std::log(g0), std::log(1e-4 * g0), std::log(1.0 / Om), std::log(A);
  starts.push_back(nested);
  for (const double tau : {0.3 / Om, 3.0 / Om, 30.0 / Om}) {
    Eigen::VectorXd t(5);
    t << std::log(Om), std::log(0.7 * g0), std::log(0.3 * g0), std::log(tau), std::log(0.7 * A);
    starts.push_back(t);
  }
  c.gle = spectral_fit(p, excluded, lo, hi, gle, starts, {{0, "Omega"}, {3, "tau"}});
  if (!std::isfinite(c.gle.neg_log_likelihood)) return c;
  // The ratio needs only the likelihoods: where the memory vanishes its time is not identified
  // (the GLE fit is then not ok) but its likelihood is the Markovian one's.
  c.gle_params = gle_params(c.gle.theta);
  c.lr = std::max(0.0, 2.0 * (c.markov.neg_log_likelihood - c.gle.neg_log_likelihood));
  c.lr_p_value = boost::math::gamma_q(1.0, 0.5 * c.lr);  // chi^2, 2 dof
  return c;
}

}  // namespace granular_langevin::analysis
