// Height profiles (Fig. 10's packing-fraction profiles): every particle counted once per frame,
// the right normalisation in 1D and 2D, and no change to the trajectory they are taken from.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "granular_langevin/core/measure/run.hpp"

namespace core = granular_langevin::core;

namespace {

core::Scene cluster_2d() {  // dense, inelastic: a cluster floats above a hot layer
  core::Scene s;
  s.dimension = 2;
  s.N = 200;
  s.width = 10.0;
  s.restitution = 0.99;
  s.duration = 300.0;
  s.warmup = 100.0;
  s.boundary.type = core::BoundaryType::ThermalWall;
  s.boundary.temperature = 1000.0;
  s.initial_temperature = 1000.0;
  return s;
}

core::Scene plate_1d() {
  core::Scene s;
  s.N = 50;
  s.restitution = 0.99;
  s.duration = 2000.0;
  s.warmup = 200.0;
  s.boundary.type = core::BoundaryType::VibratingPlate;
  s.boundary.Gamma = 40.0;
  s.boundary.omega = 1.0;
  s.boundary.amplitude = 40.0;
  return s;
}

void expect_profile_of_every_particle(const core::Scene& s) {
  core::RunOptions options;
  options.profile_bin = 0.5;
  const core::RunSummary with = core::run_scene(s, options);
  const core::RunSummary without = core::run_scene(s);
  ASSERT_FALSE(with.collapsed);
  // Frames stop the clock between events only: the same trajectory, bit for bit.
  EXPECT_EQ(with.events, without.events);
  EXPECT_EQ(with.E_K.value, without.E_K.value);
  EXPECT_EQ(with.Z_end, without.Z_end);

  const core::HeightProfile& p = *with.profile;
  const std::vector<long long> c = p.counts();
  EXPECT_GT(p.frames(), 100);
  EXPECT_EQ(std::accumulate(c.begin(), c.end(), 0LL) + p.above() + p.below(), s.N * p.frames());
  EXPECT_EQ(p.above(), 0);
  // The density integrates to N: 2D, phi L dz / (pi d^2/4); 1D, n d dz / d.
  const std::vector<double> rho = p.density(s);
  const double per_particle = s.dimension == 2 ? M_PI / 4.0 / s.width : 1.0;
  const double total = std::accumulate(rho.begin(), rho.end(), 0.0) * p.bin() / per_particle;
  EXPECT_NEAR(total, double(s.N) * (1.0 - double(p.below()) / double(s.N * p.frames())), 1e-9 * s.N);
  // The time average of the heights is <z> per particle = <Z> of the COM.
  double mean = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) mean += (double(i) + 0.5) * p.bin() * double(c[i]);
  mean /= double(s.N * p.frames() - p.below());
  EXPECT_NEAR(mean, with.Z_mean.value, 0.02 * with.Z_mean.value + p.bin());

  EXPECT_EQ(with.final_z.size(), std::size_t(s.N));
  EXPECT_EQ(with.final_x.size(), s.dimension == 2 ? std::size_t(s.N) : 0u);
  for (const double x : with.final_x) {  // periodic: in [0, L), also where x runs free in the engine
    EXPECT_GE(x, 0.0);
    EXPECT_LT(x, s.width);
  }
  const nlohmann::json j = core::to_json(with);
  EXPECT_EQ(j["profile"].contains("packing_fraction"), s.dimension == 2);
  EXPECT_EQ(j["snapshot"].contains("x"), s.dimension == 2);  // no x in 1D
  EXPECT_FALSE(core::to_json(without).contains("profile"));
}

}  // namespace

TEST(HeightProfile, TwoDimensionalClusterCountsEveryDiskOnce) { expect_profile_of_every_particle(cluster_2d()); }

TEST(HeightProfile, OneDimensionalColumnCountsEveryRodOnce) { expect_profile_of_every_particle(plate_1d()); }

TEST(HeightProfile, RefusesANonPositiveBin) {
  EXPECT_THROW(core::HeightProfile(0.0), std::invalid_argument);
  EXPECT_THROW(core::HeightProfile(-1.0), std::invalid_argument);
  EXPECT_THROW(core::HeightProfile(std::nan("")), std::invalid_argument);
}

TEST(HeightProfile, HeightsBeyondTheLastBinAreCountedNotDropped) {
  core::HeightProfile p(1.0, 10);
  p.add_frame({0.5, 9.5, 10.5, 1e300, -1.0});
  EXPECT_EQ(p.above(), 2);
  EXPECT_EQ(p.below(), 1);
  EXPECT_EQ(p.counts().size(), 10u);
}
