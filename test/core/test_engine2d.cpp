// 2D engine against exact oracles (docs/physics.md sections 4.2, 4.4), conservation laws, periodic
// images, and the stiff and extreme cases of the 2D engine issue.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "granular_langevin/core/engine/engine2d.hpp"
#include "granular_langevin/core/measure/run.hpp"
#include "granular_langevin/core/measure/sample_stream.hpp"
#include "test_support.hpp"

namespace core = granular_langevin::core;
using core::testing::expect_clean;

namespace {

core::Scene thermal_2d(long N, double L_hat, double Lambda, double r, double duration) {
  core::Scene s;
  s.dimension = 2;
  s.N = N;
  s.width = L_hat;
  s.restitution = r;
  s.duration = duration;
  s.warmup = duration / 20;
  s.boundary.type = core::BoundaryType::ThermalWall;
  s.boundary.temperature = Lambda;  // m = g = d = 1
  s.initial_temperature = Lambda;
  return s;
}

core::Scene floor_2d(long N, double L_hat) {
  core::Scene s;
  s.dimension = 2;
  s.N = N;
  s.width = L_hat;
  s.duration = 1e300;
  s.boundary.type = core::BoundaryType::Floor;
  s.initial_temperature = 10.0;
  return s;
}

}  // namespace

// ---- Elastic disks on a thermal wall: canonical at T0 on the shell P_x = 0 (section 4.2) ----

TEST(ThermalWall2D, ElasticDisksMatchTheExactEquilibrium) {
  const long N = 20;
  const double L = 10.0, T0 = 50.0;
  const core::RunSummary r = core::run_scene(thermal_2d(N, L, T0, 1.0, 4e4));
  ASSERT_FALSE(r.collapsed);
  const double ell = T0;                                      // k T0 / (m g) in units of d
  EXPECT_WITHIN_SIGMAS(r.E_K_z, 0.5 * T0);                    // <v_z^2> = T0
  EXPECT_WITHIN_SIGMAS(r.E_K_x, 0.5 * (1.0 - 1.0 / N) * T0);  // <v_x^2> = (1 - 1/N) T0
  EXPECT_WITHIN_SIGMAS(r.K_CM, 0.5 * T0);
  EXPECT_WITHIN_SIGMAS(r.wall_force, double(N));                           // M g
  EXPECT_WITHIN_SIGMAS(r.Z_var, ell * ell / N);                            // dilute limit
  EXPECT_WITHIN_SIGMAS(r.Z_mean, 0.5 + ell + (N - 1) * M_PI / (4.0 * L));  // first order
  EXPECT_WITHIN_SIGMAS(r.virial_residual, 0.0);
  EXPECT_NEAR(r.energy_input_rate.value, 0.0, 5.0 * r.energy_input_rate.error);
  expect_clean(r, "elastic thermal wall");
}

TEST(ThermalWall2D, ContactDensityIsNmgOverLkT0) {
  // Contact theorem: n(d/2+) = N m g / (L k T0) exactly; the height profile's bin [d/2, d/2 +
  // b) averages n over b = 1/16 d, which at the density scale ell = 50 d is n(d/2+) (1 - b / 2 ell).
  const long N = 20;
  const double L = 10.0, T0 = 50.0, bin = 0.0625;  // d/2 is a bin edge exactly
  core::Scene s = thermal_2d(N, L, T0, 1.0, 2e4);
  s.sample_interval = 0.01;  // 2e6 frames
  core::RunOptions options;
  options.profile_bin = bin;
  const core::RunSummary r = core::run_scene(s, options);
  ASSERT_TRUE(r.profile);
  const std::vector<double> phi = r.profile->density(s), err = r.profile->density_error(s);
  ASSERT_GT(phi.size(), 9u);
  for (int k = 0; k < 8; ++k) EXPECT_EQ(phi[k], 0.0) << "a centre below d/2, bin " << k;
  const double area = M_PI / 4.0;  // packing fraction -> number density
  const double n = phi[8] / area, n_err = err[8] / area;
  const double exact = N / (L * T0) * (1.0 - bin / (2.0 * T0));
  EXPECT_LT(std::abs(n - exact), core::testing::kSigmas * n_err) << n << " +- " << n_err << " vs " << exact;
  EXPECT_LT(n_err, 0.05 * exact);
  expect_clean(r, "contact density");
}

