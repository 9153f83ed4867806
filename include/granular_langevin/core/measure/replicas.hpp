// Independent replicas of one scene: their seeds, runs on several threads, and their summaries
// merged. A spectrum or an average over K replicas past their warm-ups is as good as one run K
// times as long, and K engines use K cores.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "granular_langevin/core/measure/run.hpp"
#include "granular_langevin/core/measure/sample_stream.hpp"

namespace granular_langevin::core {

// Replica k of seed s: s itself for k = 0 (one replica is the plain run), then a fixed odd
// stride mod 2^53 + 1, so that replica k is the same trajectory whatever the thread count.
std::uint64_t replica_seed(std::uint64_t seed, int k);
// Where replica k of a run writes the file named `path`: OUT.bag -> OUT_r<k>.bag.
std::string replica_path(const std::string& path, int k);
// The threads a run of K replicas uses by default: K, at most the cores this process may use.
int default_replica_threads(int replicas);

// job(k) for k = 0 .. count - 1 on `threads` threads (each takes the next k); the first
// exception any job throws is rethrown once all have ended.
void for_each_replica(int count, int threads, const std::function<void(int)>& job);

// Replicas of one scene and duration pooled, typed: every estimate the mean of theirs with the
// error of that mean (independent replicas: sqrt(sum err^2) / K); events and collisions summed;
// steady only if every replica is (unknown if any cannot tell), its note the first unsteady
// replica's; collapsed if any did; the worst of the audit and resolution figures, the longest
// wall time, and the mean of every other number that differs between replicas (c, the drive's
// omega-hat), so no merged number is replica 0's alone. The totals the tests check identities
// on (moments, tallies but snap_energy, the profile) stay replica 0's.
RunSummary merge_runs(const std::vector<RunSummary>& runs);
StreamSummary merge_streams(const std::vector<StreamSummary>& streams);
SteadyState merge_steady(const std::vector<SteadyState>& parts);
Estimate pool_estimates(const std::vector<Estimate>& parts);

// The summary K replicas print: the merged one's JSON, with "replicas", their "seeds" and
// their own summaries (`parts`, in replica order) under "replica_summaries"; one replica's is
// its own summary.
nlohmann::json fleet_summary(nlohmann::json merged, const std::vector<nlohmann::json>& parts);

}  // namespace granular_langevin::core
