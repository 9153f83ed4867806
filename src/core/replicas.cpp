#include "granular_langevin/core/replicas.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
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
  bool collapsed = false, known = true, steady = true;
  json seeds = json::array();
  for (const json& p : parts) {
    collapsed |= p.value("collapsed", false);
    if (!p.contains("steady") || p["steady"].is_null()) known = false;
    else steady &= p["steady"].get<bool>();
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
