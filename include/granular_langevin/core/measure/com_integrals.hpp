// Exact event-based time integrals of the centre of mass (docs/physics.md §3.1).
//
// Pair collisions conserve momentum, so between two *boundary* events Z(t) is one parabola and
// the total kinetic energy K(t) is a parabola minus the step losses of the pair collisions in
// between. The integrals of Z, Z^2, V_z^2 and K are
// therefore closed-form and updated only at boundary events; a pair collision costs two adds.
// So is the lock-in integral of V_z e^{i omega t}.
// A particle riding a vibrating plate (locked) adds a sinusoid, also integrated in closed form.
#pragma once

#include <complex>

namespace granular_langevin::core {

// Running integrals over time; differences of two snapshots give one block's integrals.
struct ComMoments {
  double time = 0.0;  // integrated time [time]
  double Z = 0.0;     // int (Z - shift) dt
  double Z2 = 0.0;    // int (Z - shift)^2 dt
  double V2 = 0.0;    // int V_z^2 dt
  double K = 0.0;     // int K dt, total kinetic energy (all components)
  double Kx = 0.0;    // int K_x dt, its horizontal part (2D; 0 in 1D)
  // int V_z e^{i omega t} dt (plate scenes only): the lock-in by parts, free of the end term
  // [Z e^{i omega t}] whose slow wandering of Z no block or record length averages away.
  std::complex<double> V_phasor{};

  ComMoments& operator-=(const ComMoments& o);
};
ComMoments operator-(ComMoments a, const ComMoments& b);

// Closed-form J_k = int_0^D s^k e^{i w s} ds for k = 0, 1, 2 (Taylor series when |w D| < 1).
void exp_moments(double w, double D, std::complex<double> J[3]);

class ComIntegrals {
 public:
  // omega = 0: no plate, no lock-in (its work is left out, not computed and discarded).
  ComIntegrals(long N, double mass, double gravity, double omega, double plate_amplitude);

  // State at time t from the particle arrays: sum of the heights of the free particles plus the
  // mean height of locked ones (their sinusoid is added separately), total momentum and kinetic
  // energy of the free particles, how many ride the plate, and the horizontal kinetic energy
  // (2D; it changes only in pair collisions, since no wall touches v_x).
  void reset_state(double t, double sum_z, double P_free, double K_free, int n_locked, double K_x = 0.0);

  void advance_to(double t);              // integrate [t_ref, t]
  void add_loss(double loss, double t) {  // a pair collision at t >= t_ref
    loss_sum_ += loss;
    loss_moment_ += loss * (t - t_ref_);
  }
  void add_kx_change(double dKx, double t) {  // a 2D pair collision moved K_x by dKx
    kx_sum_ += dKx;
    kx_moment_ += dKx * (t - t_ref_);
  }
  void add_jump(double dP, double dK) {  // boundary impulse at t_ref
    P_ += dP;
    K_ += dK;
  }
  void shift_time(double dt) { t_ref_ -= dt; }  // the engine rebased its clock by dt
  void set_shift(double z_shift);               // new reference height for the moments
  void clear() { moments_ = ComMoments{}; }
  // false: advance_to() moves the state only and moments() stays zero (for a sample stream).
  void keep_moments(bool on) { keep_moments_ = on; }

  // Inline: the sample stream reads all three at every sample, where a call costs more than
  // the arithmetic. Riding rods add a plate term.
  double Z(double t) const {  // centre-of-mass height [length]
    const double s = t - t_ref_;
    const double z = (sum_z_ + s * (P_ / m_ - 0.5 * double(N_ - n_locked_) * g_ * s)) / double(N_);
    return n_locked_ ? z + locked_Z(t) : z;
  }
  double V(double t) const {  // centre-of-mass vertical velocity [length/time]
    const double v = (P_ / m_ - double(N_ - n_locked_) * g_ * (t - t_ref_)) / double(N_);
    return n_locked_ ? v + locked_V(t) : v;
  }
  double K(double t) const {  // total kinetic energy, O(1) from the state [energy]
    const double s = t - t_ref_;
    const double K = K_ - g_ * P_ * s + 0.5 * double(N_ - n_locked_) * m_ * g_ * g_ * s * s - loss_sum_;
    return n_locked_ ? K + locked_K(t) : K;
  }
  // Its horizontal part (2D) [energy]: constant between pair collisions, so no t dependence.
  double K_x(double /*t*/) const { return Kx_ + kx_sum_; }
  const ComMoments& moments() const { return moments_; }
  double shift() const { return shift_; }

 private:
  double locked_Z(double t) const;  // the riding rods' share of Z, V and K
  double locked_V(double t) const;
  double locked_K(double t) const;

  long N_;
  double m_, g_, omega_, A0_;
  double M_;
  // State at t_ref: sum of z (free, plus locked means), momentum and kinetic energy of free ones.
  double t_ref_ = 0.0, sum_z_ = 0.0, P_ = 0.0, K_ = 0.0;
  int n_locked_ = 0;
  double loss_sum_ = 0.0, loss_moment_ = 0.0;
  double Kx_ = 0.0, kx_sum_ = 0.0, kx_moment_ = 0.0;
  double shift_ = 0.0;
  bool keep_moments_ = true;
  ComMoments moments_;
};

}  // namespace granular_langevin::core
