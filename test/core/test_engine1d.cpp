// 1D engine against exact oracles (docs/physics.md sections 4.1, 4.3, 4.4), energy conservation,
// inelastic collapse, and the stiff and extreme cases of the engine issue.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <complex>
#include <vector>

#include "granular_langevin/core/engine/engine1d.hpp"
#include "granular_langevin/core/engine/random.hpp"
#include "granular_langevin/core/measure/com_integrals.hpp"
#include "granular_langevin/core/measure/run.hpp"
#include "test_support.hpp"

namespace core = granular_langevin::core;
using core::testing::expect_clean;
using core::testing::kSigmas;
using core::testing::plate_scene;

namespace {

core::Scene thermal_scene(long N, double T0, double duration) {
  core::Scene s;
  s.N = N;
  s.restitution = 1.0;
  s.duration = duration;
  s.warmup = 100.0;
  s.boundary.type = core::BoundaryType::ThermalWall;
  s.boundary.temperature = T0;
  s.initial_temperature = T0;
  return s;
}

}  // namespace

// ---- Exact equilibrium of elastic rods on a thermal wall (section 4.1) ----------------------

TEST(ThermalWall1D, ElasticRodsMatchTheExactEquilibrium) {
  for (double T0 : {1.0, 0.5}) {
    const core::RunSummary r = core::run_scene(thermal_scene(10, T0, 2e5));
    const double ell = T0;  // k T0 / (m g)
    EXPECT_WITHIN_SIGMAS(r.Z_mean, ell + 10 * 0.5);
    EXPECT_WITHIN_SIGMAS(r.Z_var, ell * ell / 10);
    EXPECT_WITHIN_SIGMAS(r.K_CM, T0 / 2);
    EXPECT_WITHIN_SIGMAS(r.E_K, T0 / 2);
    EXPECT_WITHIN_SIGMAS(r.pair_flux, 10 * 9 / 2.0);  // m g N (N - 1) / 2
    EXPECT_WITHIN_SIGMAS(r.wall_force, 10.0);         // N m g
    EXPECT_WITHIN_SIGMAS(r.virial_residual, 0.0);
    EXPECT_FALSE(r.plate.has_value());  // a thermal-wall run computes no plate terms
    expect_clean(r, "thermal T0=" + std::to_string(T0));
  }
}

TEST(ThermalWall1D, ContactDensityMatchesTheLowestOrderStatistic) {
  // Rod 1's gap y = z_1 - d/2 is the minimum of N exponentials of mean l: P(y < delta) =
  // 1 - exp(-N delta / l), whose delta -> 0 limit is the contact density N / l.
  core::Engine1D engine(thermal_scene(10, 1.0, 1e9));
  engine.advance_to(100.0);
  const double delta = 0.05, dt = 0.37;
  const int blocks = 40, per_block = 20000;
  double sum = 0.0, sum2 = 0.0;
  for (int b = 0; b < blocks; ++b) {
    int inside = 0;
    for (int k = 0; k < per_block; ++k) {
      engine.advance_to(engine.time() + dt);
      inside += (engine.z(0) - 0.5 < delta);
    }
    const double p = double(inside) / per_block;
    sum += p, sum2 += p * p;
  }
  const double mean = sum / blocks;
  const double err = std::sqrt((sum2 / blocks - mean * mean) / (blocks - 1));
  const double exact = 1.0 - std::exp(-10 * delta);
  EXPECT_LT(std::abs(mean - exact), kSigmas * err) << mean << " +- " << err << " vs " << exact;
  EXPECT_NEAR(exact / delta, 10.0, 2.5);  // the bin average approaches N / l = 10
}

