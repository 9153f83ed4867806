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

// One summary of K replicas of one scene and duration: every estimate X the mean of theirs,
// X_err the error of that mean from theirs (independent replicas: sqrt(sum err^2) / K); events
// and collisions summed; steady only if every replica is (null if any cannot tell); collapsed
// if any did. The replicas' own summaries under "replica_summaries", their seeds under "seeds".
nlohmann::json merge_summaries(const std::vector<nlohmann::json>& replicas);

}  // namespace granular_langevin::core
