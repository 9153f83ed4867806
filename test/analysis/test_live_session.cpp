// The live session the analyzer node is glue over: when an analysis is due (samples, wall-time
// cadence, the duty budget, idle data, news of the end), restarts (a reset stream, new physics),
// replicas' common record, and the same numbers as analyze_record on the same samples.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "granular_langevin/analysis/langevin.hpp"
#include "granular_langevin/analysis/live_session.hpp"

namespace an = granular_langevin::analysis;
namespace core = granular_langevin::core;
using namespace std::chrono_literals;

namespace {

core::Scene unit_thermal_scene(double temperature = 0.5) {  // E_K = 0.5 per sample below: c = g = 1
  return core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 1\nduration: 1e6\nboundary: {type: thermal_wall, "
      "temperature: " +
      std::to_string(temperature) + "}\n");
}

constexpr double kDt = 0.05;  // [time]

// Samples first .. first + n - 1 of one Ornstein-Uhlenbeck COM, batched as a simulator would.
void feed(an::SampleRecord& r, const an::SyntheticRecord& com, std::uint64_t first, std::size_t n,
          std::size_t batch = 512) {
  for (std::size_t j = 0; j < n; j += batch) {
    const std::size_t m = std::min(batch, n - j);
    const auto part = [&](const std::vector<double>& x) {
      const auto a = x.begin() + std::ptrdiff_t((first + j) % x.size());
      return std::vector<double>(a, a + std::ptrdiff_t(m));
    };
    r.append_com(first + j, double(first + j) * kDt, kDt, part(com.Z), part(com.V), std::vector<double>(m, 0.5));
  }
}

an::LiveSession::Schedule schedule() {
  an::LiveSession::Schedule s;
  s.update_every = 1000;
  s.update_seconds = 1e6;  // no cadence: only samples, the budget and idleness decide
  s.idle_seconds = 5.0;
  s.max_duty = 0.25;
  return s;
}

const an::SyntheticRecord& com() {
  static const an::SyntheticRecord r = an::simulate_langevin({2.0, 1.5, 4.0}, kDt, 1 << 17, 7);
  return r;
}

}  // namespace

TEST(LiveSession, AnAnalysisIsDueBySamplesWithinTheDutyBudgetAndWhenTheDataStop) {
  an::LiveSession s(1, an::AnalysisOptions{}, schedule());
  const auto t0 = an::LiveSession::Clock::now();
  EXPECT_FALSE(s.due(t0, 0.0));  // no scene yet
  s.take_scene(0, unit_thermal_scene());
  EXPECT_FALSE(s.due(t0, 0.0));  // no sample yet
  feed(s.record(0), com(), 0, 100);
  EXPECT_TRUE(s.due(t0, 0.0));  // the first samples: at once (no analysis has run)
  s.analysed(t0, t0 + 1s);      // took 1 wall s: none for 3 s more at duty 0.25
  EXPECT_TRUE(s.analysed_all());
  EXPECT_FALSE(s.due(t0 + 10s, 0.0));  // nothing new
  feed(s.record(0), com(), 100, 2000);
  EXPECT_FALSE(s.due(t0 + 2s, 0.0));  // enough samples, but within the budget's pause
  EXPECT_TRUE(s.due(t0 + 4100ms, 0.0));
  s.analysed(t0 + 5s, t0 + 5s);
  feed(s.record(0), com(), 2100, 10);  // fewer than update_every ...
  EXPECT_FALSE(s.due(t0 + 6s, 1.0));
  EXPECT_TRUE(s.due(t0 + 6s, 6.0));  // ... but the data stopped: whatever is there
  s.analysed(t0 + 6s, t0 + 6s);
  s.end_news();  // a /stream_end with no sample after it
  EXPECT_TRUE(s.due(t0 + 7s, 6.0));
  s.analysed(t0 + 7s, t0 + 7s);
  EXPECT_FALSE(s.due(t0 + 8s, 6.0));
}

