#include "granular_langevin/analysis/langevin.hpp"

#include <cmath>

#include "granular_langevin/core/random.hpp"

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

AliasedPsd::AliasedPsd(const LangevinParams& p, double dt)
    : dt_(dt), Phi_(propagator(p, dt)), C_(stationary_covariance(p)) {}

double AliasedPsd::operator()(double w) const {
  using cd = std::complex<double>;
  const cd z = std::polar(1.0, -w * dt_);
  const cd b00 = Phi_(0, 0) * z, b01 = Phi_(0, 1) * z, b10 = Phi_(1, 0) * z, b11 = Phi_(1, 1) * z;
  // (1 - B)^-1 by the 2x2 formula, then R = B (1 - B)^-1; only row 0 of R C is needed.
  const cd a00 = 1.0 - b00, a01 = -b01, a10 = -b10, a11 = 1.0 - b11;
  const cd det = a00 * a11 - a01 * a10;
  const cd i00 = a11 / det, i01 = -a01 / det, i10 = -a10 / det;
  const cd r00 = b00 * i00 + b01 * i10;
  const cd r01 = b00 * i01 + b01 * (a00 / det);
  const double rc = (r00 * C_(0, 0) + r01 * C_(1, 0)).real();
  return dt_ * (C_(0, 0) + 2.0 * rc);
}

SyntheticRecord simulate_langevin(const LangevinParams& p, double dt, std::size_t n,
                                  std::uint64_t seed) {
  const Eigen::Matrix2d Phi = propagator(p, dt), C = stationary_covariance(p);
  const Eigen::Matrix2d Sigma = C - Phi * C * Phi.transpose();
  const Eigen::LLT<Eigen::Matrix2d> llt(Sigma);
  const Eigen::Matrix2d L = llt.matrixL();
  core::Rng rng = core::make_rng(seed, 7);
  SyntheticRecord r;
  r.Z.resize(n);
  r.V.resize(n);
  Eigen::Vector2d x(std::sqrt(C(0, 0)) * core::standard_normal(rng),
                    std::sqrt(C(1, 1)) * core::standard_normal(rng));
  for (std::size_t j = 0; j < n; ++j) {
    r.Z[j] = x(0);
    r.V[j] = x(1);
    const Eigen::Vector2d xi(core::standard_normal(rng), core::standard_normal(rng));
    x = Phi * x + L * xi;
  }
  return r;
}

}  // namespace granular_langevin::analysis
