// The steady-state test: block series with known drifts and energy balances, and whole runs,
// a heating transient flagged and a settled run not.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "granular_langevin/core/engine/random.hpp"
#include "granular_langevin/core/measure/run.hpp"
#include "granular_langevin/core/measure/steady_state.hpp"

namespace core = granular_langevin::core;

namespace {
// 32 blocks of mean `level` (1 % noise per block) plus `trend` x level over the whole record.
std::vector<double> series(double level, double trend, std::uint64_t seed) {
  core::Rng rng = core::make_rng(seed, 3);
  std::vector<double> x(32);
  for (std::size_t b = 0; b < x.size(); ++b)
    x[b] = level * (1.0 + trend * (double(b) / 31.0 - 0.5) + 0.01 * core::standard_normal(rng));
  return x;
}
}  // namespace

TEST(SteadyState, NoDriftAndBalancedEnergyIsSteady) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    core::SteadyInput in;
    in.E_K = series(10.0, 0.0, seed), in.Z = series(50.0, 0.0, seed + 100);
    in.input = series(3.0, 0.0, seed + 200), in.dissipation = series(3.0, 0.0, seed + 300);
    in.block_time = 100.0;
    const core::SteadyState s = core::steady_state(in);
    ASSERT_TRUE(s.steady.has_value());
    EXPECT_TRUE(*s.steady) << "seed " << seed << ": " << s.note;
    EXPECT_TRUE(s.note.empty());
    EXPECT_LT(std::abs(s.E_K_drift.value), 4.0 * s.E_K_drift.error);
  }
}

TEST(SteadyState, ADriftOrAnImbalanceIsNamedWithTheWarmupItWouldNeed) {
  core::SteadyInput in;
  in.E_K = series(10.0, 0.2, 1), in.Z = series(50.0, 0.0, 2);  // E_K up 20 % over the record
  in.block_time = 100.0, in.warmup = 500.0;
  core::SteadyState s = core::steady_state(in);
  ASSERT_TRUE(s.steady.has_value());
  EXPECT_FALSE(*s.steady);
  // The halves' means are 1/2 of the record apart: a drift of ~10 %.
  EXPECT_NEAR(s.E_K_drift.value, 0.1, 0.02);
  EXPECT_NE(s.note.find("E_K rose by"), std::string::npos) << s.note;
  // At 10 % per 1600 time units, its own size in ~16000.
  EXPECT_NE(s.note.find("changes by its own size in 1.6"), std::string::npos) << s.note;
  EXPECT_NE(s.note.find("this run's is 500"), std::string::npos) << s.note;

  in.E_K = series(10.0, 0.0, 1);
  in.input = series(3.9, 0.0, 3), in.dissipation = series(1.0, 0.0, 4);
  in.stored_energy = 1000.0;
  s = core::steady_state(in);
  EXPECT_FALSE(*s.steady);
  ASSERT_TRUE(s.imbalance.has_value());
  EXPECT_NEAR(s.imbalance->value, 1.0 - 1.0 / 3.9, 0.01);
  EXPECT_NE(s.note.find("the energy input is 3.9"), std::string::npos) << s.note;
  EXPECT_NE(s.note.find("times the dissipation"), std::string::npos) << s.note;
  // The stored 1000 at a net 2.9 per time unit: its own size in ~345.
  EXPECT_NE(s.note.find("own size in 34"), std::string::npos) << s.note;

  in.E_K.resize(3), in.Z.resize(3), in.input.resize(3), in.dissipation.resize(3);
  EXPECT_FALSE(core::steady_state(in).steady.has_value());  // too few blocks to tell
}

// Block means of a slow fluctuation: an AR(1) of correlation `tau` blocks (level `level`, 5 %
// spread), as E_K of a granular gas over a record of a few c/g.
std::vector<double> slow_series(double level, double tau, std::uint64_t seed) {
  core::Rng rng = core::make_rng(seed, 5);
  const double a = std::exp(-1.0 / tau);
  std::vector<double> x(32);
  double y = core::standard_normal(rng);
  for (double& v : x) {
    y = a * y + std::sqrt(1.0 - a * a) * core::standard_normal(rng);
    v = level * (1.0 + 0.05 * y);
  }
  return x;
}

TEST(SteadyState, FluctuationsSlowerThanTheBlocksAreNotTakenForADrift) {
  // Correlated over 16 of the 32 blocks: without the gas's time the lag-1 ceiling lets a good
  // share pass for drifts; told that c/g spans 16 blocks (two of them in the record: too few),
  // the test does not say "not steady", and says why.
  int flagged_blind = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    core::SteadyInput in;
    in.E_K = slow_series(10.0, 16.0, seed), in.Z = slow_series(50.0, 16.0, seed + 1000);
    in.block_time = 1.0;
    const core::SteadyState blind = core::steady_state(in);
    flagged_blind += blind.steady && !*blind.steady;
    in.gas_time = 16.0;
    const core::SteadyState s = core::steady_state(in);
    EXPECT_FALSE(s.steady.has_value()) << "seed " << seed << ": " << s.note;
    EXPECT_NE(s.note.find("too short to tell"), std::string::npos) << s.note;
    // Spanning 8 c/g, the same kind of record gets a verdict, and it is steady.
    in.block_time = 4.0;
    in.E_K = slow_series(10.0, 4.0, seed), in.Z = slow_series(50.0, 4.0, seed + 1000);
    const core::SteadyState long_one = core::steady_state(in);
    ASSERT_TRUE(long_one.steady.has_value());
    EXPECT_TRUE(*long_one.steady) << "seed " << seed << ": " << long_one.note;
  }
  EXPECT_GE(flagged_blind, 4);  // what the gas's time guards against
}

// The Fig. 3 scene at Gamma = 2560 and r = 0.9999 at its default length heats for far longer
// than its warm-up: flagged, in the summary and in its JSON; the scene as shipped is not.
TEST(SteadyState, AHeatingTransientIsFlaggedAndTheShippedSceneIsNot) {
  const core::RunSummary settled = core::run_scene(core::load_scene_file("config/scenes/vibrated_1d_fig3.yaml"));
  ASSERT_TRUE(settled.steady.steady.has_value());
  EXPECT_TRUE(*settled.steady.steady) << settled.steady.note;
  EXPECT_EQ(core::to_json(settled)["steady"], true);
  const core::RunSummary heating = core::run_scene(
      core::load_scene_yaml("dimension: 1\nN: 100\nrestitution: 0.9999\nduration: 2.0e6\nwarmup: 2.0e4\nseed: 1\n"
                            "boundary: {type: vibrating_plate, Gamma: 2560, omega: 1.0, restitution: 1.0}\n"));
  ASSERT_TRUE(heating.steady.steady.has_value());
  EXPECT_FALSE(*heating.steady.steady);
  EXPECT_NE(core::steady_state_note(heating).find("not a steady state"), std::string::npos);
  EXPECT_EQ(core::to_json(heating)["steady"], false);
}
