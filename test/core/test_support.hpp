// Assertions shared by the engine tests.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "granular_langevin/core/measure/run.hpp"

namespace granular_langevin::core::testing {

constexpr double kSigmas = 5.0;

// |estimate - exact| < 5 standard errors, with a real (positive) error bar.
#define EXPECT_WITHIN_SIGMAS(estimate, exact)                                                      \
  do {                                                                                             \
    const ::granular_langevin::core::Estimate e_ = (estimate);                                     \
    EXPECT_LT(std::abs(e_.value - (exact)), ::granular_langevin::core::testing::kSigmas* e_.error) \
        << #estimate << " = " << e_.value << " +- " << e_.error << ", exact " << (exact);          \
    EXPECT_GT(e_.error, 0.0);                                                                      \
  } while (0)

// A vibrating-plate scene in units g = omega = 1 (so A0 = Gamma), started as load_scene_yaml
// starts one (k T = 4 m (A0 omega)^2), with a tenth of its duration as warm-up.
inline Scene plate_scene(long N, double r, double Gamma, double duration) {
  Scene s;
  s.N = N;
  s.restitution = r;
  s.duration = duration;
  s.warmup = duration / 10;
  s.boundary.type = BoundaryType::VibratingPlate;
  s.boundary.Gamma = Gamma;
  s.boundary.omega = 1.0;
  s.boundary.amplitude = Gamma;
  s.initial_temperature = 4.0 * Gamma * Gamma;
  return s;
}

// Invariants every run must keep unless it was flagged as collapsed. Positions carry an absolute
// round-off of a few ulps of the highest height, so overlaps are allowed only at that level.
inline void expect_clean(const RunSummary& r, const std::string& what) {
  if (r.collapsed) return;
  const double resolution = r.position_resolution();
  EXPECT_GE(r.min_separation, 1.0 - 1e-9 - resolution)
      << what << ": 1 - min_separation = " << 1.0 - r.min_separation << ", max height " << r.max_height;
  EXPECT_GE(r.min_wall_clearance, -1e-9 - resolution) << what << ", max height " << r.max_height;
  EXPECT_LT(std::abs(r.energy_residual), 1e-9) << what;
}

// A stiff or extreme case: run the scene (with its max_events) and require that it completed
// all its events cleanly or was flagged as collapsed: a bounded outcome on any machine, whatever
// its speed (the event cap, not the wall clock, ends a run that would stall).
inline RunSummary expect_completes_or_flagged(const Scene& s, const std::string& what) {
  const RunSummary r = run_scene(s);
  ::testing::Test::RecordProperty("outcome", r.collapsed ? "collapsed" : to_string(r.stop_reason));
  ::testing::Test::RecordProperty("events", std::to_string(r.events));
  EXPECT_TRUE(r.stop_reason == StopReason::Collapsed || r.stop_reason == StopReason::MaxEvents)
      << what << ": " << to_string(r.stop_reason);
  if (!r.collapsed) {
    EXPECT_EQ(r.events, s.max_events) << what;
  }
  expect_clean(r, what);
  return r;
}

// f(0) ... f(n - 1) on every core, in index order: the calibrations' replicas are independent
// and each makes its own record, so the suite's longest tests use both CI cores.
template <class F>
auto for_replicas(int n, F f) {
  std::vector<decltype(f(0))> out(static_cast<std::size_t>(n));
  std::atomic<int> next{0};
  const auto work = [&] {
    for (int k; (k = next++) < n;) out[static_cast<std::size_t>(k)] = f(k);
  };
  std::vector<std::thread> threads(std::max(1u, std::thread::hardware_concurrency()) - 1);
  for (std::thread& t : threads) t = std::thread(work);
  work();
  for (std::thread& t : threads) t.join();
  return out;
}

// The mean reported error of independent runs over their scatter (1 when the errors are honest;
// the scatter of R runs is itself uncertain by 1 / sqrt(2 (R - 1))).
inline double error_over_scatter(const std::vector<Estimate>& runs) {
  const double R = double(runs.size());
  double mean = 0.0, mean_err = 0.0, ss = 0.0;
  for (const Estimate& e : runs) mean += e.value / R, mean_err += e.error / R;
  for (const Estimate& e : runs) ss += (e.value - mean) * (e.value - mean);
  return mean_err / std::sqrt(ss / (R - 1.0));
}

// Independent runs' errors are honest: their mean over the runs' scatter within [0.7, 1.5]
// (wide enough for the scatter's own uncertainty at 24 runs and more), recorded as a property.
inline void expect_honest_errors(const std::vector<Estimate>& runs, const std::string& name) {
  const double ratio = error_over_scatter(runs);
  EXPECT_GT(ratio, 0.7) << name;
  EXPECT_LT(ratio, 1.5) << name;
  ::testing::Test::RecordProperty(name + "_error_over_scatter", std::to_string(ratio));
}

}  // namespace granular_langevin::core::testing
