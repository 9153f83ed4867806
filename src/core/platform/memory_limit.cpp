#include "granular_langevin/core/platform/memory_limit.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

namespace {

// A cgroup limit file holds a byte count, or "max" (v2) / a huge number (v1) for none.
double cgroup_limit(const char* path) {
  std::ifstream in(path);
  std::string text;
  if (!(in >> text) || text == "max") return std::numeric_limits<double>::infinity();
  try {
    return std::stod(text);
  } catch (const std::exception&) {
    return std::numeric_limits<double>::infinity();
  }
}

std::string gigabytes(double bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g GB", bytes / 1e9);
  return text;
}

// This process's own cgroup (v2: the "0::/path" line of /proc/self/cgroup), or "" if unknown.
std::string own_cgroup() {
  std::ifstream in("/proc/self/cgroup");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("0::", 0) == 0) return line.substr(3);
  return "";
}

// Room left under the memory.max of the process's cgroup and of every cgroup above it (each
// limit holds for all that is below it), less what each already holds [bytes].
double cgroup_room() {
  double room = std::numeric_limits<double>::infinity();
  std::string group = own_cgroup();
  if (group.empty()) return room;
  for (;;) {
    const std::string dir = "/sys/fs/cgroup" + (group == "/" ? std::string() : group);
    const double max = cgroup_limit((dir + "/memory.max").c_str());
    if (std::isfinite(max)) {
      std::ifstream current((dir + "/memory.current").c_str());
      double used = 0.0;
      if (!(current >> used)) used = 0.0;
      room = std::min(room, max - used);
    }
    if (group == "/" || group.empty()) break;
    const std::size_t slash = group.find_last_of('/');
    group = slash == 0 || slash == std::string::npos ? "/" : group.substr(0, slash);
  }
  return room;
}

// A "Key:   N kB" line of a /proc file, in bytes (NaN if absent).
double proc_kb(const char* path, const char* key) {
  std::ifstream in(path);
  const std::string prefix = std::string(key) + ":";
  for (std::string line; std::getline(in, line);)
    if (line.rfind(prefix, 0) == 0) {
      try {
        return 1024.0 * std::stod(line.substr(prefix.size()));
      } catch (const std::exception&) {
        break;
      }
    }
  return std::nan("");
}

}  // namespace

double memory_limit_bytes() {
  double limit = std::numeric_limits<double>::infinity();
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages > 0 && page > 0) limit = double(pages) * double(page);
  limit = std::min({limit, cgroup_room(), cgroup_limit("/sys/fs/cgroup/memory.max"),
                    cgroup_limit("/sys/fs/cgroup/memory/memory.limit_in_bytes")});
  rlimit as{};
  if (getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY) {
    // The address space the process holds already (libraries, thread stacks) counts against it.
    const double held = proc_kb("/proc/self/status", "VmSize");
    limit = std::min(limit, double(as.rlim_cur) - (std::isnan(held) ? 0.0 : held));
  }
  return std::max(limit, 0.0);
}

void require_memory(long N, double bytes_each, const char* what, double limit_bytes) {
  const double need = double(N) * bytes_each;
  if (need <= limit_bytes) return;
  std::ostringstream os;
  os << "'N' = " << N << ": " << what << " need about " << gigabytes(need) << " (~" << bytes_each
     << " bytes each), more than the " << gigabytes(limit_bytes)
     << " this process may use (memory, cgroup limit, ulimit -v); allowed range here [1, "
     << static_cast<long long>(std::floor(limit_bytes / bytes_each)) << "]";
  throw SceneError(os.str());
}

}  // namespace granular_langevin::core