TEST(ThermalWall1D, FluxSamplingHasTheExactMoments) {
  core::Rng rng = core::make_rng(7, 3);
  const double T = 2.0;
  const int n = 2000000;
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  for (int k = 0; k < n; ++k) {
    const double v = core::thermal_wall_speed(rng, T);
    ASSERT_GT(v, 0.0);
    s1 += v, s2 += v * v, s3 += v * v * v, s4 += v * v * v * v;
  }
  const double m1 = s1 / n, m2 = s2 / n, m3 = s3 / n, m4 = s4 / n;
  EXPECT_LT(std::abs(m1 - std::sqrt(M_PI * T / 2)), kSigmas * std::sqrt((m2 - m1 * m1) / n));
  EXPECT_LT(std::abs(m2 - 2 * T), kSigmas * std::sqrt((m4 - m2 * m2) / n));
  // Time-averaged <v^2> = E[v^3] / (3 E[v]) = T (the |N(0, T)| bug would give 2T/3).
  EXPECT_NEAR(m3 / (3 * m1), T, 0.01 * T);
}

// ---- Identities of section 4.4 on vibrated runs ----------------------------------------------

TEST(Vibrated1D, SteadyStateIdentities) {
  for (auto [N, Gamma] : {std::pair{10L, 40.0}, {100L, 160.0}}) {
    const core::RunSummary r = core::run_scene(plate_scene(N, 0.99, Gamma, N == 10 ? 2e7 : 1e5));
    ASSERT_FALSE(r.collapsed);
    ASSERT_TRUE(r.plate.has_value());
    const std::string what = "N=" + std::to_string(N);
    EXPECT_WITHIN_SIGMAS(r.wall_force, double(N));  // <F_b> = M g
    // Energy input = dissipation, up to the change of total energy over the run.
    const core::Estimate balance{r.energy_input_rate.value - r.dissipation_rate.value,
                                 std::hypot(r.energy_input_rate.error, r.dissipation_rate.error)};
    EXPECT_WITHIN_SIGMAS(balance, 0.0);
    EXPECT_WITHIN_SIGMAS(r.virial_residual, 0.0);
    EXPECT_WITHIN_SIGMAS(r.pair_flux, N * (N - 1) / 2.0);
    // With e_w = 1 the plate work sum J v0 is exactly the energy given to the rods.
    EXPECT_NEAR(r.tallies.wall_work, r.tallies.wall_input, 1e-9 * std::abs(r.tallies.wall_input));
    expect_clean(r, what);

    // P_b from the lock-in quadrature Y plus the boundary term equals the impulse sum (3.2).
    // Y is the lock-in by parts (from V_z), so the boundary term has no Z in it.
    const double M = N, A0 = Gamma, w = 1.0, T = r.sim_time;
    const auto boundary = [&](double /*Z*/, double V, double phase) {
      return M * V * A0 * w * std::cos(phase) + M * A0 * std::sin(phase);
    };
    const double Pb_lockin =
        -0.5 * M * w * w * w * A0 * r.plate->lockin_Y +
        (boundary(r.Z_end, r.V_end, r.phase_end) - boundary(r.Z_start, r.V_start, r.phase_start)) / T;
    EXPECT_NEAR(Pb_lockin, r.plate->P_b.value, 1e-9 * r.plate->P_b.value) << what;
  }
}

// The lock-in's error bars against the scatter of independent runs of the Fig. 3 scene. The
// lock-in of Z itself carries an end term [Z e^{i omega t}] / T from the column's slow
// wandering (Var Z ~ 4e6 d^2 here), and its blocks' end terms telescope: block errors then
// claimed 6-7 times the scatter. By parts, from V_z, both go.
TEST(Vibrated1D, ZetaAndThetaErrorsAreTheScatterOfIndependentRuns) {
  const int replicas = 32;
  const std::vector<core::RunSummary> runs = core::testing::for_replicas(replicas, [](int k) {
    core::Scene s = plate_scene(100, 0.99, 160.0, 2e5);
    s.seed = std::uint64_t(k) + 1;
    return core::run_scene(s);
  });
  std::vector<core::Estimate> zetas, thetas;
  for (const core::RunSummary& r : runs) zetas.push_back(r.plate->zeta), thetas.push_back(r.plate->theta);
  core::testing::expect_honest_errors(zetas, "zeta");
  core::testing::expect_honest_errors(thetas, "theta");
}

