// Plate time of impact (docs/physics.md §5): brute force, bouncing-ball orbits, locking rule.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "granular_langevin/core/engine/engine1d.hpp"
#include "granular_langevin/core/engine/plate.hpp"

namespace core = granular_langevin::core;

namespace {

double gap(double h0, double v, double phase0, double s, const core::Plate& p) {
  return h0 + v * s - 0.5 * s * s - p.amplitude() * std::sin(phase0 + p.omega() * s);
}

// Independent brute force: scan a dense grid (geometric near s = 0, then linear steps of tau/4000)
// over the only times a hit is possible (the parabola inside the band |P| <= A0), for the first
// crossing to h <= 0 after the gap was clearly open (h > 1e-13 A0), then bisect it.
double brute_force_impact(double h0, double v, double phase0, const core::Plate& p) {
  const double A0 = p.amplitude();
  const auto h = [&](double s) { return gap(h0, v, phase0, s, p); };
  const auto in_band = [&](double s) { return h0 + v * s - 0.5 * s * s <= A0 * (1 + 1e-12); };
  const double s_hi = core::fall_time(h0 + A0, v, 1.0);
  std::vector<double> grid;
  for (double s = 1e-14; s < p.period() / 4000; s *= 1.5) grid.push_back(s);
  const double ds = p.period() / 4000;
  for (double s = ds; s < s_hi + ds; s += ds) {
    if (in_band(s) || in_band(s - ds) || in_band(s + ds)) grid.push_back(std::min(s, s_hi));
  }
  grid.push_back(s_hi);
  bool open = h(0) > 1e-13 * A0;
  double prev = 0.0;
  for (double s : grid) {
    const double hs = h(s);
    if (open && hs <= 0.0) {
      double lo = prev, hi = s;
      for (int k = 0; k < 200; ++k) {
        const double mid = 0.5 * (lo + hi);
        (h(mid) > 0.0 ? lo : hi) = mid;
      }
      return lo;
    }
    if (hs > 1e-13 * A0) open = true;
    prev = s;
  }
  return s_hi;
}

core::Scene ball_scene(double Gamma, double e_w) {
  core::Scene s;
  s.N = 1;
  s.duration = 1e9;
  s.boundary.type = core::BoundaryType::VibratingPlate;
  s.boundary.Gamma = Gamma;
  s.boundary.omega = 1.0;
  s.boundary.amplitude = Gamma;  // g = omega = 1
  s.boundary.restitution = e_w;
  s.initial_temperature = 1.0;
  return s;
}

// Plate phases of the last `count` impacts after `events` events, from a given start.
std::vector<double> impact_phases(core::Engine1D& engine, int events, int count,
                                  std::vector<double>* takeoff_relative = nullptr) {
  std::vector<double> phases;
  for (int k = 0; k < events; ++k) {
    if (engine.step() != core::EventKind::Wall) continue;
    phases.push_back(engine.plate_phase());
    if (takeoff_relative) takeoff_relative->push_back(engine.v(0) - engine.plate()->velocity(engine.plate_phase()));
  }
  return std::vector<double>(phases.end() - std::min<int>(count, phases.size()), phases.end());
}

}  // namespace

TEST(PlateTimeOfImpact, MatchesBruteForceOnRandomStates) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int mismatches = 0, checked = 0;
  double worst = 0.0;
  for (double Gamma : {1.2, 10.0, 160.0, 2560.0}) {
    const core::Plate plate(Gamma, 1.0, 1.0, 1.0);  // g = omega = 1, A0 = Gamma
    const double A0 = plate.amplitude(), vp = A0 * plate.omega();
    for (int k = 0; k < 90; ++k) {
      const double phase0 = 2 * M_PI * U(rng);
      const double surface = A0 * std::sin(phase0);
      double h0, v;
      switch (k % 3) {
        case 0:  // generic: somewhere above the plate surface, any direction
          h0 = surface + 3 * A0 * U(rng) * U(rng);
          v = (2 * U(rng) - 1) * 2 * vp;
          break;
        case 1:  // just bounced: on the surface, leaving with w in [1e-6, 1] A0 omega
          h0 = surface;
          v = vp * std::cos(phase0) + vp * std::pow(10.0, -6 * U(rng));
          break;
        default:  // high flight, coming down from far above the band
          h0 = surface + 50 * A0 * (1 + U(rng));
          v = (2 * U(rng) - 1) * 5 * vp;
          break;
      }
      const double s = plate.time_of_impact(h0, v, phase0);
      const double s_ref = brute_force_impact(h0, v, phase0, plate);
      const double scale = std::max(s_ref, 1.0 / plate.omega());
      const double err = std::abs(s - s_ref) / scale;
      worst = std::max(worst, err);
      ++checked;
      if (err > 1e-8) {
        ++mismatches;
        ADD_FAILURE() << "Gamma=" << Gamma << " case " << k % 3 << " h0=" << h0 << " v=" << v << " phase0=" << phase0
                      << ": algorithm " << s << " brute force " << s_ref;
      }
      // At the reported time the gap is closed to round-off, and the particle is not receding.
      EXPECT_LE(std::abs(gap(h0, v, phase0, s, plate)), 1e-9 * A0);
    }
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_EQ(checked, 360);
  RecordProperty("worst_relative_disagreement", std::to_string(worst));
}