TEST(ThermalWall2D, AdvanceToStopsAtItsTargetInADiluteGas) {
  // Every sample (profile frames, the COM stream, block ends) reads the state at the time it
  // asked for. In a dilute gas the next event after a stale prediction's renewal is often
  // beyond the target: advance_to used to process it anyway, and the frames of the contact
  // density test above then read disks just launched off the wall, 1.5x the exact density.
  core::Engine2D engine(thermal_2d(20, 10.0, 50.0, 1.0, 1.0));
  const double frame = 0.01;
  long overshoots = 0, stale_before = 0;
  for (long f = 1; f <= 200000; ++f) {
    ASSERT_TRUE(engine.advance_to(f * frame));
    overshoots += std::abs(engine.time() - f * frame) > 1e-9 * f * frame;
    if (f == 1000) stale_before = engine.work().stale;
  }
  EXPECT_EQ(overshoots, 0);
  EXPECT_GT(engine.work().stale, stale_before + 1000) << "the scene must renew stale predictions";
}

TEST(ThermalWall2D, ADiluteGasIsNotCutIntoColumnsItCrossesMoreOftenThanItCollides) {
  // Where the gas is dilute, cells grow towards a mean free path, so that crossings do not
  // outnumber collisions. The top row (the highest disks, unbounded above) used to get a
  // column per disk whatever its density: this scene then made 7 crossings per collision.
  core::Engine2D engine(thermal_2d(20, 10.0, 50.0, 1.0, 1.0));
  ASSERT_TRUE(engine.advance_to(2000.0));
  const long long crossings = engine.work().cell_crossings, collisions = engine.collisions();
  EXPECT_GT(collisions, 10000);
  EXPECT_LT(crossings, collisions) << crossings << " crossings";
}

// ---- Steady-state identities for inelastic disks (section 4.4) ------------------------------

TEST(ThermalWall2D, InelasticSteadyStateIdentities) {
  const long N = 50;
  const core::RunSummary r = core::run_scene(thermal_2d(N, 10.0, 50.0, 0.95, 4e3));
  ASSERT_FALSE(r.collapsed);
  EXPECT_WITHIN_SIGMAS(r.wall_force, double(N));  // mean wall force = M g
  // Energy input = dissipation: compare the difference with the errors of both.
  const double diff = r.energy_input_rate.value - r.dissipation_rate.value;
  const double err = std::hypot(r.energy_input_rate.error, r.dissipation_rate.error);
  EXPECT_LT(std::abs(diff), 5.0 * err) << r.energy_input_rate.value << " vs " << r.dissipation_rate.value;
  EXPECT_GT(r.dissipation_rate.value, 0.0);
  EXPECT_WITHIN_SIGMAS(r.virial_residual, 0.0);
  expect_clean(r, "r = 0.95 thermal wall");
}

TEST(Vibrated2D, PlateDrivenGasKeepsItsBooks) {
  core::Scene s;
  s.dimension = 2;
  s.N = 100;
  s.width = 10.0;
  s.restitution = 0.95;
  s.duration = 2000.0 * 2.0 * M_PI;
  s.warmup = 200.0 * 2.0 * M_PI;
  s.boundary.type = core::BoundaryType::VibratingPlate;
  s.boundary.Gamma = 40.0;
  s.boundary.omega = 1.0;
  s.boundary.amplitude = 40.0;
  s.initial_temperature = 4.0 * 40.0 * 40.0;
  const core::RunSummary r = core::run_scene(s);
  ASSERT_FALSE(r.collapsed);
  ASSERT_TRUE(r.plate.has_value());
  EXPECT_WITHIN_SIGMAS(r.wall_force, 100.0);
  const double diff = r.plate->P_b.value - r.dissipation_rate.value;  // plate power = loss
  EXPECT_LT(std::abs(diff), 5.0 * std::hypot(r.plate->P_b.error, r.dissipation_rate.error));
  EXPECT_WITHIN_SIGMAS(r.virial_residual, 0.0);
  expect_clean(r, "vibrated 2D");
}

