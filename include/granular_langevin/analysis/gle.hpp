// The next model when the Markovian Langevin equation is rejected (docs/analysis.md §8): a
// generalised Langevin equation (GLE) of the COM with one exponential memory, through its Markov
// embedding x = (Z - Zbar, V, Y):
//   dZ = V dt
//   dV = (-Omega^2 Z - gamma0 V + Y) dt + sqrt(A) dW_V
//   dY = (-(gamma1 / tau) V - Y / tau) dt + sqrt(B) dW_Y
// Y is the memory force -int_0^inf (gamma1 / tau) e^{-s / tau} V(t - s) ds plus its own coloured
// noise, so the friction kernel is gamma(t) = 2 gamma0 delta(t) + (gamma1 / tau) e^{-t / tau} and
// the friction at angular frequency w is mu(w) = Re gamma_hat(w) = gamma0 + gamma1 / (1 + w^2 tau^2).
// The spectrum of Z alone is a ratio of polynomials with five free coefficients, so the six
// parameters are not all identified from it: the fit ties B = A gamma1 / (gamma0 tau^2), the
// FDT of the second kind (Y's noise is the memory's own thermal noise at the temperature that
// A = 2 gamma0 kT / M sets). gamma1 = 0 is the Markovian model (mu = gamma0): the two nest, and
// a likelihood ratio compares them.
// Exact: the PSD of the sampled process and the synthetic records come from the embedding's
// propagator, as for the Langevin model (langevin.hpp).
// Hand-written: the model and its spectral likelihood are the product; see whittle.hpp.
#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "granular_langevin/analysis/langevin.hpp"
#include "granular_langevin/analysis/periodogram.hpp"

namespace granular_langevin::analysis {

struct GleParams {
  double Omega = 1.0;   // restoring frequency [rad/time]
  double gamma0 = 1.0;  // instantaneous friction [1/time]
  double gamma1 = 0.0;  // memory friction, the kernel's integral [1/time]
  double tau = 1.0;     // memory time [time]
  double A = 1.0;       // noise intensity on V [length^2/time^3]
  double B = 0.0;       // noise intensity on Y [length^2/time^5]; the fit ties it (below)
  double mu_at(double w) const { return gamma0 + gamma1 / (1.0 + w * w * tau * tau); }  // Re gamma_hat [1/time]
};

// Drift matrix of (Z, V, Y) and the stationary covariance C (M C + C M^T + diag(0, A, B) = 0).
Eigen::Matrix3d gle_drift(const GleParams& p);
Eigen::Matrix3d gle_stationary_covariance(const GleParams& p);

// Exact PSD of the samples Z(j dt) of an infinite record (two-sided, angular, as periodogram.hpp):
// dt [C + 2 Re((1 - z Phi)^-1 z Phi C)]_zz with z = e^{-i w dt} and Phi = exp(M dt); with
// record_length n > 0, the expected periodogram of an n-sample record at its Fourier
// frequencies (the end effect, as AliasedPsd has it).
class GlePsd {
 public:
  GlePsd(const GleParams& p, double dt, std::size_t record_length = 0);
  double operator()(double w) const;

 private:
  double dt_;
  Eigen::Matrix3d Phi_;
  Eigen::Vector3d PhiC0_;  // Phi C e_z
  double c00_;
  Eigen::Vector3d end_ = Eigen::Vector3d::Zero();  // (1 - Phi^n) C e_z
  double inv_n_ = 0.0;
};

// An exact record of the embedding at spacing dt, started in its stationary state; Z, V and Y.
SyntheticRecord simulate_gle(const GleParams& p, double dt, std::size_t n, std::uint64_t seed);

// Whittle fit of a spectral model with log-parameters theta to the band lo:hi of an untapered
// periodogram (the model is each segment's expected periodogram). The band's ordinates are averaged in
// log-spaced blocks narrow enough that the model is its value at each block's mean frequency.
struct SpectralFit {
  bool ok = false;
  std::string message;
  Eigen::VectorXd theta;            // fitted log-parameters
  Eigen::MatrixXd cov, cov_robust;  // their covariance: inverse Fisher, and the sandwich
  double neg_log_likelihood = std::numeric_limits<double>::quiet_NaN();
  double gof_chi2_per_dof = std::numeric_limits<double>::quiet_NaN();
  int gof_dof = 0;
  double gof_p_value = std::numeric_limits<double>::quiet_NaN();
  std::size_t ordinates = 0;
};
// model(theta) returns the model PSD at w for those parameters.
using SpectralModel = std::function<std::function<double(double)>(const Eigen::VectorXd&)>;
// Ordinates k with excluded[k] (the drive and its aliases) are left out; the log-parameters
// listed in `resolved` (index, name) must be told from 0 and infinity (held 1000 times less and
// more).
SpectralFit spectral_fit(const Periodogram& p, const std::vector<bool>& excluded, double lo, double hi,
                         const SpectralModel& model, const std::vector<Eigen::VectorXd>& starts,
                         const std::vector<std::pair<int, std::string>>& resolved);

// The GLE's and the Markovian model's fits in one band, and the likelihood ratio between them.
struct GleComparison {
  SpectralFit markov, gle;  // theta: ln(Omega, gamma0, A) and ln(Omega, gamma0, gamma1, tau, A)
  GleParams markov_params, gle_params;
  double lr = std::numeric_limits<double>::quiet_NaN();  // 2 (ln L_gle - ln L_markov)
  // chi^2 with 2 dof (gamma1, tau): approximate, as tau is not identified at gamma1 = 0.
  double lr_p_value = std::numeric_limits<double>::quiet_NaN();
};
GleComparison compare_gle(const Periodogram& p, const std::vector<bool>& excluded, double lo, double hi,
                          const LangevinParams& start);

// From the GLE fit's log-parameters ln(Omega, gamma0, gamma1, tau, A), B by the FDT of the second kind.
GleParams gle_params(const Eigen::VectorXd& theta);

}  // namespace granular_langevin::analysis
