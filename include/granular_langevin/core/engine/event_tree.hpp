// Minimum tree over a fixed set of event slots with fan-out 16: O(log16 n) update and pop.
//
// Hand-written because it is the engine's hot path. In 1D each slot is one neighbour pair (plus
// one boundary slot), so no invalidation counters or heap handles are needed, and a pair
// collision rewrites three adjacent leaves, which almost always share one group of 16: one
// group minimum per level repairs all three, where a binary tree's walks to the root dominated
// the run (docs/performance.md).
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace granular_langevin::core {

class EventTree {
 public:
  static constexpr double kNever = std::numeric_limits<double>::infinity();
  static constexpr int kFan = 16;

  explicit EventTree(int slots = 1) { resize(slots); }

  void resize(int slots) {
    slots_ = slots < 1 ? 1 : slots;
    levels_.clear();
    int size = slots_;
    for (;;) {
      const int padded = (size + kFan - 1) / kFan * kFan;
      levels_.emplace_back(padded, kNever);
      size = padded / kFan;
      if (size == 1) break;
    }
    levels_.emplace_back(1, kNever);  // the root
  }

  int slots() const { return slots_; }
  double min_time() const { return levels_.back()[0]; }
  double time(int slot) const { return levels_[0][slot]; }

  // Slot of the earliest event (the lowest slot among equal times, so runs are deterministic).
  int min_slot() const {
    const double m = min_time();
    int idx = 0;
    for (int k = int(levels_.size()) - 2; k >= 0; --k) idx = idx * kFan + group_argmin(&levels_[k][idx * kFan], m);
    return idx;
  }

  void set(int slot, double time) { set_range(slot, &time, 1); }

  // Set the contiguous leaves [first, first + count) and repair their groups level by level,
  // stopping at the first level where no group's minimum changed (its ancestors are unchanged).
  void set_range(int first, const double* times, int count) {
    double* leaf = levels_[0].data();
    for (int k = 0; k < count; ++k) leaf[first + k] = times[k];
    int lo = first, hi = first + count - 1;
    for (std::size_t k = 0; k + 1 < levels_.size(); ++k) {
      lo /= kFan, hi /= kFan;
      const double* below = levels_[k].data();
      double* above = levels_[k + 1].data();
      bool changed = false;
      for (int g = lo; g <= hi; ++g) {
        const double m = group_min(below + g * kFan);
        changed |= (above[g] != m);
        above[g] = m;
      }
      if (!changed) break;
    }
  }

 private:
  static double group_min(const double* p) {
    // Scalar loads in a reduction tree, not 16-byte SSE2 loads: an update stores one leaf (or
    // one group minimum) and reloads its group at once, and a 16-byte load over an 8-byte store
    // still in the store buffer cannot be forwarded from it and waits for it to retire. The
    // minimum is the same either way (docs/performance.md).
    double m[8];
    for (int k = 0; k < 8; ++k) m[k] = p[k] < p[k + 8] ? p[k] : p[k + 8];
    for (int k = 0; k < 4; ++k) m[k] = m[k] < m[k + 4] ? m[k] : m[k + 4];
    for (int k = 0; k < 2; ++k) m[k] = m[k] < m[k + 2] ? m[k] : m[k + 2];
    return m[0] < m[1] ? m[0] : m[1];
  }

  // First index in the group holding m (m is known to be there).
  static int group_argmin(const double* p, double m) {
#if defined(__SSE2__)
    // 16-byte loads kept here: no store precedes this search, and scalar loads were slower.
    const __m128d mm = _mm_set1_pd(m);
    unsigned mask = 0;
    for (int k = 0; k < kFan; k += 2) mask |= unsigned(_mm_movemask_pd(_mm_cmpeq_pd(_mm_loadu_pd(p + k), mm))) << k;
    return __builtin_ctz(mask | (1u << kFan));
#else
    for (int k = 0; k < kFan; ++k)
      if (p[k] == m) return k;
    return 0;
#endif
  }

  int slots_ = 1;
  std::vector<std::vector<double>> levels_;  // levels_[0]: leaves; back(): the root
};

}  // namespace granular_langevin::core