// ---- Conservation on an elastic static floor -------------------------------------------------

TEST(Floor2D, ElasticDisksConserveEnergyAndPxOver1e7Events) {
  core::Engine2D engine(floor_2d(100, 10.0));
  const double E0 = engine.total_energy(), P0 = engine.momentum_x();
  EXPECT_LT(std::abs(P0), 1e-12);  // initial P_x = 0
  while (engine.collisions() < 10000000) ASSERT_NE(engine.step(), core::EventKind::Stopped);
  EXPECT_LT(std::abs(engine.total_energy() - E0) / E0, 1e-9);
  EXPECT_LT(std::abs(engine.momentum_x() - P0), 1e-9);
  EXPECT_LT(std::abs(engine.energy_residual()), 1e-9);
  EXPECT_GT(engine.min_gap(), -1e-9);
  EXPECT_GT(engine.min_wall_clearance(), -1e-9);
}

// A box 200 d wide: its dense rows hold ~199 columns in several stores each, so disks move
// between stores of one row as well as between rows.
TEST(Floor2D, WideBoxConservesEnergyAndPxAcrossStores) {
  core::Engine2D engine(floor_2d(2000, 200.0));
  const double E0 = engine.total_energy(), P0 = engine.momentum_x();
  while (engine.collisions() < 4000000) ASSERT_NE(engine.step(), core::EventKind::Stopped);
  EXPECT_GT(engine.stores(), engine.rows());
  EXPECT_GT(engine.work().cell_crossings, 1000000);
  EXPECT_LT(std::abs(engine.total_energy() - E0) / E0, 1e-9);
  EXPECT_LT(std::abs(engine.momentum_x() - P0), 1e-9);
  EXPECT_LT(std::abs(engine.energy_residual()), 1e-9);
  EXPECT_GT(engine.min_gap(), -1e-9);
  EXPECT_GT(engine.min_wall_clearance(), -1e-9);
}

// ---- Periodic images: collisions across many widths are not missed ---------------------------

TEST(PeriodicImages, FastDiskHitsTheRightImageInANarrowBox) {
  // L = 1.5 d: B flies sideways at 100 d per time past A (both fall alike, so relative motion is
  // straight). The first contact is with the image the sweep reaches first; with a slow vertical
  // approach it comes after the relative motion has swept hundreds of widths.
  struct Case {
    double dz, vz;  // B's height above A [d] and vertical velocity relative to A
  };
  for (const Case c : {Case{0.75, 0.0}, Case{0.9, 0.0}, Case{0.999, 0.0}, Case{5.0, -1.0}, Case{3.0, -0.37}}) {
    core::Engine2D engine(floor_2d(2, 1.5));
    const double L = 1.5, vx = 100.0, xa = 0.2, xb = 1.0;
    engine.set_particle(0, xa, 500.0, 0.0, 0.0);
    engine.set_particle(1, xb, 500.0 + c.dz, vx, c.vz);
    // Brute force over images k: |(xb + kL - xa, dz) + (vx, vz) s| = 1, first approaching root.
    double expected = std::numeric_limits<double>::infinity();
    for (int k = -2000; k <= 2000; ++k) {
      const double rx = xb + k * L - xa, rz = c.dz;
      const double b = rx * vx + rz * c.vz, vv = vx * vx + c.vz * c.vz;
      const double disc = b * b - vv * (rx * rx + rz * rz - 1.0);
      if (b < 0.0 && disc >= 0.0) expected = std::min(expected, (-b - std::sqrt(disc)) / vv);
    }
    ASSERT_TRUE(std::isfinite(expected));
    const double t0 = engine.time();
    core::EventKind kind;
    do kind = engine.step();
    while (kind == core::EventKind::Cell);
    ASSERT_EQ(kind, core::EventKind::Pair) << "dz = " << c.dz;
    EXPECT_NEAR(engine.time() - t0, expected, 1e-9 * (1.0 + expected)) << "dz = " << c.dz;
    EXPECT_NEAR(engine.momentum_x(), vx, 1e-12);
    EXPECT_GT(engine.min_gap(), -1e-9);
  }
}

