// The ROS-free parts of a live stream: the pacer's arithmetic, the replica set's threads (every
// sample handed over once, in order, the same samples as a bare stream; paced to the time due;
// paused; stopped mid-stream; a failing replica alone ends) and the knobs' mapping onto a scene.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "granular_langevin/core/live/knobs.hpp"
#include "granular_langevin/core/live/pacer.hpp"
#include "granular_langevin/core/live/replica_set.hpp"
#include "granular_langevin/core/measure/replicas.hpp"

namespace core = granular_langevin::core;
using namespace std::chrono_literals;

namespace {

core::Scene plate_1d(double duration = 300) {
  return core::load_scene_yaml("dimension: 1\nN: 50\nrestitution: 0.99\nduration: " + std::to_string(duration) +
                               "\nwarmup: 50\nboundary: {type: vibrating_plate, Gamma: 160, omega: 1}\n");
}

// What a sink was handed, per replica: every sample and the batches' sizes.
struct Received {
  std::mutex mutex;
  std::map<int, std::vector<core::Sample>> samples;
  std::map<int, std::vector<std::uint64_t>> firsts;
  std::size_t largest_batch = 0;
  core::ReplicaSet::Sink sink() {
    return [this](int k, std::vector<core::Sample>& batch, std::uint64_t first) {
      std::lock_guard<std::mutex> lock(mutex);
      auto& all = samples[k];
      EXPECT_EQ(first, all.size()) << "replica " << k << ": a batch out of order or lost";
      firsts[k].push_back(first);
      all.insert(all.end(), batch.begin(), batch.end());
      largest_batch = std::max(largest_batch, batch.size());
      batch.clear();
    };
  }
};

bool wait_until(const std::function<bool()>& done, std::chrono::seconds most = 60s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!done()) {
    if (std::chrono::steady_clock::now() - t0 > most) return false;
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

}  // namespace

TEST(Pacer, DueTimeIsTheOriginPlusTheFactorTimesTheWallTime) {
  core::Pacer p;
  EXPECT_FALSE(p.paced());
  EXPECT_DOUBLE_EQ(p.clock_period(), 1e-2);
  p.set_real_time_factor(250.0);
  const auto t0 = core::Pacer::Clock::now();
  p.start(7.0, t0);
  EXPECT_TRUE(p.paced());
  EXPECT_DOUBLE_EQ(p.clock_period(), 1e-3);
  EXPECT_DOUBLE_EQ(p.due(t0), 7.0);
  EXPECT_DOUBLE_EQ(p.due(t0 + 2s), 7.0 + 500.0);
  p.repace(100.0, t0 + 4s);  // a resume: pacing from here, the achieved rate from the start
  EXPECT_DOUBLE_EQ(p.due(t0 + 5s), 350.0);
  EXPECT_DOUBLE_EQ(p.achieved_rate(107.0, t0 + 4s), 25.0);
}

TEST(Pacer, PausesAreLeftOutOfTheAchievedRate) {
  core::Pacer p;
  const auto t0 = core::Pacer::Clock::now();
  p.start(10.0, t0);
  p.add_pause(1.0);
  EXPECT_DOUBLE_EQ(p.streamed_wall(t0 + 3s), 2.0);
  EXPECT_DOUBLE_EQ(p.achieved_rate(30.0, t0 + 3s), 10.0);
  p.start(0.0, t0 + 3s);  // a new segment: its own origin, no pause yet
  EXPECT_DOUBLE_EQ(p.streamed_wall(t0 + 5s), 2.0);
}

TEST(Pacer, ThePhysicsPaceFollowsTheGasAndAFixedFactorLetsItGo) {
  core::Pacer p;
  p.set_physics_pace(0.25);
  // c = sqrt(2 E_K / m) = 3, c/g = 1.5 [time]: 1.5 time units per 0.25 wall s.
  ASSERT_TRUE(p.follow_gas(4.5, 1.0, 2.0));
  EXPECT_DOUBLE_EQ(p.real_time_factor(), 6.0);
  EXPECT_FALSE(p.follow_gas(0.0, 1.0, 1.0));  // a gas at rest: nothing to pace by
  EXPECT_FALSE(p.paced());
  ASSERT_TRUE(p.follow_gas(1e40, 1.0, 1e-20));
  EXPECT_DOUBLE_EQ(p.real_time_factor(), core::Pacer::kMaxRealTimeFactor);
  p.set_real_time_factor(3.0);
  EXPECT_EQ(p.seconds_per_c_over_g(), 0.0);
  EXPECT_TRUE(p.follow_gas(4.5, 1.0, 2.0));  // a fixed factor does not follow
  EXPECT_DOUBLE_EQ(p.real_time_factor(), 3.0);
}

TEST(ReplicaSet, EverySampleOnceInOrderAndTheSameAsABareStream) {
  const core::Scene scene = plate_1d();
  constexpr int kReplicas = 3;
  Received got;
  core::ReplicaSet::Batching batching;
  batching.samples = 37;
  core::ReplicaSet set(core::ReplicaSet::warm_up(scene, kReplicas, nullptr), batching, got.sink());
  set.pace(0.0, false);
  set.start();
  ASSERT_TRUE(wait_until([&] { return set.all_done(); }));
  set.stop();
  EXPECT_LE(got.largest_batch, batching.samples);
  std::uint64_t total = 0;
  for (int k = 0; k < kReplicas; ++k) {
    core::Scene s = scene;
    s.seed = core::replica_seed(scene.seed, k);
    core::SampleStream bare(s);
    std::vector<core::Sample> expected;
    while (!bare.done()) bare.produce(1000, expected);
    ASSERT_EQ(got.samples[k].size(), expected.size()) << k;
    for (std::size_t i = 0; i < expected.size(); ++i) {
      ASSERT_EQ(got.samples[k][i].t, expected[i].t) << k << " " << i;
      ASSERT_EQ(got.samples[k][i].Z, expected[i].Z) << k << " " << i;
      ASSERT_EQ(got.samples[k][i].E_K, expected[i].E_K) << k << " " << i;
    }
    const core::ReplicaSet::Snapshot snap = set.snapshot(k);
    EXPECT_TRUE(snap.done);
    EXPECT_EQ(snap.samples, expected.size());
    EXPECT_EQ(snap.error, "");
    EXPECT_LT(std::abs(snap.energy_residual), 1e-9);
    total += snap.samples;
  }
  EXPECT_EQ(set.total_samples(), total);
  EXPECT_NE(got.samples[0].front().Z, got.samples[1].front().Z);  // replicas are other trajectories
}

TEST(ReplicaSet, PacedItReachesTheTimeDueAndNoFurther) {
  const core::Scene scene = plate_1d(1e6);
  Received got;
  core::ReplicaSet set(core::ReplicaSet::warm_up(scene, 2, nullptr), core::ReplicaSet::Batching{}, got.sink());
  const double dt = set.stream(0).interval();
  const double due = scene.warmup + 40.5 * dt;  // between samples 40 and 41
  set.pace(due, true);
  set.start();
  ASSERT_TRUE(wait_until([&] { return set.snapshot(0).time == due && set.snapshot(1).time == due; }));
  std::this_thread::sleep_for(20ms);  // nothing more is due: nothing more is made
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(set.snapshot(k).samples, 41u) << k;
    EXPECT_EQ(set.snapshot(k).last.t, due) << k;  // the state at the time due, between samples
  }
  set.pause(true);
  std::this_thread::sleep_for(20ms);  // a loop under way when it was asked ends first
  set.pace(due + 100 * dt, true);
  std::this_thread::sleep_for(30ms);
  EXPECT_EQ(set.snapshot(0).samples, 41u);  // paused: nothing made, whatever is due
  set.pause(false);
  ASSERT_TRUE(wait_until([&] { return set.snapshot(0).samples == 141u; }));
  set.stop();  // the partial batches go to the sink
  EXPECT_EQ(got.samples[0].size(), set.snapshot(0).samples);
  EXPECT_EQ(got.samples[1].size(), set.snapshot(1).samples);
  EXPECT_FALSE(set.all_done());
}