TEST(LiveSession, TheWallClockCadenceAnalysesASlowStream) {
  an::LiveSession::Schedule sched = schedule();
  sched.update_seconds = 2.0;
  an::LiveSession s(1, an::AnalysisOptions{}, sched);
  s.take_scene(0, unit_thermal_scene());
  const auto t0 = an::LiveSession::Clock::now();
  feed(s.record(0), com(), 0, 10);
  s.analysed(t0, t0);
  feed(s.record(0), com(), 10, 5);  // a trickle: far from update_every
  EXPECT_FALSE(s.due(t0 + 1s, 0.0));
  EXPECT_TRUE(s.due(t0 + 2s, 0.0));  // fewer than 64 samples, but the cadence asks
}

TEST(LiveSession, AResetStreamAndNewPhysicsRestartTheRecord) {
  an::LiveSession s(1, an::AnalysisOptions{}, schedule());
  EXPECT_FALSE(s.take_scene(0, unit_thermal_scene()));
  EXPECT_EQ(s.segments(), 1u);
  feed(s.record(0), com(), 0, 3000);
  const auto t0 = an::LiveSession::Clock::now();
  s.analysed(t0, t0);
  EXPECT_FALSE(s.restarted());
  feed(s.record(0), com(), 0, 500);  // a reset: indices from 0 again
  EXPECT_TRUE(s.restarted());
  EXPECT_FALSE(s.restarted());  // said once
  EXPECT_EQ(s.segments(), 2u);
  EXPECT_EQ(s.size(), 500u);
  EXPECT_FALSE(s.take_scene(0, unit_thermal_scene()));  // the same scene again (latched, re-sent)
  EXPECT_EQ(s.size(), 500u);
  EXPECT_TRUE(s.take_scene(0, unit_thermal_scene(0.8)));  // new physics: a new record
  EXPECT_EQ(s.segments(), 3u);
  EXPECT_EQ(s.size(), 0u);
  EXPECT_EQ(s.record(0).scene().boundary.temperature, 0.8);
}

TEST(LiveSession, ReplicasShareOneRecordLengthAndItsAnalysisIsAnalyzeRecords) {
  an::AnalysisOptions o;
  o.segment_length = 4096;
  an::LiveSession one(1, o, schedule());
  one.take_scene(0, unit_thermal_scene());
  feed(one.record(0), com(), 0, 40000, 999);
  an::SampleRecord bare;
  bare.set_scene(unit_thermal_scene());
  bare.configure(o);
  feed(bare, com(), 0, 40000, 4096);
  const an::RecordAnalysis a = one.analyze(), b = an::analyze_record(bare, o);
  ASSERT_FALSE(a.fits.empty());
  ASSERT_TRUE(a.fits[0].free.ok) << a.message;
  EXPECT_EQ(a.fits[0].mu_hat.value, b.fits[0].mu_hat.value);  // any batching: bit for bit
  EXPECT_EQ(a.fits[0].omega_hat.error, b.fits[0].omega_hat.error);

  an::LiveSession two(2, o, schedule());
  two.take_scene(0, unit_thermal_scene());
  EXPECT_FALSE(two.have_scenes());
  core::Scene other = unit_thermal_scene();
  other.seed += 1;
  two.take_scene(1, other);
  EXPECT_TRUE(two.have_scenes());
  feed(two.record(0), com(), 0, 30000);
  feed(two.record(1), com(), 5000, 20000);  // another trajectory of the same process
  EXPECT_EQ(two.size(), 20000u);
  const an::RecordAnalysis merged = two.analyze();
  EXPECT_EQ(merged.replicas, 2);
  EXPECT_EQ(merged.samples, 30000u + 20000u);  // summed over the replicas
  ASSERT_FALSE(merged.fits.empty());
  EXPECT_TRUE(merged.fits[0].free.ok) << merged.message;
}
