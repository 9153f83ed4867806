// The damped-oscillator Langevin model of the COM (docs/physics.md sections 2 and 6):
//   dV = [-Omega^2 (Z - Zbar) - mu V] dt + sqrt(A) dW,   A = I / M^2,
// its exact discretisation (Norrelykke & Flyvbjerg 2011) for synthetic records, and the exact
// power spectrum of its samples at spacing dt (aliasing included). Valid in the under-,
// critically and over-damped regimes: sin(w1 t)/w1 is read as the entire function of w1^2.
#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <vector>

namespace granular_langevin::analysis {

struct LangevinParams {
  double mu = 1.0;     // damping [1/time]
  double Omega = 1.0;  // restoring frequency [rad/time]
  double A = 1.0;      // noise intensity I/M^2 [length^2/time^3]
};

// Propagator Phi = exp(M dt) of (Z - Zbar, V), M = [[0, 1], [-Omega^2, -mu]].
Eigen::Matrix2d propagator(const LangevinParams& p, double dt);
// Stationary covariance diag(A / (2 mu Omega^2), A / (2 mu)).
Eigen::Matrix2d stationary_covariance(const LangevinParams& p);
// Continuous-time two-sided angular PSD of Z: A / ((Omega^2 - w^2)^2 + mu^2 w^2).
double continuous_psd(const LangevinParams& p, double w);

// Exact PSD of the samples Z(j dt) of an infinite record at angular frequency w:
// dt [C + 2 Re(B (1 - B)^-1) C]_zz with B = Phi e^{-i w dt}. Precompute Phi and C once per
// parameter set, and the phase factors once per frequency: a fit evaluates it ~100 times at
// each of up to 20000 frequencies per band.
// With record_length n > 0 it is instead the expected periodogram of an n-sample record at its
// Fourier frequencies (docs/physics.md §6.2, end effect or leakage): with z^n = 1 the finite-record sum
// reduces to S_al - (2 dt / n) Re[B (1 - B)^-2 (1 - Phi^n) C]_zz. The correction is ~2 Var Z /
// (T w^2), which outgrows the w^-4 tail of a short record (8 % at T = 1638 in w = 10-31).
class AliasedPsd {
 public:
  // cos and sin of w dt and 2 w dt: the only place the frequency enters.
  struct Phase {
    double c1, s1, c2, s2;
    static Phase of(double w, double dt);
  };
  AliasedPsd(const LangevinParams& p, double dt, std::size_t record_length = 0);
  double operator()(double w) const { return at(Phase::of(w, dt_)); }
  double at(const Phase& e) const;

 private:
  double dt_, c00_;
  // The 2x2 algebra in closed form, z = e^{-i w dt}: [B (1 - B)^-1 C]_zz =
  // (alpha z - beta z^2) / (1 - tr z + det z^2), tr and det those of Phi,
  // alpha = Phi_00 C_00 + Phi_01 C_10, beta = det C_00 (one complex quotient, no complex library
  // division: libgcc's __divdc3 and sincos took 18 % of an analysis each, perf).
  double tr_, det_, alpha_, beta_;
  // Finite record: Phi, column 0 of (1 - Phi^n) C, and 1/n (0: infinite record).
  Eigen::Matrix2d Phi_;
  double m0_ = 0.0, m1_ = 0.0, inv_n_ = 0.0;
};

// Exact synthetic record of Z - Zbar (and V) sampled at dt, from the stationary state.
struct SyntheticRecord {
  std::vector<double> Z, V;
  std::vector<double> Y;  // a GLE embedding's auxiliary variable (gle.hpp); empty for the Langevin model
};
SyntheticRecord simulate_langevin(const LangevinParams& p, double dt, std::size_t n, std::uint64_t seed);

}  // namespace granular_langevin::analysis
