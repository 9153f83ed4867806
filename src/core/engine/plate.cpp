#include "granular_langevin/core/engine/plate.hpp"

#include <algorithm>
#include <limits>

namespace granular_langevin::core {

namespace {
constexpr double kTwoPi = 2.0 * M_PI;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxIterations = 200;  // bisection halves a bracket to round-off in < 1100 steps;
                                     // Newton-with-bisection needs far fewer: this bounds both.

// The gap and its first two derivatives along one flight (docs/physics.md §5).
struct Gap {
  double h0, v, g, A0, omega, sin0, cos0;

  // sin(phase0 + omega s) by the angle-sum rule: phase0 is reduced, omega s is the flight.
  void trig(double s, double& sn, double& cs) const {
    const double ws = omega * s;
    const double a = std::sin(ws), b = std::cos(ws);
    sn = sin0 * b + cos0 * a;
    cs = cos0 * b - sin0 * a;
  }
  double h(double s) const {
    double sn, cs;
    trig(s, sn, cs);
    return h0 + s * (v - 0.5 * g * s) - A0 * sn;
  }
  // h and h' from one sin/cos pair (the cost of a search is its trigonometry).
  void h_dh(double s, double& value, double& slope) const {
    double sn, cs;
    trig(s, sn, cs);
    value = h0 + s * (v - 0.5 * g * s) - A0 * sn;
    slope = v - g * s - A0 * omega * cs;
  }
  // h' and h'' likewise, for locating an extremum.
  void dh_d2h(double s, double& value, double& slope) const {
    double sn, cs;
    trig(s, sn, cs);
    value = v - g * s - A0 * omega * cs;
    slope = -g + A0 * omega * omega * sn;
  }
};

// Root of f on [lo, hi] with f(lo) > 0 >= f(hi), by Newton steps kept inside the bracket
// (falling back to bisection); f_df(x, f, f') evaluates both. Returns the bracket end on the
// positive side, so that the particle is reported just before contact and then snapped onto it.
template <class FDF>
double bracketed_newton(const FDF& f_df, double lo, double hi, double tol) {
  double x = 0.5 * (lo + hi);
  for (int it = 0; it < kMaxIterations && hi - lo > tol; ++it) {
    double fx, d;
    f_df(x, fx, d);
    if (fx > 0.0)
      lo = x;
    else
      hi = x;
    if (fx == 0.0) return x;
    double next = (d != 0.0) ? x - fx / d : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    x = next;
  }
  return lo;
}

}  // namespace

Plate::Plate(double amplitude, double omega, double gravity, double restitution)
    : A0_(amplitude), omega_(omega), g_(gravity), e_w_(restitution) {
  Gamma_ = A0_ * omega_ * omega_ / g_;
  period_ = kTwoPi / omega_;
  detach_phase_ = Gamma_ > 1.0 ? std::asin(1.0 / Gamma_) : kInf;
  lock_speed_ = 1e-8 * A0_ * omega_;
}

double Plate::band_entry_time(double h0, double v) const {
  if (h0 <= A0_) return 0.0;
  return fall_time(h0 - A0_, v, g_);
}

double Plate::time_to_detach(double phase0) const {
  if (!(Gamma_ > 1.0)) return kInf;
  double d = detach_phase_ - phase0;
  d -= kTwoPi * std::floor(d / kTwoPi);
  if (d <= 0.0) d += kTwoPi;
  return d / omega_;
}

double Plate::time_of_impact(double h0, double v, double phase0) const {
  const Gap gap{h0, v, g_, A0_, omega_, std::sin(phase0), std::cos(phase0)};

  // 1. Band window: a hit needs -A0 <= P(s) <= A0 with P(s) = h0 + v s - g s^2 / 2.
  const double s_hi = fall_time(h0 + A0_, v, g_);  // P = -A0 on the way down: h(s_hi) <= 0
  const double tol = 4e-16 * (s_hi + period_);
  double windows[2][2];
  int n_windows = 0;
  const double apex = h0 + 0.5 * v * v / g_;
  if (apex > A0_) {
    const double root = std::sqrt(v * v + 2.0 * g_ * (h0 - A0_));
    // P falls back to A0 (cancellation-free form for a descending particle).
    const double s_b = v >= 0.0 ? (v + root) / g_ : 2.0 * (h0 - A0_) / (root - v);
    const double s_a = (h0 - A0_ < 0.0) ? 2.0 * (h0 - A0_) / (-(v + root)) : -1.0;  // P rises past A0
    if (s_a > 0.0) windows[n_windows][0] = 0.0, windows[n_windows++][1] = s_a;
    windows[n_windows][0] = std::max(s_b, 0.0), windows[n_windows++][1] = s_hi;
  } else {
    windows[n_windows][0] = 0.0, windows[n_windows++][1] = s_hi;
  }

  const auto h = [&](double s) { return gap.h(s); };
  const auto h_dh = [&](double s, double& f, double& df) { gap.h_dh(s, f, df); };
  const auto root = [&](double p, double q) { return bracketed_newton(h_dh, p, q, tol); };
  // Zero of h' on a piece where h' is monotone and changes sign.
  const auto extremum = [&](double p, double q, double dp) {
    // bracketed_newton wants f(lo) > 0: orient by the sign of h' at p.
    if (dp > 0.0) return bracketed_newton([&](double s, double& f, double& df) { gap.dh_d2h(s, f, df); }, p, q, tol);
    return bracketed_newton(
        [&](double s, double& f, double& df) {
          gap.dh_d2h(s, f, df);
          f = -f, df = -df;
        },
        p, q, tol);
  };

  // 2-3. Split each window at the zeros of h'' (phases asin(1/Gamma) and pi - asin(1/Gamma)),
  // so h' is monotone on each piece; scan the pieces in time order, generating breakpoints on the
  // fly (none is ever dropped), and return the first decreasing stretch that reaches h <= 0.
  const bool has_inflections = Gamma_ > 1.0;
  const double alpha = has_inflections ? std::asin(1.0 / Gamma_) : 0.0;
  for (int w = 0; w < n_windows; ++w) {
    const double w0 = windows[w][0], w1 = windows[w][1];
    if (!(w1 > w0)) continue;
    // Next inflection phase strictly after the phase at w0: candidates alpha and pi - alpha in
    // each 2 pi cycle.
    const double theta0 = phase0 + omega_ * w0;
    double cycle = kTwoPi * std::floor(theta0 / kTwoPi);
    int which = 0;  // 0: cycle + alpha next, 1: cycle + pi - alpha next
    if (has_inflections) {
      if (theta0 >= cycle + alpha) which = 1;
      if (which == 1 && theta0 >= cycle + M_PI - alpha) which = 0, cycle += kTwoPi;
    }
    double p = w0, hp, dp;
    gap.h_dh(p, hp, dp);
    while (p < w1) {
      double q = w1;
      if (has_inflections) {
        const double next_phase = cycle + (which == 0 ? alpha : M_PI - alpha);
        q = std::min(w1, (next_phase - phase0) / omega_);
        if (which == 1) cycle += kTwoPi;
        which ^= 1;
        if (!(q > p)) continue;  // a breakpoint at p itself: take the next one
      }
      double hq, dq;
      gap.h_dh(q, hq, dq);
      if (dp <= 0.0 && dq <= 0.0) {  // h decreasing on [p, q]
        if (hq <= 0.0) return hp > 0.0 ? root(p, q) : p;
      } else if (dp >= 0.0 && dq >= 0.0) {
        // h increasing: no approach here (this also skips the trivial root right after a bounce)
      } else if (dp > 0.0) {  // rises then falls
        if (hq <= 0.0) {
          if (hp > 0.0) return root(p, q);
          const double m = extremum(p, q, dp);
          return h(m) > 0.0 ? root(m, q) : m;
        }
      } else {  // falls then rises: the minimum is inside
        const double m = extremum(p, q, dp);
        if (h(m) <= 0.0) return hp > 0.0 ? root(p, m) : p;
      }
      p = q, hp = hq, dp = dq;
    }
  }
  return s_hi;  // unreachable in exact arithmetic (h(s_hi) <= 0); a safe upper bound otherwise
}

}  // namespace granular_langevin::core
