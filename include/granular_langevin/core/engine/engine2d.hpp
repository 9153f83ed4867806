// Exact event-driven engine for N inelastic hard disks under gravity, periodic in x with width L
// and unbounded in height, above a thermal wall, a vibrating plate or a static floor
// (docs/physics.md sections 1, 3, 4.2-4.4, 5, 7).
//
// Hand-written because it is the product. The scheme, chosen by measurement (docs/engine.md):
//  - Free-fall frame: disk i is x = x0 + vx t, z = z0 + u t - g t^2 / 2 in the local time t, so
//    nothing is updated between a disk's own events, and gravity cancels in every pair: a pair
//    prediction is a straight-line ray-circle test.
//  - One event per disk (Smallenburg's single-event scheme) in the 16-ary event tree: the earliest
//    of its best pair collision, its next cell crossing and its next wall event. A pair event is
//    valid while the partner's collision counter is unchanged; a stale one is re-predicted when
//    it comes due. Every pair's next collision is held by at least one of the two disks.
//  - Neighbour cells that follow the density: rows of height >= d are re-cut at every rebase
//    from the sorted heights so that each cell holds about one disk, and each row has its own
//    column count, so a dense cluster gets d-sized cells while the hot dilute layers get a few
//    wide cells (fewer crossings). The top row reaches to infinity, so no height is too large.
//    A cell that fills up early asks for an early re-cut.
//  - Periodic images: in a row with columns a disk stays in its cell until its next cell event,
//    so the images that can touch it before then are those of the cells listed as neighbours,
//    each with its own x shift (a box of two columns lists one cell with two shifts). In a
//    one-column row (dilute parts, narrow boxes) x runs free, with no x events at all, and a
//    pair tests every image its relative x-motion sweeps while their heights are within d,
//    up to the disk's own next wall or cell event. Either way no image is missed.
//    Wrapping x back into [0, L) bumps the disk's collision counter (its image shifts changed).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "granular_langevin/core/engine/collapse_detector.hpp"
#include "granular_langevin/core/engine/density_cells.hpp"
#include "granular_langevin/core/engine/engine_common.hpp"
#include "granular_langevin/core/engine/event_tree.hpp"
#include "granular_langevin/core/engine/plate.hpp"
#include "granular_langevin/core/engine/random.hpp"
#include "granular_langevin/core/engine/tallies.hpp"
#include "granular_langevin/core/measure/com_integrals.hpp"
#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

class Engine2D : public EventLoop<Engine2D> {
 public:
  // Memory held per particle at its peak, the event tree and cells included [bytes]: the largest
  // N that runs under a 1 GB address limit holds 420-480 bytes a disk (gtest
  // SimulateCli.TheNamedMaximumRunsUnderAnAddressLimit). A larger N than fits is refused
  // (memory_limit.hpp).
  static constexpr double kBytesPerParticle = 500.0;
  static constexpr const char* kParticles = "2D disks";
  static constexpr int kDimension = 2;
  explicit Engine2D(const Scene& scene);

  // Place disk i at (x, z) [length] with velocity (vx, vz) [length/time] now (tests, scripted
  // starts); the caller keeps the disks apart and above the bottom. Re-cuts the cells.
  void set_particle(long i, double x, double z, double vx, double vz);

  double wall_work() const { return obs_.tallies.wall_work; }

  double width() const { return L_; }  // L [length]

  double x(long i) const;  // in [0, L) [length]
  // x unwrapped: where x runs free (one-column rows) it leaves [0, L) until the disk enters a
  // row with columns or the next rebase; the engine's bookkeeping uses this one [length].
  double x_free(long i) const;
  double z(long i) const;  // [length]
  double vx(long i) const { return body_[i].vx; }
  double vz(long i) const { return body_[i].u - g_ * now_; }
  double kinetic_energy() const;  // from the disks [energy]
  double total_energy() const;    // kinetic + m g z [energy]
  double momentum_x() const;      // total P_x, conserved exactly by every event [momentum]

