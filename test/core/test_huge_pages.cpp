// The huge-page hint: a large reserved buffer advised and then written is backed by huge pages
// where the kernel offers them on request (THP "madvise" or "always"), and the hint tolerates
// buffers too small or unaligned for one huge page. Skipped where THP is off.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "granular_langevin/core/platform/huge_pages.hpp"

namespace core = granular_langevin::core;

namespace {
std::string thp_mode() {
  std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  std::getline(f, line);
  return line;
}

// AnonHugePages [kB] of the mapping of /proc/self/smaps that contains address p.
long anon_huge_kb(const void* p) {
  std::ifstream f("/proc/self/smaps");
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  std::string line;
  bool inside = false;
  while (std::getline(f, line)) {
    std::uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = lo <= a && a < hi;
      continue;
    }
    if (inside && line.rfind("AnonHugePages:", 0) == 0) return std::stol(line.substr(14));
  }
  return -1;
}
}  // namespace

TEST(HugePages, ToleratesSmallAndNullBuffers) {
  core::advise_huge_pages(nullptr, 1 << 30);
  std::vector<double> small(10, 1.0);
  core::advise_huge_pages(small);
  core::advise_huge_pages(small.data() + 1, 3 * sizeof(double));
  for (double v : small) EXPECT_EQ(v, 1.0);
}

TEST(HugePages, AdvisedBufferIsBackedByHugePages) {
  const std::string mode = thp_mode();
  if (mode.find("[never]") != std::string::npos || mode.empty())
    GTEST_SKIP() << "transparent huge pages are off here: " << mode;
  std::vector<double> v;
  v.reserve(std::size_t(16) << 20 >> 3);  // 16 MB, fresh from the kernel
  core::advise_huge_pages(v);
  v.resize(v.capacity(), 2.5);  // touched only now
  EXPECT_GE(anon_huge_kb(v.data() + v.size() / 2), 2048) << mode;
  for (std::size_t k = 0; k < v.size(); k += 4096) ASSERT_EQ(v[k], 2.5);
}
