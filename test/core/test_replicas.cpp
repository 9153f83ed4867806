// Replicas pooled typed (core::merge_runs, merge_streams): each key of the declared schema the
// mean with the error of a mean, the audit's worst, the counts summed; and real runs of one
// scene merged against their own summaries.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "granular_langevin/core/measure/replicas.hpp"
#include "granular_langevin/core/scene.hpp"

namespace gc = granular_langevin::core;

namespace {
gc::RunSummary made(double E_K, double err, double c, double min_sep, bool steady) {
  gc::RunSummary r;
  r.scene.dimension = 2;
  r.E_K = {E_K, err};
  r.Z_mean = {2.0 * E_K, 2.0 * err};
  r.c = c;
  r.min_separation = min_sep;
  r.energy_residual = E_K > 1.5 ? -3e-12 : 1e-12;
  r.events = 100, r.collisions = 60, r.blocks_completed = E_K > 1.5 ? 30 : 32;
  r.steady.steady = steady;
  r.steady.note = steady ? "" : "E_K drifts";
  gc::PlateSummary p;
  p.zeta = {E_K / 10.0, err};
  p.drive_omega_hat = c * 3.0;
  r.plate = p;
  return r;
}
}  // namespace

TEST(MergeRuns, EveryDeclaredKeyIsPooledNotReplicaZeros) {
  const std::vector<gc::RunSummary> parts = {made(1.0, 0.03, 1.4, 0.99, true), made(2.0, 0.04, 2.0, 0.97, false)};
  const gc::RunSummary m = gc::merge_runs(parts);
  EXPECT_DOUBLE_EQ(m.E_K.value, 1.5);
  EXPECT_DOUBLE_EQ(m.E_K.error, 0.05 / 2.0);  // sqrt(0.03^2 + 0.04^2) / 2
  EXPECT_DOUBLE_EQ(m.Z_mean.value, 3.0);
  EXPECT_DOUBLE_EQ(m.plate->zeta.value, 0.15);
  EXPECT_DOUBLE_EQ(m.plate->drive_omega_hat, 5.1);
  EXPECT_DOUBLE_EQ(m.c, 1.7);
  EXPECT_DOUBLE_EQ(m.min_separation, 0.97);
  EXPECT_DOUBLE_EQ(m.energy_residual, -3e-12);
  EXPECT_EQ(m.events, 200);
  EXPECT_EQ(m.collisions, 120);
  EXPECT_EQ(m.blocks_completed, 30);
  ASSERT_TRUE(m.steady.steady.has_value());
  EXPECT_FALSE(*m.steady.steady);
  EXPECT_EQ(m.steady.note, "replica 1: E_K drifts");
  const nlohmann::json j = gc::fleet_summary(gc::to_json(m), {gc::to_json(parts[0]), gc::to_json(parts[1])});
  EXPECT_EQ(j["replicas"], 2);
  EXPECT_DOUBLE_EQ(j["E_K"].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(j["replica_summaries"][1]["E_K"].get<double>(), 2.0);
  EXPECT_EQ(gc::fleet_summary(gc::to_json(parts[0]), {gc::to_json(parts[0])}), gc::to_json(parts[0]));
}

TEST(MergeRuns, UnknownSteadinessOfOneReplicaMakesTheFleetsUnknown) {
  gc::SteadyState a, b;
  a.steady = true;
  EXPECT_FALSE(gc::merge_steady({a, b}).steady.has_value());
  b.steady = true;
  EXPECT_TRUE(*gc::merge_steady({a, b}).steady);
}

TEST(MergeRuns, RealReplicasOfOneSceneMergeToTheirMeans) {
  gc::Scene s = gc::load_scene_yaml(
      "dimension: 1\nN: 10\nrestitution: 0.95\nduration: 2000\nwarmup: 100\nblocks: 8\n"
      "boundary: {type: vibrating_plate, Gamma: 10, omega: 3}\n");
  std::vector<gc::RunSummary> runs;
  for (int k = 0; k < 3; ++k) {
    s.seed = gc::replica_seed(7, k);
    runs.push_back(gc::run_scene(s));
  }
  const gc::RunSummary m = gc::merge_runs(runs);
  double zeta = 0.0, var = 0.0, c = 0.0;
  long long events = 0;
  for (const auto& r : runs) {
    zeta += r.plate->zeta.value / 3.0, var += r.plate->zeta.error * r.plate->zeta.error, c += r.c / 3.0;
    events += r.events;
  }
  EXPECT_NEAR(m.plate->zeta.value, zeta, 1e-14 * std::abs(zeta));
  EXPECT_NEAR(m.plate->zeta.error, std::sqrt(var) / 3.0, 1e-14);
  EXPECT_NEAR(m.c, c, 1e-14 * c);
  EXPECT_EQ(m.events, events);
  EXPECT_NE(runs[0].c, runs[1].c);
}