TEST(Vibrated1D, ElasticFloorConservesEnergyOver1e8Collisions) {
  core::Scene s;
  s.N = 10;
  s.restitution = 1.0;
  s.duration = 1e300;
  s.boundary.type = core::BoundaryType::Floor;
  s.initial_temperature = 1.0;
  s.max_events = 100000000;
  core::Engine1D engine(s);
  EXPECT_FALSE(engine.advance_to(1e300));
  EXPECT_EQ(engine.stop_reason(), core::StopReason::MaxEvents);
  EXPECT_GE(engine.collisions(), 99000000);
  EXPECT_LT(std::abs(engine.energy_residual()), 1e-9);
  EXPECT_GE(engine.min_gap(), -1e-9);
}

// ---- Exact integrals ------------------------------------------------------------------------

TEST(ComIntegrals, ExpMomentsMatchQuadratureOnBothSidesOfTheSeriesSwitch) {
  for (double w : {0.0, 1e-6, 0.3, 0.999, 1.001, 7.0}) {
    const double D = 1.0;
    std::complex<double> J[3];
    core::exp_moments(w, D, J);
    for (int k = 0; k < 3; ++k) {
      std::complex<double> q = 0;  // composite Simpson, 20001 points
      const int n = 20000;
      for (int j = 0; j <= n; ++j) {
        const double s = D * j / n;
        const double wt = (j == 0 || j == n) ? 1 : (j % 2 ? 4 : 2);
        q += wt * std::pow(s, k) * std::polar(1.0, w * s);
      }
      q *= D / n / 3;
      EXPECT_LT(std::abs(J[k] - q), 1e-12) << "w=" << w << " k=" << k;
    }
  }
}

// Exact integrals against a midpoint-rule sampling of the same trajectory.
void expect_integrals_match_sampling(core::Engine1D& engine, double t0, int n, double dt) {
  engine.advance_to(t0);
  engine.start_averaging();
  const double shift = engine.z_shift();
  double sumZ = 0, sumZ2 = 0, sumV2 = 0, sumK = 0;
  for (int k = 0; k < n; ++k) {
    engine.advance_to(t0 + (k + 0.5) * dt);
    const double Z = engine.Z() - shift, V = engine.V();
    sumZ += Z, sumZ2 += Z * Z, sumV2 += V * V, sumK += engine.kinetic_energy();
  }
  engine.advance_to(t0 + n * dt);
  const core::ComMoments m = engine.moments();
  EXPECT_NEAR(m.time, n * dt, 1e-9 * n * dt);
  EXPECT_NEAR(m.Z / m.time, sumZ / n, 1e-3 * std::sqrt(sumZ2 / n));
  EXPECT_NEAR(m.Z2 / m.time, sumZ2 / n, 2e-3 * sumZ2 / n);
  EXPECT_NEAR(m.V2 / m.time, sumV2 / n, 2e-3 * sumV2 / n);
  EXPECT_NEAR(m.K / m.time, sumK / n, 2e-3 * sumK / n);
}

TEST(ComIntegrals, EventIntegralsEqualFineSamplingOfTheSameRun) {
  core::Engine1D engine(plate_scene(10, 0.99, 40.0, 1e9));
  expect_integrals_match_sampling(engine, 500.0, 400000, 0.05);
}

