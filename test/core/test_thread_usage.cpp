// Per-thread usage: a busy thread's CPU time grows with the work and never faster than the wall
// clock; a sleeping thread gets none and counts its sleeps as voluntary switches; another
// thread's work is not charged to this one but to the process; the JSON keys are the rates over the given wall time.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "granular_langevin/core/platform/thread_usage.hpp"

namespace core = granular_langevin::core;

namespace {
double spin_until_cpu(double seconds) {  // busy until this thread used `seconds` of CPU; wall s
  const auto t0 = std::chrono::steady_clock::now();
  const core::ThreadUsage u0 = core::this_thread_usage();
  volatile double x = 0.0;
  while ((core::this_thread_usage() - u0).cpu_seconds < seconds &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20))
    for (int k = 0; k < 100000; ++k) x = x + 1e-9;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

TEST(ThreadUsage, CpuTimeFollowsTheWorkOfThisThreadOnly) {
#if !defined(__linux__)
  GTEST_SKIP() << "no per-thread usage on this platform";
#endif
  const core::ThreadUsage a = core::this_thread_usage();
  const double wall = spin_until_cpu(0.1);
  const core::ThreadUsage busy = core::this_thread_usage() - a;
  EXPECT_GE(busy.cpu_seconds, 0.1);
  EXPECT_LE(busy.cpu_seconds, wall + 0.02);  // clock ticks: rusage is exact to ~1 ms here

  const core::ThreadUsage b = core::this_thread_usage(), process_b = core::process_usage();
  for (int k = 0; k < 20; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::thread other([] { spin_until_cpu(0.1); });
  other.join();
  const core::ThreadUsage idle = core::this_thread_usage() - b;
  EXPECT_LT(idle.cpu_seconds, 0.05);       // the other thread's 0.1 s is not ours
  EXPECT_GE(idle.voluntary_switches, 20);  // each sleep (and the join) blocked
  // ... but it is the process's (the analyzer tells its receive threads apart this way).
  EXPECT_GE((core::process_usage() - process_b).cpu_seconds, 0.1);
}

TEST(ThreadUsage, JsonRatesOverTheWallTime) {
  core::ThreadUsage u;
  u.cpu_seconds = 1.5;
  u.involuntary_switches = 300;
  u.voluntary_switches = 30;
  nlohmann::json j;
  core::put_engine_usage(j, u, 2.0);
  EXPECT_DOUBLE_EQ(j["engine_cpu_share"].get<double>(), 0.75);
  EXPECT_DOUBLE_EQ(j["engine_preemptions_per_second"].get<double>(), 150.0);
  EXPECT_DOUBLE_EQ(j["engine_waits_per_second"].get<double>(), 15.0);
}
