// The sample stream: exact sample times, contiguous indices, batching-invariant and
// deterministic output, O(1) kinetic energy equal to the particle sum, channels per scene.
#include <gtest/gtest.h>

#include <cmath>

#include "granular_langevin/core/engine/engine1d.hpp"
#include "granular_langevin/core/engine/engine2d.hpp"
#include "granular_langevin/core/measure/sample_stream.hpp"

namespace core = granular_langevin::core;

namespace {

core::Scene plate_1d() {
  return core::load_scene_yaml(
      "dimension: 1\nN: 100\nrestitution: 0.99\nduration: 300\nwarmup: 100\n"
      "boundary: {type: vibrating_plate, Gamma: 160, omega: 1}\n");
}

core::Scene thermal_2d() {
  return core::load_scene_yaml(
      "dimension: 2\nN: 100\nL_hat: 10\nrestitution: 0.99\nduration: 200\nwarmup: 20\n"
      "boundary: {type: thermal_wall, Lambda: 100}\n");
}

}  // namespace

TEST(SampleStream, IndicesAreContiguousAndTimesExact) {
  const core::Scene scene = plate_1d();
  core::SampleStream stream(scene);
  EXPECT_DOUBLE_EQ(stream.interval(), 2.0 * M_PI / 8.0);
  std::vector<core::Sample> all;
  while (!stream.done()) ASSERT_GT(stream.produce(37, all), 0u);
  ASSERT_EQ(all.size(), stream.last_index() + 1);
  EXPECT_EQ(stream.last_index(), static_cast<std::uint64_t>(300.0 / stream.interval()));
  for (std::size_t k = 0; k < all.size(); ++k) ASSERT_EQ(all[k].t, scene.warmup + double(k) * stream.interval()) << k;
  EXPECT_EQ(stream.produce(10, all), 0u);  // nothing after the end
}

TEST(SampleStream, SameSceneSameSamplesWhateverTheBatching) {
  for (const core::Scene& scene : {plate_1d(), thermal_2d()}) {
    core::SampleStream a(scene), b(scene);
    std::vector<core::Sample> sa, sb;
    while (!a.done()) a.produce(1000, sa);
    while (!b.done()) b.produce(7, sb);
    ASSERT_EQ(sa.size(), sb.size());
    for (std::size_t k = 0; k < sa.size(); ++k) {
      ASSERT_EQ(sa[k].Z, sb[k].Z) << k;
      ASSERT_EQ(sa[k].V_z, sb[k].V_z) << k;
      ASSERT_EQ(sa[k].E_K, sb[k].E_K) << k;
      ASSERT_EQ(sa[k].E_K_x, sb[k].E_K_x) << k;
      ASSERT_EQ(sa[k].plate_work, sb[k].plate_work) << k;
    }
  }
}

TEST(SampleStream, ChannelsFollowTheScene) {
  core::SampleStream p(plate_1d()), t(thermal_2d());
  EXPECT_TRUE(p.channels().plate);
  EXPECT_FALSE(p.channels().horizontal);
  EXPECT_FALSE(t.channels().plate);
  EXPECT_TRUE(t.channels().horizontal);
  const core::ParticleStates s1 = p.particles(), s2 = t.particles();
  EXPECT_TRUE(s1.x.empty() && s1.v_x.empty());
  ASSERT_EQ(s2.x.size(), 100u);
  for (const double x : s2.x) EXPECT_TRUE(x >= 0.0 && x < 10.0) << x;
}

TEST(SampleStream, PlateWorkGrowsAtThePlatePower) {
  core::SampleStream stream(plate_1d());
  std::vector<core::Sample> s;
  while (!stream.done()) stream.produce(1000, s);
  EXPECT_EQ(s.front().plate_work, 0.0);
  EXPECT_GT(s.back().plate_work, 0.0);  // a driven inelastic column takes energy in
}

// The O(1) kinetic energy of the integrals equals the sum over the particles at any instant.
TEST(ComIntegrals, KineticEnergyFromTheStateEqualsTheParticleSum) {
  core::Engine1D e1(plate_1d());
  core::Engine2D e2(thermal_2d());
  for (int k = 1; k <= 200; ++k) {
    ASSERT_TRUE(e1.advance_to(0.37 * k));
    ASSERT_TRUE(e2.advance_to(0.37 * k));
    EXPECT_NEAR(e1.K(), e1.kinetic_energy(), 1e-10 * e1.kinetic_energy()) << k;
    EXPECT_NEAR(e2.K(), e2.kinetic_energy(), 1e-10 * e2.kinetic_energy()) << k;
    double kx = 0.0;
    for (long i = 0; i < e2.N(); ++i) kx += 0.5 * e2.vx(i) * e2.vx(i);
    EXPECT_NEAR(e2.K_x(), kx, 1e-10 * e2.kinetic_energy()) << k;
  }
  // A rod riding the plate (Gamma = 1.1, e_w = 0.5 locks within a few bounces).
  core::Engine1D rider(
      core::load_scene_yaml("dimension: 1\nN: 1\nrestitution: 1\nduration: 100\ninitial_temperature: 0.01\n"
                            "boundary: {type: vibrating_plate, Gamma: 1.1, omega: 1, restitution: 0.5}\n"));
  int locked = 0;
  for (int k = 1; k <= 400; ++k) {
    ASSERT_TRUE(rider.advance_to(0.05 * k));
    locked += rider.locked();
    EXPECT_NEAR(rider.K(), rider.kinetic_energy(), 1e-12 + 1e-10 * rider.kinetic_energy()) << k;
  }
  EXPECT_GT(locked, 0);
}

// A stream turns the engine's time integrals off: the state it samples is the same to the bit,
// and the moments stay zero (nothing is computed and thrown away).
TEST(ComIntegrals, MomentsOffLeaveTheSampledStateBitForBit) {
  const auto same_state = [](auto& with, auto& without) {
    without.keep_moments(false);
    with.start_averaging();
    without.start_averaging();
    for (int k = 1; k <= 300; ++k) {
      ASSERT_TRUE(with.advance_to(0.29 * k));
      ASSERT_TRUE(without.advance_to(0.29 * k));
      ASSERT_EQ(with.events(), without.events()) << k;
      ASSERT_EQ(with.Z(), without.Z()) << k;
      ASSERT_EQ(with.V(), without.V()) << k;
      ASSERT_EQ(with.K(), without.K()) << k;
      ASSERT_EQ(with.K_x(), without.K_x()) << k;
    }
    EXPECT_GT(with.moments().time, 0.0);
    EXPECT_EQ(without.moments().time, 0.0);
    EXPECT_EQ(without.moments().Z2, 0.0);
  };
  core::Engine1D a1(plate_1d()), b1(plate_1d());
  same_state(a1, b1);
  core::Engine2D a2(thermal_2d()), b2(thermal_2d());
  same_state(a2, b2);
  const core::Scene rider = core::load_scene_yaml(  // rides the plate now and then (locked terms)
      "dimension: 1\nN: 1\nrestitution: 1\nduration: 100\ninitial_temperature: 0.01\n"
      "boundary: {type: vibrating_plate, Gamma: 1.1, omega: 1, restitution: 0.5}\n");
  core::Engine1D a3(rider), b3(rider);
  same_state(a3, b3);
}
