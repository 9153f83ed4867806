#include "granular_langevin/core/platform/thread_usage.hpp"

#if defined(__linux__)
#include <sys/resource.h>
#endif

namespace granular_langevin::core {

ThreadUsage ThreadUsage::operator-(const ThreadUsage& since) const {
  return {cpu_seconds - since.cpu_seconds, involuntary_switches - since.involuntary_switches,
          voluntary_switches - since.voluntary_switches};
}

#if defined(__linux__) && defined(RUSAGE_THREAD)
namespace {
ThreadUsage usage_of(int who) {
  ThreadUsage u;
  rusage r{};
  if (getrusage(who, &r) == 0) {
    const auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
    u.cpu_seconds = seconds(r.ru_utime) + seconds(r.ru_stime);
    u.involuntary_switches = r.ru_nivcsw;
    u.voluntary_switches = r.ru_nvcsw;
  }
  return u;
}
}  // namespace

ThreadUsage this_thread_usage() { return usage_of(RUSAGE_THREAD); }
ThreadUsage process_usage() { return usage_of(RUSAGE_SELF); }
#else
ThreadUsage this_thread_usage() { return {}; }
ThreadUsage process_usage() { return {}; }
#endif

void put_engine_usage(nlohmann::json& j, const ThreadUsage& used, double wall_seconds) {
  const double w = wall_seconds > 0.0 ? wall_seconds : 1.0;
  j["engine_cpu_share"] = used.cpu_seconds / w;
  j["engine_preemptions_per_second"] = double(used.involuntary_switches) / w;
  j["engine_waits_per_second"] = double(used.voluntary_switches) / w;
}

}  // namespace granular_langevin::core