TEST(FarFieldContacts, GrazingContactsFromFarAwayAreTimedToRoundOff) {
  // B falls onto A from D above at 4e4 d per time, offset sideways by p (the impact parameter).
  // The contact time is (D - sqrt(d^2 - p^2)) / V; as b^2 - |dv|^2 (|dr|^2 - d^2) its
  // discriminant cancelled two terms ~ (D V)^2 ~ 1e23 and lost grazing contacts (a 2D plate at
  // Gamma = 1e4 left disks overlapping by 0.11 d). Relative motion is straight: both fall alike.
  const double V = 4e4, z0 = 2e5;
  for (const double D : {1e3, 1e5, 1e7}) {
    for (const double p : {0.0, 0.5, 0.89, 0.99, 0.9999}) {
      core::Engine2D engine(floor_2d(2, 10.0));
      engine.set_particle(0, 5.0, z0, 0.0, 0.0);
      engine.set_particle(1, 5.0 + p, z0 + D, 0.0, -V);
      const double t0 = engine.time(), expected = (D - std::sqrt(1.0 - p * p)) / V;
      core::EventKind kind;
      do kind = engine.step();
      while (kind == core::EventKind::Cell);
      ASSERT_EQ(kind, core::EventKind::Pair) << "D = " << D << ", p = " << p;
      // Positions near 1e7 d carry ulps of 2e-9 d: the contact is exact to a few of them.
      EXPECT_GT(engine.min_gap(), -1e-8) << "D = " << D << ", p = " << p;
      EXPECT_NEAR((engine.time() - t0) * V, expected * V, 1e-8) << "D = " << D << ", p = " << p;
      // A was in free fall (v_z = -(t - t0)); the impulse pushes it down (by ~8 d per time even
      // at p = 0.9999).
      EXPECT_LT(engine.vz(0) + (engine.time() - t0), -1.0) << "D = " << D << ", p = " << p;
    }
  }
}

// ---- Stiff and extreme cases: complete cleanly or get flagged, never hang --------------------

struct Extreme2DCase {
  const char* name;
  long N;
  double L_hat, Lambda, r;
};

class Extreme2D : public ::testing::TestWithParam<Extreme2DCase> {};

TEST_P(Extreme2D, CompletesCleanlyOrIsFlagged) {
  const Extreme2DCase c = GetParam();
  core::Scene s = thermal_2d(c.N, c.L_hat, c.Lambda, c.r, 1e300);
  s.warmup = 0.0;
  s.max_events = 3000000;
  core::testing::expect_completes_or_flagged(s, c.name);
}

INSTANTIATE_TEST_SUITE_P(
    Stiff, Extreme2D,
    ::testing::Values(Extreme2DCase{"Lambda10", 200, 10, 10, 0.99}, Extreme2DCase{"Lambda1e5", 200, 10, 1e5, 0.99},
                      Extreme2DCase{"N2", 2, 10, 1000, 0.99}, Extreme2DCase{"N1000", 1000, 10, 1000, 0.99},
                      Extreme2DCase{"N10000", 10000, 100, 1000, 0.99}, Extreme2DCase{"r0_9999", 500, 10, 1000, 0.9999},
                      Extreme2DCase{"r0_9", 500, 10, 1000, 0.9},
                      Extreme2DCase{"lambda14_inversion", 500, 10, 1000, 0.95},
                      Extreme2DCase{"Lhat1_5", 100, 1.5, 1000, 0.99}, Extreme2DCase{"Lhat100", 1000, 100, 1000, 0.99}),
    [](const auto& info) { return std::string(info.param.name); });

// ---- A cluster grinding to a halt inside a larger gas (collapse_detector.hpp) ---------------

