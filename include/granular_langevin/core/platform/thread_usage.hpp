// CPU time and context switches of the calling thread (Linux getrusage(RUSAGE_THREAD)). The
// streaming benchmark reads the engine thread's share of its wall time from it: an engine that
// waited for its CPU (preempted by the node's or a subscriber's threads) is told apart from one
// that ran slower while on it (docs/performance.md).
#pragma once

#include <nlohmann/json.hpp>

namespace granular_langevin::core {

struct ThreadUsage {
  double cpu_seconds = 0.0;            // user + system [s]
  long long involuntary_switches = 0;  // preempted by another thread
  long long voluntary_switches = 0;    // blocked: a full pipe, a lock, a sleep
  ThreadUsage operator-(const ThreadUsage& since) const;
};

ThreadUsage this_thread_usage();  // all zeros where the platform has no per-thread usage
ThreadUsage process_usage();      // every thread of the process together (same)

// Adds engine_cpu_share (cpu / wall), engine_preemptions_per_second and
// engine_waits_per_second for `used` over `wall_seconds` [s] of the engine's thread.
void put_engine_usage(nlohmann::json& j, const ThreadUsage& used, double wall_seconds);

}  // namespace granular_langevin::core
