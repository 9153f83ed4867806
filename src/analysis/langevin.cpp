#include "granular_langevin/analysis/langevin.hpp"

#include <cmath>
#include <complex>

#include "granular_langevin/core/engine/random.hpp"

namespace granular_langevin::analysis {

Eigen::Matrix2d propagator(const LangevinParams& p, double dt) {
  // Phi = e^{-mu dt/2} [C 1 + S (M + mu/2 1)], C = cos(w1 dt), S = sin(w1 dt)/w1,
  // w1^2 = Omega^2 - mu^2/4; cosh/sinh when w1^2 < 0, Taylor series near critical damping.
  const double w2 = p.Omega * p.Omega - 0.25 * p.mu * p.mu;
  const double x2 = w2 * dt * dt;
  double C, S;
  if (std::abs(x2) < 1e-8) {
    C = 1.0 - 0.5 * x2 + x2 * x2 / 24.0;
    S = dt * (1.0 - x2 / 6.0 + x2 * x2 / 120.0);
  } else if (w2 > 0.0) {
    const double w1 = std::sqrt(w2);
    C = std::cos(w1 * dt);
    S = std::sin(w1 * dt) / w1;
  } else {
    const double k = std::sqrt(-w2);
    C = std::cosh(k * dt);
    S = std::sinh(k * dt) / k;
  }
  Eigen::Matrix2d K;  // M + mu/2 1
  K << 0.5 * p.mu, 1.0, -p.Omega * p.Omega, -0.5 * p.mu;
  return std::exp(-0.5 * p.mu * dt) * (C * Eigen::Matrix2d::Identity() + S * K);
}

Eigen::Matrix2d stationary_covariance(const LangevinParams& p) {
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  C(0, 0) = p.A / (2.0 * p.mu * p.Omega * p.Omega);
  C(1, 1) = p.A / (2.0 * p.mu);
  return C;
}

double continuous_psd(const LangevinParams& p, double w) {
  const double a = p.Omega * p.Omega - w * w;
  return p.A / (a * a + p.mu * p.mu * w * w);
}

AliasedPsd::Phase AliasedPsd::Phase::of(double w, double dt) {
  const double c1 = std::cos(w * dt), s1 = std::sin(w * dt);
  return {c1, s1, c1 * c1 - s1 * s1, 2.0 * s1 * c1};
}

AliasedPsd::AliasedPsd(const LangevinParams& p, double dt, std::size_t record_length)
    : dt_(dt), Phi_(propagator(p, dt)) {
  const Eigen::Matrix2d C = stationary_covariance(p);
  c00_ = C(0, 0);
  tr_ = Phi_.trace();
  det_ = Phi_.determinant();
  alpha_ = Phi_(0, 0) * C(0, 0) + Phi_(0, 1) * C(1, 0);
  beta_ = det_ * C(0, 0);
  if (record_length > 0) {
    // Phi^n by squaring, not propagator(p, n dt): over a long record the overdamped cosh(k n dt)
    // overflows before e^{-mu n dt / 2} underflows, while the powers just decay to zero.
    Eigen::Matrix2d power = Eigen::Matrix2d::Identity(), base = Phi_;
    for (std::size_t n = record_length; n > 0; n >>= 1) {
      if (n & 1) power = power * base;
      base = base * base;
    }
    const Eigen::Matrix2d M = (Eigen::Matrix2d::Identity() - power) * C;
    m0_ = M(0, 0), m1_ = M(1, 0);
    inv_n_ = 1.0 / double(record_length);
  }
}

double AliasedPsd::at(const Phase& e) const {
  // z = c1 - i s1, z^2 = c2 - i s2: Re(num / den) = Re(num conj(den)) / |den|^2.
  const double den_r = 1.0 - tr_ * e.c1 + det_ * e.c2, den_i = tr_ * e.s1 - det_ * e.s2;
  const double num_r = alpha_ * e.c1 - beta_ * e.c2, num_i = beta_ * e.s2 - alpha_ * e.s1;
  const double den2 = den_r * den_r + den_i * den_i;
  double s = c00_ + 2.0 * (num_r * den_r + num_i * den_i) / den2;
  if (inv_n_ > 0.0) {
    // [B (1 - B)^-2 M]_00 = z [Phi adj(1 - B)^2 M]_00 / den^2, adj(1 - B) = 1 - (tr - Phi) z.
    using cd = std::complex<double>;
    const cd z(e.c1, -e.s1);
    const cd a00 = 1.0 - Phi_(1, 1) * z, a01 = Phi_(0, 1) * z, a10 = Phi_(1, 0) * z, a11 = 1.0 - Phi_(0, 0) * z;
    const cd v0 = a00 * m0_ + a01 * m1_, v1 = a10 * m0_ + a11 * m1_;
    const cd w0 = a00 * v0 + a01 * v1, w1 = a10 * v0 + a11 * v1;
    const cd num = z * (Phi_(0, 0) * w0 + Phi_(0, 1) * w1);
    const cd den(den_r, den_i);
    s -= 2.0 * inv_n_ * (num * std::conj(den * den)).real() / (den2 * den2);
  }
  return dt_ * s;
}

SyntheticRecord simulate_langevin(const LangevinParams& p, double dt, std::size_t n, std::uint64_t seed) {
  const Eigen::Matrix2d Phi = propagator(p, dt), C = stationary_covariance(p);
  const Eigen::Matrix2d Sigma = C - Phi * C * Phi.transpose();
  const Eigen::LLT<Eigen::Matrix2d> llt(Sigma);
  const Eigen::Matrix2d L = llt.matrixL();
  core::Rng rng = core::make_rng(seed, 7);
  SyntheticRecord r;
  r.Z.resize(n);
  r.V.resize(n);
  Eigen::Vector2d x(std::sqrt(C(0, 0)) * core::standard_normal(rng), std::sqrt(C(1, 1)) * core::standard_normal(rng));
  for (std::size_t j = 0; j < n; ++j) {
    r.Z[j] = x(0);
    r.V[j] = x(1);
    const Eigen::Vector2d xi(core::standard_normal(rng), core::standard_normal(rng));
    x = Phi * x + L * xi;
  }
  return r;
}

}  // namespace granular_langevin::analysis