// A dense cold bed (100 layers at Lambda = 10, r = 0.9). With seed 1 a row of ten disks spanning
// the box (L = 10 d exactly) freezes at t ~ 6.7 and collides ever faster at relative speeds
// drained to round-off (1e8 events per time unit by t = 6.8), while the rest of the bed keeps
// the event steps finite: the consecutive-tiny-step signature never fired, and the run ground
// on for as long as it was let (60 s: 1.96e8 events, t = 6.86). The onset is chaotic: an engine
// change that moves round-off can move it, or make this seed freeze without a drained row.
core::Scene cold_bed_2d() {
  core::Scene s = thermal_2d(1000, 10, 10, 0.9, 20.0);
  s.warmup = 0.0;
  s.seed = 1;
  s.max_wall_seconds = 60.0;
  return s;
}

TEST(GrindingCollapse, AFrozenRowInAColdBedIsFlaggedEarly) {
  // Early in events, not wall seconds (max_wall_seconds is only the net under a regression).
  const core::RunSummary r = core::run_scene(cold_bed_2d());
  EXPECT_EQ(r.stop_reason, core::StopReason::Collapsed) << "t = " << r.end_time << ", " << r.events << " events";
  EXPECT_GT(r.end_time, 6.0);
  EXPECT_LT(r.end_time, 7.0);
  // Without the grinding detector the same bed ran on to 2e8 events and beyond.
  EXPECT_LT(r.events, 50'000'000LL);
  EXPECT_GT(r.recent_events_per_free_time, core::kJammedRate);
  EXPECT_EQ(core::jammed_note(r), "");  // the collapse note says it
}

TEST(GrindingCollapse, TheTCModelKeepsTheColdBedGoing) {
  core::Scene s = cold_bed_2d();
  s.tc = 1e-4;
  s.duration = 8.0;
  const core::RunSummary r = core::run_scene(s);
  EXPECT_EQ(r.stop_reason, core::StopReason::None);
  EXPECT_DOUBLE_EQ(r.end_time, 8.0);
  expect_clean(r, "cold bed, tc = 1e-4");
  EXPECT_LT(r.recent_events_per_free_time, core::kJammedRate);
  EXPECT_GT(r.recent_events_per_free_time, 0.0);
  EXPECT_EQ(core::jammed_note(r), "");
}

// A bed on a static floor with the TC model (N = 1000, r = 0.9, tc = 1e-4) no longer collapses
// (it did at t = 4.06 without tc) but jams: by 5e6 events (t = 5.3) it makes ~3e3 events per
// disk per d / c, and 1e8 events reach t = 6.6 only. tc = 1e-2 runs t = 60 in 5.5 s.
TEST(GrindingCollapse, AJammedBedIsNamedAsSuch) {
  core::Scene s = floor_2d(1000, 10);
  s.restitution = 0.9;
  s.tc = 1e-4;
  s.seed = 1;
  s.warmup = 0.0;
  s.duration = 50.0;  // max_events ends it first, at t ~ 5.3
  s.max_events = 5000000;
  const core::RunSummary r = core::run_scene(s);
  EXPECT_EQ(r.stop_reason, core::StopReason::MaxEvents);
  EXPECT_GT(r.recent_events_per_free_time, core::kJammedRate);
  EXPECT_NE(core::jammed_note(r).find("a larger tc than 0.0001"), std::string::npos) << core::jammed_note(r);
  expect_clean(r, "jammed bed");
  // The same run streamed (simulate --bag, the simulator node) says the same.
  core::SampleStream stream(s);
  std::vector<core::Sample> samples;
  while (!stream.done()) stream.produce(4096, samples), samples.clear();
  EXPECT_EQ(stream.events(), r.events);  // the same trajectory
  EXPECT_EQ(stream.stop_reason(), core::StopReason::MaxEvents);
  EXPECT_EQ(core::jammed_note(stream), core::jammed_note(r));
}

// A hot gas at r = 0.9 has micro-collapses that let go: by event 2.2e7 (t ~ 264, seed 1) it
// has passed bursts of 3e5 events per disk per d / c with impacts below 1e-10 c, seven rebase
// intervals in a row at most, and it must not be flagged.
TEST(GrindingCollapse, MicroCollapsesThatLetGoAreNotFlagged) {
  core::Scene s = thermal_2d(500, 10, 1000, 0.9, 300.0);  // blocks end before max_events
  s.warmup = 0.0;
  s.seed = 1;
  s.max_events = 22000000;
  const core::RunSummary r = core::run_scene(s);
  EXPECT_EQ(r.stop_reason, core::StopReason::MaxEvents) << "t = " << r.end_time;
  EXPECT_GT(r.end_time, 264.0);
  expect_clean(r, "r = 0.9, Lambda = 1000");
  EXPECT_GT(r.recent_events_per_free_time, 0.0);
  EXPECT_EQ(core::jammed_note(r), "") << "a fluid, " << r.recent_events_per_free_time;
}

