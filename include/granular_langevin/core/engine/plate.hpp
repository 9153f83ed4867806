// Sinusoidally vibrating plate z0(t) = A0 sin(omega t) and the guaranteed first-root time of
// impact of a particle in free flight above it (docs/physics.md §5).
//
// Hand-written because it is the product: no library root finder guarantees the *first* root of
// a parabola minus a sinusoid, and a missed root lets a particle fall through the plate.
#pragma once

#include <algorithm>
#include <cmath>

namespace granular_langevin::core {

// Time until a particle at height h0 >= 0 above a fixed wall, moving with v, falls onto it.
inline double fall_time(double h0, double v, double g) {
  if (h0 < 0.0) h0 = 0.0;
  const double root = std::sqrt(v * v + 2.0 * g * h0);
  // Two algebraically equal forms, each free of cancellation on its side of v = 0.
  return v >= 0.0 ? (v + root) / g : 2.0 * h0 / (root - v);
}

class Plate {
 public:
  Plate(double amplitude, double omega, double gravity, double restitution);

  double amplitude() const { return A0_; }               // A0 [length]
  double omega() const { return omega_; }                // [rad / time]
  double Gamma() const { return Gamma_; }                // A0 omega^2 / g
  double restitution() const { return e_w_; }            // e_w
  double period() const { return period_; }              // 2 pi / omega [time]
  double detach_phase() const { return detach_phase_; }  // asin(1/Gamma) [rad]
  // w_lock = 1e-8 A0 omega [length/time], the least lock speed (Engine1D raises it above the
  // round-off of the gaps it times)
  double lock_speed() const { return lock_speed_; }

  double height(double phase) const { return A0_ * std::sin(phase); }             // z0
  double velocity(double phase) const { return A0_ * omega_ * std::cos(phase); }  // v0

  // First s >= 0 at which the gap h(s) = h0 + v s - g s^2/2 - A0 sin(phase0 + omega s) closes
  // with the particle approaching the plate. h0 is the particle's bottom height above the plate's
  // mean position [length], v its velocity [length/time], phase0 = omega t mod 2 pi. Always
  // finite: a falling particle reaches the band's floor -A0.
  double time_of_impact(double h0, double v, double phase0) const;

  // Time until the particle's bottom descends to the band's top +A0 (0 if it is inside the band):
  // no impact can happen earlier, so an engine may defer the exact search until then.
  double band_entry_time(double h0, double v) const;

  // Lower bound on the impact time from the actual gap [length] >= 0: the plate moves at most at
  // A0 omega, so the gap closes no earlier than the parabola gap + (v - A0 omega) s - g s^2 / 2.
  double impact_lower_bound(double gap, double v) const { return fall_time(gap, v - A0_ * omega_, g_); }

  // The next boundary event of a free particle (bottom h0 above the plate's mean position,
  // velocity v, plate phase phase0): a cheap lower bound on the impact time while one is
  // positive (exact = false: plan again then), else the exact time of impact. In a dense
  // column another particle usually strikes first, and the exact search is never needed.
  struct ImpactPlan {
    double time;  // from now [time]
    bool exact;
  };
  ImpactPlan plan_impact(double h0, double v, double phase0) const {
    const double bound = std::max(band_entry_time(h0, v), impact_lower_bound(h0 - height(phase0), v));
    if (bound > 0.0) return {bound, false};
    return {time_of_impact(h0, v, phase0), true};
  }

  // Post-impact velocity v' = (1 + e_w) v0 - e_w v.
  double bounce(double v, double plate_velocity) const { return (1.0 + e_w_) * plate_velocity - e_w_ * v; }

  // Smallest s > 0 with omega (t + s) = detach_phase mod 2 pi, given phase0 = omega t mod 2 pi:
  // the upward crossing of sin = 1/Gamma where a particle resting on the plate lifts off.
  // Infinite when Gamma <= 1 (the plate never accelerates downward faster than g).
  double time_to_detach(double phase0) const;

 private:
  double A0_, omega_, g_, e_w_;
  double Gamma_, period_, detach_phase_, lock_speed_;
};

}  // namespace granular_langevin::core