TEST(ComIntegrals, RodRidingThePlateEntersTheIntegralsExactly) {
  // e_w = 0.5, Gamma = 1.1: the ball chatters, locks and rides the plate much of the time, where
  // Z, V and K carry the plate's sinusoid (the closed-form locked terms of ComIntegrals), and the
  // plate's work during a ride in progress must be in the audit whenever it is read.
  core::Scene s = plate_scene(1, 0.9, 1.1, 1e9);
  s.boundary.restitution = 0.5;
  s.initial_temperature = 1e-3;
  core::Engine1D engine(s);
  int detaches = 0;
  for (int k = 0; k < 20000 && detaches < 5; ++k) detaches += engine.step() == core::EventKind::Detach;
  ASSERT_GE(detaches, 5) << "the scene no longer exercises the locked state";
  expect_integrals_match_sampling(engine, engine.time(), 200000, 0.002);
  EXPECT_LT(std::abs(engine.energy_residual()), 1e-9);
}

// ---- Rods at rest on the plate: the riding stack (section 5, with e_w < 1) --------------------

namespace {
// A plate scene with a lossy plate (e_w = 0.5), where chattering ends in rods riding the plate.
core::Scene lossy_plate_scene(long N, double r, double Gamma, double duration) {
  core::Scene s = plate_scene(N, r, Gamma, duration);
  s.boundary.restitution = 0.5;
  s.max_events = 10000000;  // a regression that stalls time fails instead of hanging
  return s;
}
}  // namespace

TEST(RidingStack, ABallBelowGammaOneComesToRestOnThePlate) {
  // Gamma = 0.5: the plate never lets go. The chattering series must end in the ball riding,
  // not in a contact found again and again at one instant (it used to be flagged "collapsed"
  // after 1e5 events at t = 4.1).
  core::Engine1D engine(lossy_plate_scene(1, 1.0, 0.5, 1e9));
  ASSERT_TRUE(engine.advance_to(1e4)) << core::to_string(engine.stop_reason());
  EXPECT_EQ(engine.riding(), 1);
  EXPECT_LT(engine.events(), 1000);
  EXPECT_LT(std::abs(engine.energy_residual()), 1e-12);
}

TEST(RidingStack, AColumnAtRestRidesThePlateWithItsExactMeans) {
  // Ten rods that come to rest on a plate that never lets go: they ride it as one stack, so
  // Z = A0 sin(omega t) + N d / 2 and each rod's kinetic energy is m (A0 omega cos)^2 / 2.
  const long N = 10;
  const double A0 = 0.5;  // Gamma = 0.5 with g = omega = 1
  const core::RunSummary r = core::run_scene(lossy_plate_scene(N, 0.9, A0, 1e4));
  ASSERT_EQ(r.stop_reason, core::StopReason::None);
  EXPECT_LT(r.events, 100000);
  EXPECT_NEAR(r.Z_mean.value, 0.5 * N, 2e-3);
  EXPECT_NEAR(r.E_K.value, 0.25 * A0 * A0, 1e-4);  // <cos^2> = 1/2
  // The plate carries the whole column and each contact the rods above it.
  EXPECT_WITHIN_SIGMAS(r.wall_force, double(N));
  EXPECT_WITHIN_SIGMAS(r.pair_flux, N * (N - 1) / 2.0);
  EXPECT_WITHIN_SIGMAS(r.virial_residual, 0.0);
  EXPECT_LT(std::abs(r.energy_residual), 1e-12);
}

