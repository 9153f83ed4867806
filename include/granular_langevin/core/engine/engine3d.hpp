// Exact event-driven engine for N inelastic hard spheres under gravity, periodic in x and y
// (widths L_x, L_y) and unbounded in height, above a thermal wall, a vibrating plate or a static
// floor (docs/physics.md sections 1, 3, 5, 7 and the 3D section).
//
// Hand-written because it is the product. The scheme is the 2D engine's (docs/engine.md):
//  - Free-fall frame: sphere i is r = r0 + v t - g t^2 / 2 z-hat in the local time t, so gravity
//    cancels in every pair and a pair prediction is a straight-line ray-sphere test.
//  - One event per sphere in the 16-ary event tree: the earliest of its best pair collision,
//    its next cell crossing and its next wall event; a pair event is valid while the partner's
//    collision counter is unchanged, and a stale one is re-predicted when it comes due.
//  - Cells: a periodic grid of columns at least d wide in x and y, cut in height into layers
//    at least d high from the bottom up to where most spheres are (re-cut at every rebase); the
//    top layer reaches to infinity, so no height is too large, and the bottom one down to the
//    plate. A sphere stays in its cell until its next cell event, so the spheres that can touch
//    it before then are those of the 27 cells around it, each with its own periodic shift.
//    Wrapping x or y back into [0, L) bumps the sphere's collision counter (its images moved).
//  - A periodic box (box_height > 0): z periodic too, no gravity and no bottom, layers as the
//    columns; the reference fluid for the equation of state and the collision rate, and the
//    benchmark other hard-sphere codes run.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "granular_langevin/core/engine/collapse_detector.hpp"
#include "granular_langevin/core/engine/engine_common.hpp"
#include "granular_langevin/core/engine/event_tree.hpp"
#include "granular_langevin/core/engine/plate.hpp"
#include "granular_langevin/core/engine/random.hpp"
#include "granular_langevin/core/engine/tallies.hpp"
#include "granular_langevin/core/measure/com_integrals.hpp"
#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

class Engine3D : public EventLoop<Engine3D> {
 public:
  // Memory held per particle at its peak, the event tree and cells included [bytes]: the peak
  // grows by about 150 bytes a sphere from 1e6 to 5e6, and the N this allows under a 1 GB
  // address limit runs (gtest SimulateCli.TheNamedMaximumRunsUnderAnAddressLimit).
  static constexpr double kBytesPerParticle = 200.0;
  static constexpr const char* kParticles = "3D spheres";
  static constexpr int kDimension = 3;
  // A periodic_box scene: L_x x L_y x height periodic, without gravity or bottom (the scene's
  // gravity sets only its units); the spheres start on an FCC lattice.
  explicit Engine3D(const Scene& scene);

  // Place sphere i at (x, y, z) [length] with velocity (vx, vy, vz) [length/time] now (tests,
  // scripted starts); the caller keeps the spheres apart and above the bottom.
  void set_particle(long i, double x, double y, double z, double vx, double vy, double vz);

  double wall_work() const { return obs_.tallies.wall_work; }

  double width() const { return Lx_; }       // L_x [length]
  double depth() const { return Ly_; }       // L_y [length]
  double box_height() const { return Lz_; }  // L_z of a periodic box, 0 otherwise [length]
  // Sum over pair collisions of r_ij . Delta p_i (> 0): the collision virial, so that in a box
  // P V = (2/3) <K> + virial / (3 T) over a stretch T [length momentum].
  double collision_virial() const { return collision_virial_; }

  double x(long i) const;  // in [0, L_x) [length]
  double y(long i) const;  // in [0, L_y) [length]
  double z(long i) const;  // [length]
  double vx(long i) const { return body_[i].vx; }
  double vy(long i) const { return body_[i].vy; }
  double vz(long i) const { return body_[i].u - g_ * now_; }
  double kinetic_energy() const;  // from the spheres [energy]
  double total_energy() const;    // kinetic + m g z [energy]
  double momentum_x() const;      // total P_x and P_y, conserved exactly by every event [momentum]
  double momentum_y() const;

  // Events per sphere per free-flight time d / c lately (CollapseDetector).
  double recent_events_per_free_time() const { return obs_.detector.recent_events_per_free_time(); }

