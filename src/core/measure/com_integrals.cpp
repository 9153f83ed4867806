#include "granular_langevin/core/measure/com_integrals.hpp"

#include <cmath>

namespace granular_langevin::core {

ComMoments& ComMoments::operator-=(const ComMoments& o) {
  time -= o.time;
  Z -= o.Z;
  Z2 -= o.Z2;
  V2 -= o.V2;
  K -= o.K;
  Kx -= o.Kx;
  V_phasor -= o.V_phasor;
  return *this;
}

ComMoments operator-(ComMoments a, const ComMoments& b) { return a -= b; }

void exp_moments(double w, double D, std::complex<double> J[3]) {
  const double x = w * D;
  if (std::abs(x) < 1.0) {
    // J_k = D^{k+1} sum_n (i x)^n / (n! (n + k + 1)); 24 terms reach 1/24! ~ 1.6e-24.
    std::complex<double> term(1.0, 0.0), s0{}, s1{}, s2{};
    for (int n = 0; n < 24; ++n) {
      s0 += term / double(n + 1);
      s1 += term / double(n + 2);
      s2 += term / double(n + 3);
      term *= std::complex<double>(0.0, x) / double(n + 1);
    }
    J[0] = D * s0;
    J[1] = D * D * s1;
    J[2] = D * D * D * s2;
    return;
  }
  const std::complex<double> e = std::polar(1.0, x), iw(0.0, w);
  J[0] = (e - 1.0) / iw;
  J[1] = (D * e - J[0]) / iw;
  J[2] = (D * D * e - 2.0 * J[1]) / iw;
}

ComIntegrals::ComIntegrals(long N, double mass, double gravity, double omega, double plate_amplitude)
    : N_(N), m_(mass), g_(gravity), omega_(omega), A0_(plate_amplitude), M_(N * mass) {}

void ComIntegrals::reset_state(double t, double sum_z, double P_free, double K_free, int n_locked, double K_x) {
  t_ref_ = t;
  sum_z_ = sum_z;
  P_ = P_free;
  K_ = K_free;
  n_locked_ = n_locked;
  loss_sum_ = loss_moment_ = 0.0;
  Kx_ = K_x;
  kx_sum_ = kx_moment_ = 0.0;
}

void ComIntegrals::set_shift(double z_shift) { shift_ = z_shift; }

double ComIntegrals::locked_Z(double t) const { return n_locked_ * A0_ * std::sin(omega_ * t) / double(N_); }

double ComIntegrals::locked_V(double t) const { return n_locked_ * A0_ * omega_ * std::cos(omega_ * t) / double(N_); }

double ComIntegrals::locked_K(double t) const {
  const double v0 = A0_ * omega_ * std::cos(omega_ * t);
  return n_locked_ * 0.5 * m_ * v0 * v0;
}

void ComIntegrals::advance_to(double t) {
  const double D = t - t_ref_;
  if (!(D > 0.0)) return;
  const double n_free = double(N_ - n_locked_);
  // A stream reads the state at its samples and never the moments: it leaves them out (with a
  // plate they cost a complex exponential or a 24-term series per boundary event).
  if (keep_moments_) {
    // Z = c0 + c1 s + c2 s^2 (+ a sin theta), V = c1 + 2 c2 s (+ a w cos theta).
    const double c0 = sum_z_ / double(N_) - shift_;
    const double c1 = P_ / M_;
    const double c2 = -0.5 * n_free * g_ / double(N_);
    const double D2 = D * D, D3 = D2 * D, D4 = D3 * D, D5 = D4 * D;
    ComMoments& I = moments_;
    I.time += D;
    I.Z += c0 * D + c1 * D2 / 2.0 + c2 * D3 / 3.0;
    I.Z2 += c0 * c0 * D + c0 * c1 * D2 + (c1 * c1 + 2.0 * c0 * c2) * D3 / 3.0 + c1 * c2 * D4 / 2.0 + c2 * c2 * D5 / 5.0;
    I.V2 += c1 * c1 * D + 2.0 * c1 * c2 * D2 + 4.0 * c2 * c2 * D3 / 3.0;
    // K(s) = K - g P s + n_free m g^2 s^2 / 2, minus each loss from its own time on.
    I.K += K_ * D - g_ * P_ * D2 / 2.0 + n_free * m_ * g_ * g_ * D3 / 6.0 - (loss_sum_ * D - loss_moment_);
    I.Kx += Kx_ * D + (kx_sum_ * D - kx_moment_);

    if (omega_ > 0.0) {
      std::complex<double> J[3], J2[3];
      exp_moments(omega_, D, J);
      const std::complex<double> E = std::polar(1.0, omega_ * t_ref_);
      const std::complex<double> dpoly = E * (c1 * J[0] + 2.0 * c2 * J[1]);  // int V e^{i theta}
      I.V_phasor += dpoly;
      if (n_locked_) {
        const std::complex<double> poly = E * (c0 * J[0] + c1 * J[1] + c2 * J[2]);  // int (Z - shift) e^{i theta}
        const double a = n_locked_ * A0_ / double(N_);
        exp_moments(2.0 * omega_, D, J2);
        const std::complex<double> E2 = E * E * J2[0];  // int e^{2 i theta}
        const double sin2 = 0.5 * D - 0.5 * E2.real();  // int sin^2 theta
        const double cos2 = 0.5 * D + 0.5 * E2.real();  // int cos^2 theta
        I.Z += a * (E * J[0]).imag();
        I.Z2 += 2.0 * a * poly.imag() + a * a * sin2;
        I.V2 += 2.0 * a * omega_ * dpoly.real() + a * a * omega_ * omega_ * cos2;
        I.K += n_locked_ * 0.5 * m_ * A0_ * A0_ * omega_ * omega_ * cos2;
        I.V_phasor += 0.5 * a * omega_ * (E2 + D);  // int a omega cos(theta) e^{i theta}
      }
    }
  }

  sum_z_ += D * (P_ / m_ - 0.5 * n_free * g_ * D);
  K_ += -g_ * P_ * D + 0.5 * n_free * m_ * g_ * g_ * D * D - loss_sum_;
  P_ -= n_free * m_ * g_ * D;
  t_ref_ = t;
  loss_sum_ = loss_moment_ = 0.0;
  Kx_ += kx_sum_;
  kx_sum_ = kx_moment_ = 0.0;
}

}  // namespace granular_langevin::core
