// Tournament (winner) tree over a fixed set of event slots: O(log n) update, O(1) minimum.
//
// Hand-written because it is the engine's hot path: in 1D each slot is one neighbour pair (plus
// one boundary slot), so no invalidation counters or heap handles are needed, and a pair
// collision rewrites three adjacent leaves whose paths to the root mostly coincide.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

namespace granular_langevin::core {

class EventTree {
 public:
  static constexpr double kNever = std::numeric_limits<double>::infinity();

  explicit EventTree(int slots = 1) { resize(slots); }

  void resize(int slots) {
    slots_ = slots < 1 ? 1 : slots;
    leaves_ = 1;
    while (leaves_ < slots_) leaves_ <<= 1;
    nodes_.assign(2 * static_cast<std::size_t>(leaves_), Node{kNever, 0});
    for (int i = 0; i < leaves_; ++i) nodes_[leaves_ + i].slot = i;
    for (int n = leaves_ - 1; n >= 1; --n) pull(n);
  }

  int slots() const { return slots_; }
  double min_time() const { return nodes_[1].time; }
  int min_slot() const { return nodes_[1].slot; }
  double time(int slot) const { return nodes_[leaves_ + slot].time; }

  // Walk up carrying the candidate winner in registers (no reload of the node just written);
  // the minimum time is tie-independent, only the slot index needs pull()'s tie rule (left wins).
  // It stops at the first node whose winner is unchanged: its ancestors are then unchanged too,
  // so most updates (events far in the future) end after a level or two (measured: 7.1 M vs
  // 5.1 M events/s for a fixed walk to the root, N = 100).
  void set(int slot, double time) {
    int n = leaves_ + slot;
    nodes_[n].time = time;
    double cur_time = time;
    int cur_slot = slot;
    while (n > 1) {
      const Node sib = nodes_[n ^ 1];
      const bool sib_wins = (n & 1) ? !(cur_time < sib.time) : (sib.time < cur_time);
      cur_slot = sib_wins ? sib.slot : cur_slot;
      cur_time = sib.time < cur_time ? sib.time : cur_time;
      n >>= 1;
      if (nodes_[n].slot == cur_slot && nodes_[n].time == cur_time) break;
      nodes_[n].time = cur_time;
      nodes_[n].slot = cur_slot;
    }
  }

 private:
  struct Node {
    double time;
    int slot;
  };
  void pull(int n) {
    const Node& a = nodes_[2 * n];
    const Node& b = nodes_[2 * n + 1];
    nodes_[n] = (b.time < a.time) ? b : a;
  }

  int slots_ = 1, leaves_ = 1;
  std::vector<Node> nodes_;
};

}  // namespace granular_langevin::core