TEST(GrindingCollapse, TheDetectorNeedsDrainedImpactsInEnoughGrindingIntervalsInARow) {
  using D = core::CollapseDetector;
  const double c = 2.0;  // thermal speed
  D det;
  det.end_interval(0.0, 0.0, c);
  const auto grind = [&](int intervals, double rate, double impact_speed) {
    for (int k = 0; k < intervals; ++k) {
      det.impact(-impact_speed);
      det.end_interval(rate, 1e-3, c);
    }
  };
  grind(D::kGrindingIntervals - 1, 10 * D::kGrindingRate, 0.1 * D::kDrainedSpeed * c);
  EXPECT_FALSE(det.collapsed());
  grind(1, 0.5 * D::kGrindingRate, 0.1 * D::kDrainedSpeed * c);  // a slower interval: let go
  grind(D::kGrindingIntervals - 1, 10 * D::kGrindingRate, 0.1 * D::kDrainedSpeed * c);
  EXPECT_FALSE(det.collapsed());
  grind(1, 10 * D::kGrindingRate, 10 * D::kDrainedSpeed * c);  // fast, but no drained impact
  grind(D::kGrindingIntervals - 1, 10 * D::kGrindingRate, 0.1 * D::kDrainedSpeed * c);
  EXPECT_FALSE(det.collapsed());  // an elastic jammed bed grinds too, at thermal impact speeds
  grind(1, 10 * D::kGrindingRate, 0.1 * D::kDrainedSpeed * c);
  EXPECT_TRUE(det.collapsed());
}

TEST(GrindingCollapse, TheRecentRateIsWeightedByTimeSoABriefBurstDoesNotDominateIt) {
  core::CollapseDetector det;
  EXPECT_EQ(det.recent_events_per_free_time(), 0.0);
  for (int k = 0; k < 15; ++k) det.end_interval(10.0, 1.0, 1.0);       // a fluid
  det.end_interval(1e6, 1e-6, 1.0);                                    // a micro-collapse
  EXPECT_NEAR(det.recent_events_per_free_time(), 151.0 / 15.0, 1e-5);  // (150 + 1) / 15
  for (int k = 0; k < 16; ++k) det.end_interval(5e4, 1e-2, 1.0);       // jammed since
  EXPECT_DOUBLE_EQ(det.recent_events_per_free_time(), 5e4);
}

core::Scene plate_2d(long N, double Gamma) {
  core::Scene s = core::testing::plate_scene(N, 0.99, Gamma, 1e300);
  s.dimension = 2;
  s.width = 10.0;
  s.warmup = 0.0;
  return s;
}

// A vibrated gas at Gamma = 1e4 and 1e5 flies to 1e9-1e11 d: disks meet from ~1e7 d away at
// ~4e4 d per time. Before the discriminant's cancellation-free form, Gamma = 1e4 ended with
// disks overlapping by 0.49 d, and Gamma = 3e4 was flagged as collapsed from such overlaps.
TEST(Extreme2DPlate, HugeGammaKeepsContactsWithinThePositionResolution) {
  for (const double Gamma : {2560.0, 1e4, 3e4, 1e5}) {
    core::Scene s = plate_2d(100, Gamma);
    s.max_events = 3000000;
    const core::RunSummary r = core::testing::expect_completes_or_flagged(s, "Gamma " + std::to_string(Gamma));
    EXPECT_FALSE(r.collapsed) << Gamma;
  }
}