TEST(RidingStack, StacksThatLiftOffAndLandKeepTheIntegralsAndTheIdentities) {
  // Gamma = 1.5: the column settles into a stack that rides, lifts off at asin(1/Gamma) as one,
  // lands and re-forms every period. Stacks of several rods must ride, the exact integrals must
  // follow them, and the identities of section 4.4 must hold.
  core::Engine1D engine(lossy_plate_scene(10, 0.9, 1.5, 1e9));
  int stack_lift_offs = 0;
  for (long k = 0; k < 2000000 && stack_lift_offs < 5; ++k) {
    const long riding = engine.riding();
    const core::EventKind kind = engine.step();
    ASSERT_NE(kind, core::EventKind::Stopped) << core::to_string(engine.stop_reason());
    if (kind == core::EventKind::Detach && riding >= 5) {
      ++stack_lift_offs;
      EXPECT_NEAR(engine.plate_phase(), std::asin(1 / 1.5), 1e-9);
    }
  }
  ASSERT_EQ(stack_lift_offs, 5) << "the scene no longer makes riding stacks";
  expect_integrals_match_sampling(engine, engine.time(), 20000, 0.01);
  EXPECT_LT(std::abs(engine.energy_residual()), 1e-9);

  const long N = 10;
  const core::RunSummary r = core::run_scene(lossy_plate_scene(N, 0.9, 1.5, 1e3));
  ASSERT_EQ(r.stop_reason, core::StopReason::None);
  EXPECT_WITHIN_SIGMAS(r.wall_force, double(N));
  EXPECT_WITHIN_SIGMAS(r.pair_flux, N * (N - 1) / 2.0);
  EXPECT_WITHIN_SIGMAS(r.virial_residual, 0.0);
  const core::Estimate balance{r.energy_input_rate.value - r.dissipation_rate.value,
                               std::hypot(r.energy_input_rate.error, r.dissipation_rate.error)};
  EXPECT_WITHIN_SIGMAS(balance, 0.0);
  expect_clean(r, "Gamma 1.5, e_w 0.5");
}

TEST(RidingStack, ElasticRodsOnALossyFloorComeToRestAsOneStack) {
  // A static floor with e_w = 0.5 under ten elastic rods: the floor drains the column, which
  // comes to rest on it (before stacks could ride, the first rod at rest was flagged "collapsed"
  // at t = 0.88). At rest the means are exact: Z = N d / 2, E_K = 0, the floor carries M g and
  // the contacts the rods above them.
  const long N = 10;
  core::Scene s;
  s.N = N;
  s.duration = 1e4;
  s.warmup = 1e3;
  s.boundary.type = core::BoundaryType::Floor;
  s.boundary.restitution = 0.5;
  s.initial_temperature = 1.0;
  s.max_events = 10000000;
  const core::RunSummary r = core::run_scene(s);
  ASSERT_EQ(r.stop_reason, core::StopReason::None);
  EXPECT_LT(r.events, 100000);
  EXPECT_NEAR(r.Z_mean.value, 0.5 * N, 1e-12);
  EXPECT_LT(r.E_K.value, 1e-12);
  EXPECT_NEAR(r.wall_force.value, double(N), 1e-12);
  EXPECT_NEAR(r.pair_flux.value, N * (N - 1) / 2.0, 1e-12);
  EXPECT_NEAR(r.virial_residual.value, 0.0, 1e-12);
  EXPECT_LT(std::abs(r.energy_residual), 1e-12);
}

TEST(RidingStack, PaperColumnOnALossyPlateIsNotAFalseCollapse) {
  // Fig. 3's column (N = 100, r = 0.99, Gamma = 160) with e_w = 0.5: rods that land together
  // form stacks. Before stacks could ride, two rods at rest on the plate found their contacts
  // again at one instant, and the run was flagged "collapsed" at t = 1784.
  const core::RunSummary r = core::run_scene(lossy_plate_scene(100, 0.99, 160.0, 1e4));
  EXPECT_EQ(r.stop_reason, core::StopReason::None);
  expect_clean(r, "Fig. 3, e_w 0.5");
}

// ---- Inelastic collapse (section 7) --------------------------------------------------------

TEST(Collapse, StrongInelasticityIsFlaggedEarly) {
  // Early in events, not wall seconds: the count is the same on any machine.
  const core::RunSummary r = core::run_scene(plate_scene(100, 0.8, 160.0, 1e7));
  EXPECT_TRUE(r.collapsed);
  EXPECT_EQ(r.stop_reason, core::StopReason::Collapsed);
  EXPECT_LT(r.end_time, 1e3);  // of the 1e7 asked for
  EXPECT_LT(r.events, 10'000'000LL);
}

