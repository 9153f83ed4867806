#include "granular_langevin/core/measure/replicas.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <type_traits>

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

Estimate pool_estimates(const std::vector<Estimate>& parts) {
  double sum = 0.0, var = 0.0;
  for (const Estimate& e : parts) sum += e.value, var += e.error * e.error;
  const double K = double(parts.size());
  return {sum / K, std::sqrt(var) / K};
}

namespace {
// Each replica's `member` of `parts`, by a projection.
template <class T, class F>
auto each(const std::vector<T>& parts, F get) {
  std::vector<std::decay_t<decltype(get(parts.front()))>> out;
  for (const T& p : parts) out.push_back(get(p));
  return out;
}

double mean(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v;
  return s / double(x.size());
}

double max_abs(const std::vector<double>& x) {
  return *std::max_element(x.begin(), x.end(), [](double a, double b) { return std::abs(a) < std::abs(b); });
}

template <class R, std::size_t N>
void pool_keys(R& out, const std::vector<R>& parts, const EstimateKey<R> (&keys)[N]) {
  for (const EstimateKey<R>& k : keys)
    out.*k.member = pool_estimates(each(parts, [&](const R& p) { return p.*k.member; }));
}

template <class R, std::size_t N>
void pool_keys(R& out, const std::vector<R>& parts, const ValueKey<R> (&keys)[N]) {
  for (const ValueKey<R>& k : keys) out.*k.member = mean(each(parts, [&](const R& p) { return p.*k.member; }));
}

std::optional<Estimate> pool_optional(const std::vector<std::optional<Estimate>>& parts) {
  std::vector<Estimate> have;
  for (const auto& p : parts)
    if (p) have.push_back(*p);
  if (have.size() != parts.size()) return std::nullopt;  // a replica without it: none merged
  return pool_estimates(have);
}

StopReason first_stop(const std::vector<StopReason>& reasons) {
  for (StopReason r : reasons)
    if (r != StopReason::None) return r;
  return StopReason::None;
}
}  // namespace

SteadyState merge_steady(const std::vector<SteadyState>& parts) {
  SteadyState m;
  bool known = true, steady = true;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (!parts[k].steady) {
      known = false;
    } else if (!*parts[k].steady) {
      if (steady) m.note = "replica " + std::to_string(k) + ": " + parts[k].note;
      steady = false;
    }
  }
  m.steady = !steady ? std::optional<bool>(false) : known ? std::optional<bool>(true) : std::nullopt;
  m.E_K_drift = pool_estimates(each(parts, [](const SteadyState& s) { return s.E_K_drift; }));
  m.Z_drift = pool_estimates(each(parts, [](const SteadyState& s) { return s.Z_drift; }));
  m.Z_var_drift = pool_optional(each(parts, [](const SteadyState& s) { return s.Z_var_drift; }));
  m.V2_drift = pool_optional(each(parts, [](const SteadyState& s) { return s.V2_drift; }));
  m.imbalance = pool_optional(each(parts, [](const SteadyState& s) { return s.imbalance; }));
  return m;
}

RunSummary merge_runs(const std::vector<RunSummary>& runs) {
  if (runs.size() == 1) return runs.front();
  RunSummary m = runs.front();
  pool_keys(m, runs, kRunEstimates);
  m.events = m.collisions = 0;
  for (const RunSummary& r : runs) m.events += r.events, m.collisions += r.collisions;
  m.collapsed = false;
  for (const RunSummary& r : runs) m.collapsed = m.collapsed || r.collapsed;
  m.stop_reason = first_stop(each(runs, [](const RunSummary& r) { return r.stop_reason; }));
  m.steady = merge_steady(each(runs, [](const RunSummary& r) { return r.steady; }));
  pool_keys(m, runs, kRunValues);
  m.recent_events_per_free_time = mean(each(runs, [](const RunSummary& r) { return r.recent_events_per_free_time; }));
  m.wall_seconds = 0.0;
  m.engine_usage = {};
  for (const RunSummary& r : runs) {  // the mean engine thread's usage over the longest wall time
    m.wall_seconds = std::max(m.wall_seconds, r.wall_seconds);
    m.engine_usage.cpu_seconds += r.engine_usage.cpu_seconds;
    m.engine_usage.involuntary_switches += r.engine_usage.involuntary_switches;
    m.engine_usage.voluntary_switches += r.engine_usage.voluntary_switches;
  }
  const long long K = static_cast<long long>(runs.size());
  m.engine_usage.cpu_seconds /= double(K);
  m.engine_usage.involuntary_switches /= K, m.engine_usage.voluntary_switches /= K;
  m.energy_residual = max_abs(each(runs, [](const RunSummary& r) { return r.energy_residual; }));
  m.tallies.snap_energy = max_abs(each(runs, [](const RunSummary& r) { return r.tallies.snap_energy; }));
  for (const RunSummary& r : runs) {
    m.blocks_completed = std::min(m.blocks_completed, r.blocks_completed);  // what every replica averaged
    m.end_time = std::max(m.end_time, r.end_time);
    m.min_separation = std::min(m.min_separation, r.min_separation);
    m.min_wall_clearance = std::min(m.min_wall_clearance, r.min_wall_clearance);
    m.max_height = std::max(m.max_height, r.max_height);
  }
  if (m.plate) {
    std::vector<PlateSummary> plates;
    for (const RunSummary& r : runs) plates.push_back(r.plate.value());  // one scene: every replica has it
    pool_keys(*m.plate, plates, kRunPlateEstimates);
    pool_keys(*m.plate, plates, kRunPlateValues);
    m.plate->lockin_X = mean(each(plates, [](const PlateSummary& p) { return p.lockin_X; }));
    m.plate->lockin_Y = mean(each(plates, [](const PlateSummary& p) { return p.lockin_Y; }));
  }
  return m;
}

StreamSummary merge_streams(const std::vector<StreamSummary>& streams) {
  if (streams.size() == 1) return streams.front();
  StreamSummary m = streams.front();
  m.events = m.collisions = 0;
  m.collapsed = false;
  for (const StreamSummary& s : streams) {
    m.events += s.events, m.collisions += s.collisions;
    m.collapsed = m.collapsed || s.collapsed;
    m.wall_seconds = std::max(m.wall_seconds, s.wall_seconds);
    m.samples = std::min(m.samples, s.samples);  // the samples every replica has
  }
  m.sim_time = mean(each(streams, [](const StreamSummary& s) { return s.sim_time; }));
  m.events_per_free_time = mean(each(streams, [](const StreamSummary& s) { return s.events_per_free_time; }));
  m.stop_reason = first_stop(each(streams, [](const StreamSummary& s) { return s.stop_reason; }));
  m.energy_residual = max_abs(each(streams, [](const StreamSummary& s) { return s.energy_residual; }));
  m.steady = merge_steady(each(streams, [](const StreamSummary& s) { return s.steady; }));
  return m;
}

nlohmann::json fleet_summary(nlohmann::json merged, const std::vector<nlohmann::json>& parts) {
  if (parts.size() == 1) return parts.front();
  nlohmann::json seeds = nlohmann::json::array();
  for (const nlohmann::json& p : parts) seeds.push_back(p["seed"]);
  merged["replicas"] = parts.size();
  merged["seeds"] = seeds;
  merged["replica_summaries"] = parts;
  return merged;
}

}  // namespace granular_langevin::core
