// A hint to back a large buffer that is not yet touched with 2 MB pages (Linux transparent huge
// pages in "madvise" mode), because 4 kB page faults on virtual machines are slow enough to
// dominate a pass over a long record (docs/performance.md).
// Only a hint: nothing happens where THP is off or already "always", or off Linux, and the
// buffer's contents and the results are the same either way.
#pragma once

#include <cstddef>
#include <vector>

namespace granular_langevin::core {

void advise_huge_pages(const void* data, std::size_t bytes);

// The whole capacity of a vector: call after reserve() and before the elements are written.
template <class T>
void advise_huge_pages(const std::vector<T>& v) {
  advise_huge_pages(v.data(), v.capacity() * sizeof(T));
}

}  // namespace granular_langevin::core
