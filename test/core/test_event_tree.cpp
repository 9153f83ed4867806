// The event tree against a brute-force minimum: after every update, min_time() is the smallest
// leaf and min_slot() the lowest slot holding it, for single-leaf and range updates mixed, with
// ties, infinities and sizes that leave partial groups at every level.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "granular_langevin/core/engine/event_tree.hpp"

namespace core = granular_langevin::core;

namespace {
void expect_consistent(const core::EventTree& tree, const std::vector<double>& leaves, long step) {
  const auto it = std::min_element(leaves.begin(), leaves.end());  // the first of equal minima
  ASSERT_EQ(tree.min_time(), *it) << "step " << step;
  ASSERT_EQ(tree.min_slot(), int(it - leaves.begin())) << "step " << step;
}
}  // namespace

TEST(EventTree, MatchesBruteForceMinimumUnderRandomUpdates) {
  for (int slots : {1, 2, 15, 16, 17, 255, 256, 257, 1000, 4097}) {
    core::EventTree tree(slots);
    std::vector<double> leaves(slots, core::EventTree::kNever);
    std::mt19937_64 rng(slots);
    // Few distinct times, so that ties are common; kNever among them.
    std::uniform_int_distribution<int> level(0, 12), pick(0, slots - 1), width(1, 3), kind(0, 9);
    const auto draw = [&] {
      const int v = level(rng);
      return v == 12 ? core::EventTree::kNever : double(v);
    };
    for (long step = 0; step < 20000; ++step) {
      if (kind(rng) == 0) {  // a range update, as the 1D engine makes
        const int first = pick(rng), count = std::min(width(rng), slots - first);
        double times[3];
        for (int k = 0; k < count; ++k) leaves[first + k] = times[k] = draw();
        tree.set_range(first, times, count);
      } else {
        // Half the single updates move the current minimum, as the engine does after each event.
        const int slot = kind(rng) < 5 ? tree.min_slot() : pick(rng);
        leaves[slot] = draw();
        tree.set(slot, leaves[slot]);
      }
      expect_consistent(tree, leaves, step);
      if (HasFatalFailure()) return;
    }
  }
}