TEST(ReplicaSet, StoppedMidStreamEverySampleMadeIsHandedOver) {
  const core::Scene scene = plate_1d(1e7);
  Received got;
  std::atomic<bool> signal{false};
  core::ReplicaSet set(core::ReplicaSet::warm_up(scene, 2, nullptr), core::ReplicaSet::Batching{}, got.sink(), &signal);
  set.pace(0.0, false);
  set.start();
  ASSERT_TRUE(wait_until([&] { return set.snapshot(0).samples > 5000 && set.snapshot(1).samples > 5000; }));
  signal = true;  // as a Ctrl-C does
  set.stop();
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(got.samples[k].size(), set.stream(k).next_index()) << k;
    EXPECT_FALSE(set.stream(k).done());
  }
  // Restarted, it goes on from where it stopped.
  signal = false;
  const std::uint64_t before = set.stream(0).next_index();
  set.start();
  ASSERT_TRUE(wait_until([&] { return set.snapshot(0).samples > before + 100; }));
  set.stop();
  EXPECT_EQ(got.samples[0].size(), set.stream(0).next_index());
}

TEST(ReplicaSet, AFailingReplicaEndsAloneAndSaysWhy) {
  const core::Scene scene = plate_1d();
  Received got;
  core::ReplicaSet::Sink good = got.sink();
  core::ReplicaSet::Batching batching;
  batching.samples = 37;  // several batches: the second one fails
  core::ReplicaSet set(core::ReplicaSet::warm_up(scene, 2, nullptr), batching,
                       [&](int k, std::vector<core::Sample>& batch, std::uint64_t first) {
                         if (k == 1 && first > 0) throw std::runtime_error("disk on fire");
                         good(k, batch, first);
                       });
  set.start();
  ASSERT_TRUE(wait_until([&] { return set.all_done(); }));
  set.stop();
  EXPECT_EQ(set.snapshot(1).error, "disk on fire");
  EXPECT_EQ(set.snapshot(0).error, "");
  EXPECT_TRUE(set.stream(0).done());
  EXPECT_FALSE(set.stream(1).done());
}