TEST(Collapse, NearlyElasticColumnIsNotFlagged) {
  core::Scene s = plate_scene(100, 0.99, 160.0, 1e6);
  const core::RunSummary r = core::run_scene(s);
  EXPECT_FALSE(r.collapsed);
  EXPECT_GT(r.events, 10000000);
  expect_clean(r, "N=100 r=0.99");
}

TEST(Collapse, TCModelKeepsAStronglyInelasticColumnRunning) {
  core::Scene s = plate_scene(100, 0.8, 160.0, 2e4);
  s.tc = 1e-4 * 2 * M_PI;  // t_c = 1e-4 plate periods
  const core::RunSummary r = core::run_scene(s);
  EXPECT_FALSE(r.collapsed);
  expect_clean(r, "TC model");
}

// ---- Stiff and extreme cases: each completes cleanly or is flagged, never hangs ---------------

// Gamma = 1e6 launches rods to ~1e13 d, where a double resolves d to 0.3 only: the run stops
// at once with its reason (it used to report its numbers as if nothing were wrong).
TEST(ResolutionLimit, LaunchBeyondTheResolvedHeightStopsA1DRun) {
  core::Scene s = plate_scene(100, 0.99, 1e6, 1.0);
  s.warmup = 0.0;
  const core::RunSummary r = core::run_scene(s);
  EXPECT_EQ(r.stop_reason, core::StopReason::ResolutionLost);
  EXPECT_GT(r.max_height, core::kResolvedHeight);
  EXPECT_EQ(r.blocks_completed, 0);
}

struct ExtremeCase {
  const char* name;
  long N;
  double r, Gamma, amplitude;
};

class Extreme1D : public ::testing::TestWithParam<ExtremeCase> {};

TEST_P(Extreme1D, CompletesCleanlyOrIsFlagged) {
  const ExtremeCase c = GetParam();
  core::Scene s = plate_scene(c.N, c.r, c.Gamma, 1.0);
  if (c.amplitude > 0) {  // fix A0 and Gamma: omega follows (g = 1)
    s.boundary.amplitude = c.amplitude;
    s.boundary.omega = std::sqrt(c.Gamma / c.amplitude);
    s.initial_temperature = 4.0 * c.Gamma * c.amplitude;
  }
  // Run to 5e6 events (or collapse): far past the transient into the steady state.
  s.duration = 1e12 * s.boundary.period();
  s.warmup = 0.0;
  s.max_events = 5000000;
  core::testing::expect_completes_or_flagged(s, c.name);
}

INSTANTIATE_TEST_SUITE_P(
    Stiff, Extreme1D,
    ::testing::Values(ExtremeCase{"r0_9999", 100, 0.9999, 160, 0}, ExtremeCase{"r0_8", 100, 0.8, 160, 0},
                      ExtremeCase{"Gamma10", 100, 0.99, 10, 0}, ExtremeCase{"Gamma2560", 100, 0.99, 2560, 0},
                      ExtremeCase{"Gamma1e5", 100, 0.99, 1e5, 0}, ExtremeCase{"N1", 1, 0.99, 160, 0},
                      ExtremeCase{"N10", 10, 0.99, 160, 0}, ExtremeCase{"N1000", 1000, 0.99, 160, 0},
                      ExtremeCase{"N10000", 10000, 0.99, 160, 0}, ExtremeCase{"A0_1em6", 100, 0.99, 160, 1e-6},
                      ExtremeCase{"A0_1", 100, 0.99, 160, 1.0}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(Extreme1D, TenRodsForTenMillionPlatePeriods) {
  core::Scene s = plate_scene(10, 0.99, 160.0, 1.0);
  s.duration = 1e7 * s.boundary.period();
  s.warmup = 0.0;
  s.blocks = 10;
  const core::RunSummary r = core::run_scene(s);
  ASSERT_FALSE(r.collapsed);
  EXPECT_NEAR(r.sim_time, s.duration, 1e-6 * s.duration);
  EXPECT_WITHIN_SIGMAS(r.wall_force, 10.0);
  expect_clean(r, "1e7 periods");
}