// 5e5 disks start on a lattice whose rows sit on cell edges: ~1e5 crossings happen at t = 0,
// which the collapse detector (1e5 consecutive tiny steps) used to flag as a collapse.
TEST(Extreme2D, HalfAMillionDisksStartWithoutAFalseCollapse) {
  core::Scene s = thermal_2d(500000, 5000, 1000, 0.99, 1e300);
  s.warmup = 0.0;
  s.max_events = 300000;
  const core::RunSummary r = core::testing::expect_completes_or_flagged(s, "N = 5e5");
  EXPECT_FALSE(r.collapsed);
  EXPECT_GT(r.end_time, 0.0);
}

// Launched above kResolvedHeight d, a run stops at once with its reason, in both dimensions,
// instead of running on with overlaps of order d (2D, Gamma = 1e7) or hanging (Lambda = 1e20).
TEST(ResolutionLimit, LaunchesBeyondTheResolvedHeightStopTheRun) {
  for (const double Gamma : {1e6, 1e7, 1e10}) {
    core::Scene s2 = plate_2d(100, Gamma);
    core::Engine2D e2(s2);
    EXPECT_FALSE(e2.advance_to(10.0)) << Gamma;
    EXPECT_EQ(e2.stop_reason(), core::StopReason::ResolutionLost) << Gamma;
    EXPECT_GT(e2.max_height(), core::kResolvedHeight) << Gamma;
    EXPECT_EQ(core::EventKind::Stopped, e2.step());
  }
  core::Scene t = thermal_2d(50, 10, 5e11, 0.99, 10.0);  // accepted; its initial apexes are not
  core::Engine2D e(t);
  EXPECT_EQ(e.stop_reason(), core::StopReason::ResolutionLost);
  const core::RunSummary r = core::run_scene(t);
  EXPECT_EQ(r.stop_reason, core::StopReason::ResolutionLost);
  EXPECT_EQ(r.blocks_completed, 0);
}

// A stop request (watch) ends advance_to within a few thousand events, however little simulated
// time they span, and leaves nothing changed: called again, the run reaches the same state as
// one never interrupted, bit for bit.
TEST(Engine2D, AnInterruptEndsAdvanceWithinAFewThousandEventsAndTheRunGoesOnExactly) {
  const core::Scene s = thermal_2d(200, 10.0, 1000.0, 0.999, 1e3);
  core::Engine2D calm(s), interrupted(s);
  ASSERT_TRUE(calm.advance_to(50.0));
  std::atomic<bool> stop{true};
  interrupted.watch(&stop);
  EXPECT_FALSE(interrupted.advance_to(50.0));
  EXPECT_EQ(interrupted.stop_reason(), core::StopReason::None);
  EXPECT_LE(interrupted.events(), 4096);
  EXPECT_LT(interrupted.time(), 50.0);
  int calls = 1;
  for (; !interrupted.advance_to(50.0); ++calls) ASSERT_EQ(interrupted.stop_reason(), core::StopReason::None);
  EXPECT_GE(calls, calm.events() / 4096);  // stopped every few thousand events on the way
  EXPECT_EQ(interrupted.events(), calm.events());
  for (long i = 0; i < s.N; ++i) {
    EXPECT_EQ(interrupted.x(i), calm.x(i)) << i;
    EXPECT_EQ(interrupted.z(i), calm.z(i)) << i;
    EXPECT_EQ(interrupted.vz(i), calm.vz(i)) << i;
  }
  stop = false;
  ASSERT_TRUE(interrupted.advance_to(60.0));
}

// The warm-up of a pile near rest (a thermal wall at 1e-6 of the gas's temperature: millions of
// events per time unit) ends at a stop request at once, not after its time unit's events.
TEST(SampleStream, AStopEndsTheWarmUpOfAPileNearRest) {
  core::Scene s = thermal_2d(200, 10.0, 1e-6, 0.999, 1e3);
  s.initial_temperature = 1.0;
  s.warmup = 2e3;
  std::atomic<bool> stop{false};
  std::thread signal([&stop] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    stop = true;
  });
  const auto t0 = std::chrono::steady_clock::now();
  core::SampleStream stream(s, &stop);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  signal.join();
  EXPECT_TRUE(stream.done());
  EXPECT_LT(took, 2.0);  // the node's bound on a stop
}