TEST(PlateTimeOfImpact, CheapBoundsNeverExceedTheImpactTime) {
  const core::Plate plate(160.0, 1.0, 1.0, 1.0);
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int positive = 0;
  for (int k = 0; k < 2000; ++k) {
    const double phase = 2 * M_PI * U(rng);
    const double h0 = 160 * std::sin(phase) + 400 * U(rng) * U(rng) * U(rng);
    const double v = (2 * U(rng) - 1) * 400;
    const double s = plate.time_of_impact(h0, v, phase);
    const double entry = plate.band_entry_time(h0, v);
    const double bound = plate.impact_lower_bound(h0 - 160 * std::sin(phase), v);
    EXPECT_LE(entry, s * (1 + 1e-12));
    EXPECT_LE(bound, s * (1 + 1e-12));
    positive += bound > 0.0;
  }
  EXPECT_GT(positive, 1000);  // the bound is informative, not trivially zero
}

// Period-1 bouncing ball (e = 0.5, Gamma = 1.3): cos(phi) = pi (1 - e) / ((1 + e) Gamma), relative
// takeoff speed e g tau / (1 + e) = 2 pi / 3, perturbations decaying by |lambda| = e per bounce.
TEST(BouncingBall, ConvergesToThePeriodOneOrbit) {
  core::Engine1D engine(ball_scene(1.3, 0.5));
  engine.set_particle(0, 0.5 + 0.3, 3.0);
  std::vector<double> takeoff;
  const auto phases = impact_phases(engine, 400, 5, &takeoff);
  ASSERT_EQ(phases.size(), 5u);
  const double phi_star = std::acos(M_PI * 0.5 / (1.5 * 1.3));
  for (double phi : phases) EXPECT_NEAR(phi, phi_star, 1e-9);
  EXPECT_NEAR(phi_star, 0.634215868926, 1e-11);
  EXPECT_NEAR(takeoff.back(), 2 * M_PI / 3, 1e-9);
}

TEST(BouncingBall, PerturbationsDecayAtTheRateOfTheLinearisation) {
  core::Engine1D engine(ball_scene(1.3, 0.5));
  engine.set_particle(0, 0.5 + 0.3, 3.0);
  std::vector<double> all = impact_phases(engine, 400, 400);
  const double phi_star = std::acos(M_PI * 0.5 / (1.5 * 1.3));
  // |delta phi| shrinks geometrically with |lambda| = sqrt(det J) = e (complex pair).
  std::vector<double> dev;
  for (double phi : all) dev.push_back(std::abs(phi - phi_star));
  int k0 = 0;
  while (k0 < int(dev.size()) && dev[k0] > 1e-3) ++k0;
  int k1 = k0;
  while (k1 < int(dev.size()) && dev[k1] > 1e-9) ++k1;
  ASSERT_GT(k1 - k0, 6);
  const double rate = std::pow(dev[k1 - 1] / dev[k0], 1.0 / (k1 - 1 - k0));
  EXPECT_NEAR(rate, 0.5, 0.06);
}

TEST(BouncingBall, StabilityWindowEdges) {
  // Gamma_1 = pi (1 - e)/(1 + e), Gamma_2 = sqrt(Gamma_1^2 + (2 (1 + e^2)/(1 + e)^2)^2), e = 0.5.
  const double G1 = M_PI * 0.5 / 1.5;
  const double G2 = std::sqrt(G1 * G1 + std::pow(2 * 1.25 / 2.25, 2));
  EXPECT_NEAR(G1, 1.047198, 1e-6);
  EXPECT_NEAR(G2, 1.526824, 1e-6);
  {  // inside, near the upper edge: still period 1
    core::Engine1D engine(ball_scene(1.50, 0.5));
    engine.set_particle(0, 0.8, 3.0);
    const auto ph = impact_phases(engine, 3000, 4);
    for (double phi : ph) EXPECT_NEAR(phi, 0.798012, 2e-6);
  }
  for (auto [Gamma, a, b] : {std::tuple{1.56, 1.077071, 0.538383}, {1.60, 1.194348, 0.403915}}) {
    core::Engine1D engine(ball_scene(Gamma, 0.5));  // beyond Gamma_2: period doubling
    engine.set_particle(0, 0.8, 3.0);
    const auto ph = impact_phases(engine, 6000, 4);
    ASSERT_EQ(ph.size(), 4u);
    const double hi = std::max(ph[2], ph[3]), lo = std::min(ph[2], ph[3]);
    EXPECT_NEAR(hi, a, 2e-6) << "Gamma " << Gamma;
    EXPECT_NEAR(lo, b, 2e-6) << "Gamma " << Gamma;
    EXPECT_NEAR(ph[0], ph[2], 1e-9);
    EXPECT_NEAR(ph[1], ph[3], 1e-9);
  }
}

// Chattering (e = 0.5, Gamma = 1.1): without the locking rule the impacts accumulate and time
// stalls; with it the ball rides the plate and lifts off exactly at omega t = asin(1/Gamma).
TEST(LockingRule, RidesThePlateAndDetachesAtAsinOneOverGamma) {
  core::Engine1D engine(ball_scene(1.1, 0.5));
  engine.set_particle(0, 0.5 + 1.1 + 1e-3, 0.0);  // at rest just above the band
  int detaches = 0;
  for (int k = 0; k < 3000; ++k) {
    const core::EventKind kind = engine.step();
    ASSERT_NE(kind, core::EventKind::Stopped) << core::to_string(engine.stop_reason());
    if (kind == core::EventKind::Detach) {
      ++detaches;
      EXPECT_NEAR(engine.plate_phase(), std::asin(1 / 1.1), 1e-11);
      EXPECT_NEAR(std::asin(1 / 1.1), 1.141096660643, 1e-11);
    }
  }
  EXPECT_GT(detaches, 10);
  EXPECT_GT(engine.time() / engine.plate()->period(), 50.0);  // time kept moving
  EXPECT_LT(std::abs(engine.energy_residual()), 1e-9);
}
