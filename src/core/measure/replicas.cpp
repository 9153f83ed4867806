#include "granular_langevin/core/measure/replicas.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include <sched.h>

namespace granular_langevin::core {

std::uint64_t replica_seed(std::uint64_t seed, int k) {
  constexpr std::uint64_t kModulus = std::uint64_t(kMaxSeed) + 1;  // seeds are 0 .. 2^53
  constexpr std::uint64_t kStride = 2654435761u;                   // odd: distinct for k < 2^53
  return (seed % kModulus + (std::uint64_t(k) * kStride) % kModulus) % kModulus;
}

std::string replica_path(const std::string& path, int k) {
  const bool suffix = path.size() > 4 && path.compare(path.size() - 4, 4, ".bag") == 0;
  return (suffix ? path.substr(0, path.size() - 4) : path) + "_r" + std::to_string(k) + ".bag";
}

int default_replica_threads(int replicas) {
  cpu_set_t set;
  int cores = 1;
  if (sched_getaffinity(0, sizeof set, &set) == 0) cores = std::max(1, CPU_COUNT(&set));
  return std::max(1, std::min(replicas, cores));
}

void for_each_replica(int count, int threads, const std::function<void(int)>& job) {
  std::atomic<int> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  const auto worker = [&] {
    for (int k; (k = next++) < count;) {
      try {
        job(k);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, std::min(threads, count)); ++t) pool.emplace_back(worker);
  worker();  // this thread is one of them
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

nlohmann::json merge_summaries(const std::vector<nlohmann::json>& parts) {
  using nlohmann::json;
  if (parts.size() == 1) return parts.front();
  json j = parts.front();
  const double K = double(parts.size());
  for (const auto& [key, value] : parts.front().items()) {
    if (!value.is_number() || !parts.front().contains(key + "_err")) continue;
    double sum = 0.0, var = 0.0;
    for (const json& p : parts) {
      sum += p.value(key, 0.0);
      const json& e = p[key + "_err"];
      var += e.is_number() ? e.get<double>() * e.get<double>() : std::nan("");
    }
    j[key] = sum / K;
    j[key + "_err"] = std::sqrt(var) / K;
  }
  for (const char* key : {"events", "collisions"}) {
    long long total = 0;
    for (const json& p : parts) total += p.value(key, 0LL);
    j[key] = total;
  }
  // The other numbers each replica measured: the worst of them for the audit and resolution
  // figures, the fleet's for wall time, and the mean for the rest (c, the drive's omega-hat
  // and the like), so that no merged key is replica 0's alone. Constants stay as they are.
  enum class Pool { Min, Max, MaxAbs, Mean };
  const std::map<std::string, Pool> pooled = {{"min_separation", Pool::Min}, {"min_wall_clearance", Pool::Min},
                                              {"max_height", Pool::Max},     {"position_resolution", Pool::Max},
                                              {"wall_seconds", Pool::Max},   {"energy_residual", Pool::MaxAbs},
                                              {"snap_energy", Pool::MaxAbs}};
  for (const auto& [key, value] : parts.front().items()) {
    if (!value.is_number_float() || parts.front().contains(key + "_err") ||
        (key.size() > 4 && key.substr(key.size() - 4) == "_err"))
      continue;
    const bool constant =
        std::all_of(parts.begin(), parts.end(), [&](const json& p) { return p.value(key, json()) == value; });
    if (constant) continue;
    const auto it = pooled.find(key);
    const Pool how = it == pooled.end() ? Pool::Mean : it->second;
    double acc = how == Pool::Mean ? 0.0 : value.get<double>();
    for (const json& p : parts) {
      if (!p.contains(key) || !p[key].is_number()) continue;
      const double x = p[key].get<double>();
      if (how == Pool::Min)
        acc = std::min(acc, x);
      else if (how == Pool::Max)
        acc = std::max(acc, x);
      else if (how == Pool::MaxAbs)
        acc = std::abs(x) > std::abs(acc) ? x : acc;
      else
        acc += x / K;
    }
    j[key] = acc;
  }
  bool collapsed = false, known = true, steady = true;
  json seeds = json::array();
  for (const json& p : parts) {
    collapsed |= p.value("collapsed", false);
    if (!p.contains("steady") || p["steady"].is_null())
      known = false;
    else
      steady &= p["steady"].get<bool>();
    seeds.push_back(p["seed"]);
  }
  j["collapsed"] = collapsed;
  j["steady"] = !steady ? json(false) : known ? json(true) : json(nullptr);
  j["steady_note"] = "";
  for (std::size_t k = 0; k < parts.size(); ++k)
    if (parts[k].contains("steady") && parts[k]["steady"].is_boolean() && !parts[k]["steady"].get<bool>()) {
      j["steady_note"] = "replica " + std::to_string(k) + ": " + parts[k].value("steady_note", std::string());
      break;
    }
  j["replicas"] = parts.size();
  j["seeds"] = seeds;
  j["replica_summaries"] = parts;
  return j;
}

}  // namespace granular_langevin::core