  // Events per disk per free-flight time d / c lately (CollapseDetector): ~1-100 in a fluid.
  double recent_events_per_free_time() const { return obs_.detector.recent_events_per_free_time(); }

  // Where the work goes (benchmarks): cell crossings, stale predictions renewed, pair tests,
  // cell re-cuts, and the current grid.
  struct WorkCounts {
    long long cell_crossings = 0, stale = 0, pair_tests = 0, recuts = 0;
  };
  const WorkCounts& work() const { return work_; }
  int rows() const { return cells_.rows(); }
  int cells() const { return cells_.cells(); }
  int stores() const { return cells_.stores(); }  // at least one per row

 private:
  friend class EventLoop<Engine2D>;
  double next_event_time() const { return tree_.min_time(); }
  using Body = DiskPath;  // x = x0 + vx t, z = z0 + u t - g t^2 / 2 (u is vz at t = 0)
  using Mirror = DensityCells::Mirror;
  using Span = DensityCells::Span;
  enum class Due : std::uint8_t { Pair, Cell, Wall, WallCheck };
  // Each disk's three candidate events; the earliest sits in the event tree.
  struct Plan {
    double t_pair, t_cell, t_wall;  // local times
    int partner;                    // -1: none
    std::uint32_t partner_count;    // partner's collision counter at prediction
    double shift;                   // x shift of the partner's image [length]
    std::int8_t cell_exit;          // 0 up, 1 down, 2 right, 3 left
    bool wall_exact;                // false: t_wall is a lower bound (plate), check then
    Due due;
    // The runner-up of the last scan: when the best partner collides elsewhere (a stale
    // event), every unchanged neighbour still collides no earlier than the runner-up, and
    // changed ones hold the pair in their own plans, so the runner-up (or "none within the
    // horizon") is the new best without a rescan. second_known is false after a promotion.
    bool second_known;
    int partner2;  // -1: no other candidate within the horizon
    std::uint32_t partner2_count;
    double t_pair2, shift2;
  };

  EventKind process_next_event(double until);
  void credit_work_in_progress() {}  // every event's work is tallied as it happens

  void predict_pairs(int i);      // best pair of disk i from its neighbour cells
  bool promote_runner_up(int i);  // a stale best replaced by the runner-up; false: rescan
  double refine_contact(int i, int j, double shift, double s) const;
  void predict_cell(int i);
  void predict_wall(int i);
  void schedule(int i);  // push the earliest of the three into the tree
  void sweep_span(int i, const Span& span, int lo, int hi, double horizon, int& kept);
  void predict_all(int i) { predict_wall(i), predict_cell(i), predict_pairs(i), schedule(i); }

  void pair_collision(int i, int j, double shift);
  void wall_collision(int i);
  void cell_crossing(int i);

  void insert(int i, int cell) { recut_requested_ |= cells_.insert(i, cell, body_[i]); }
  void mirror(int i) { cells_.set(i, body_[i]); }  // body_[i] changed
  void recut_cells();                              // density-following rows and columns from the current heights
  void rebase();
  void resync_integrals();
  void check_invariants();  // overlap and clearance over neighbour pairs (at rebases)

  double L_;  // periodic width [length]

  std::vector<Body> body_;
  std::vector<Plan> plan_;
  std::vector<std::uint32_t> count_;  // collision counters (and wraps)
  EventTree tree_;

  DensityCells cells_;  // rows and columns that follow the density, their stores and spans
  struct Candidate {
    const Mirror* disk;  // into the cells' stores: valid for one prediction (nothing moves meanwhile)
    double shift;        // of the partner's image [length]
  };
  std::vector<Candidate> candidates_;  // predict_pairs' workspace (grows, never overflows)
  bool recut_requested_ = false;

  double interval_start_ = 0.0;  // local time of the last rebase [time]
  double interval_speed_ = 0.0;  // thermal speed c then [length/time]
  WorkCounts work_;
};

}  // namespace granular_langevin::core
