#include "granular_langevin/core/thread_usage.hpp"

#if defined(__linux__)
#include <sys/resource.h>
#endif

namespace granular_langevin::core {

ThreadUsage ThreadUsage::operator-(const ThreadUsage& since) const {
  return {cpu_seconds - since.cpu_seconds, involuntary_switches - since.involuntary_switches,
          voluntary_switches - since.voluntary_switches};
}

ThreadUsage this_thread_usage() {
  ThreadUsage u;
#if defined(__linux__) && defined(RUSAGE_THREAD)
  rusage r{};
  if (getrusage(RUSAGE_THREAD, &r) == 0) {
    const auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
    u.cpu_seconds = seconds(r.ru_utime) + seconds(r.ru_stime);
    u.involuntary_switches = r.ru_nivcsw;
    u.voluntary_switches = r.ru_nvcsw;
  }
#endif
  return u;
}

void put_engine_usage(nlohmann::json& j, const ThreadUsage& used, double wall_seconds) {
  const double w = wall_seconds > 0.0 ? wall_seconds : 1.0;
  j["engine_cpu_share"] = used.cpu_seconds / w;
  j["engine_preemptions_per_second"] = double(used.involuntary_switches) / w;
  j["engine_waits_per_second"] = double(used.voluntary_switches) / w;
}

}  // namespace granular_langevin::core