  // Where the work goes (benchmarks): cell crossings, stale predictions renewed, pair tests,
  // and the current grid.
  struct WorkCounts {
    long long cell_crossings = 0, stale = 0, pair_tests = 0;
  };
  const WorkCounts& work() const { return work_; }
  int columns_x() const { return nx_; }
  int columns_y() const { return ny_; }
  int layers() const { return nz_; }

 private:
  friend class EventLoop<Engine3D>;
  double next_event_time() const { return tree_.min_time(); }
  // x = x0 + vx t, y = y0 + vy t, z = z0 + u t - g t^2 / 2 (u is vz at t = 0).
  struct Body {
    double x0, y0, z0, vx, vy, u;
  };
  enum class Due : std::uint8_t { Pair, Cell, Wall, WallCheck };
  struct Plan {
    double t_pair, t_cell, t_wall;     // local times
    int partner;                       // -1: none
    std::uint32_t partner_count;       // partner's collision counter at prediction
    double shift_x, shift_y, shift_z;  // of the partner's image [length]
    std::int8_t cell_exit;             // 0 up, 1 down, 2 +x, 3 -x, 4 +y, 5 -y
    bool wall_exact;                   // false: t_wall is a lower bound (plate), check then
    Due due;
  };

  EventKind process_next_event(double until);
  void credit_work_in_progress() {}

  // Best pair of sphere i over its 27 neighbour cells, or (face = a cell exit, 0-5) over the 9
  // new ones a crossing through that face brought, the old best kept if still valid.
  void predict_pairs(int i, int face = -1);
  double refine_contact(int i, int j, double sx, double sy, double sz, double s) const;
  void predict_cell(int i);
  void predict_wall(int i);
  void schedule(int i);
  void predict_all(int i) { predict_wall(i), predict_cell(i), predict_pairs(i), schedule(i); }

  void pair_collision(int i, int j, double sx, double sy, double sz);
  void wall_collision(int i);
  void cell_crossing(int i);

  // Cells: index (layer * ny + cy) * nx + cx; a doubly linked list of spheres in each.
  int cell_of(int cx, int cy, int layer) const { return (layer * ny_ + cy) * nx_ + cx; }
  int layer_of_height(double z) const;
  double layer_lo(int layer) const { return layer <= 0 ? -kInf : z_base_ + double(layer) * hz_; }
  void insert(int i, int cell);
  void remove(int i);
  void recut_cells();  // columns and layers from the current heights, every sphere re-filed
  void cut_layers();   // layers d high up to where 7/8 of the spheres are
  void place_in_box(Rng& init, double v_th);
  double box_time() const;
  void rebase();
  void resync_integrals();
  void check_invariants();  // overlap and clearance over neighbour pairs (at rebases)

  static constexpr double kInf = std::numeric_limits<double>::infinity();

  double Lx_, Ly_;   // periodic widths [length]
  double Lz_ = 0.0;  // periodic height of a box; 0: unbounded, with gravity and a bottom [length]
  double collision_virial_ = 0.0;
  std::vector<Body> body_;
  std::vector<Plan> plan_;
  std::vector<std::uint32_t> count_;  // collision counters (and wraps)
  EventTree tree_;

  int nx_ = 1, ny_ = 1, nz_ = 1;                        // columns in x and y, layers in z (the top one unbounded)
  double wx_ = 0.0, wy_ = 0.0;                          // column widths [length]
  double z_base_ = 0.0, hz_ = 0.0;                      // the first layer's top is z_base + hz; layers hz high [length]
  std::vector<int> head_;                               // first sphere of each cell, -1: empty
  std::vector<int> next_, prev_, cell_, cx_, cy_, cz_;  // per sphere: list links, cell, its coordinates

  double interval_start_ = 0.0;  // local time of the last rebase [time]
  double interval_speed_ = 0.0;  // thermal speed c then [length/time]
  WorkCounts work_;
  struct Candidate {
    int j, cell;  // a sphere (or -1), and its cell's offsets (x | y << 2 | z << 4, each 0-2: -1..+1)
  };
  std::vector<Candidate> candidates_;  // predict_pairs' scratch, kept for its capacity
};

}  // namespace granular_langevin::core