TEST(ReplicaSet, TheLeadsParticlesComeFromItsThread) {
  const core::Scene scene = plate_1d(1e6);
  Received got;
  core::ReplicaSet set(core::ReplicaSet::warm_up(scene, 1, nullptr), core::ReplicaSet::Batching{}, got.sink());
  const auto stopped = set.lead_particles();  // not running: read at once
  ASSERT_TRUE(stopped);
  EXPECT_EQ(stopped->z.size(), std::size_t(scene.N));
  EXPECT_TRUE(stopped->x.empty());  // no x in 1D
  set.pace(scene.warmup + 1000.0, true);
  set.start();
  std::optional<core::ParticleStates> p;
  ASSERT_TRUE(wait_until([&] { return bool(p = set.lead_particles()); }, 10s));
  EXPECT_EQ(p->z.size(), std::size_t(scene.N));
  EXPECT_GE(p->t, scene.warmup);
  set.stop();
}

TEST(PhysicsKnobs, RetunedSceneCarriesTheKnobsAndIsValidated) {
  const core::Scene plate = plate_1d();
  core::PhysicsKnobs k = core::knobs_of(plate);
  EXPECT_EQ(k.restitution, 0.99);
  EXPECT_EQ(k.Gamma, 160.0);
  EXPECT_EQ(k.Lambda, 0.0);                       // a plate has no wall temperature
  EXPECT_FALSE(core::retuned(plate, k, "test"));  // the physics in force: no new scene
  k.Gamma = 40.0, k.omega = 2.0;
  const std::optional<core::Scene> s = core::retuned(plate, k, "test");
  ASSERT_TRUE(s);
  EXPECT_DOUBLE_EQ(s->boundary.amplitude, 40.0 * plate.gravity / 4.0);  // A = Gamma g / w^2
  k.restitution = 1.5;
  try {
    core::retuned(plate, k, "test knobs");
    FAIL() << "restitution 1.5 accepted";
  } catch (const core::SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("restitution"), std::string::npos) << e.what();
  }
  const core::Scene wall = core::load_scene_yaml(
      "dimension: 2\nN: 50\nL_hat: 10\nrestitution: 0.9\nduration: 10\nboundary: {type: thermal_wall, Lambda: 100}\n");
  core::PhysicsKnobs w = core::knobs_of(wall);
  EXPECT_DOUBLE_EQ(w.Lambda, 100.0);
  w.Lambda = 10.0;
  w.Gamma = 5.0;  // not a plate: ignored
  const std::optional<core::Scene> cooler = core::retuned(wall, w, "test");
  ASSERT_TRUE(cooler);
  EXPECT_DOUBLE_EQ(cooler->boundary.temperature, 10.0 * wall.mass * wall.gravity * wall.diameter);
  EXPECT_EQ(cooler->boundary.Gamma, wall.boundary.Gamma);
}
