// Exact event-driven engine for a column of N inelastic hard rods under gravity on a vibrating
// plate, a thermal wall or a static floor (docs/physics.md sections 1, 3, 5, 7).
//
// Rods are kept in the freely falling frame: rod i is z_i(t) = b_i + u_i t - g t^2 / 2 in the
// engine's local time t, so a pair prediction is one division and a collision four updates.
// The local clock is rebased (by whole plate periods when there is a plate) so that t stays small.
#pragma once

#include <memory>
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

class Engine1D : public EventLoop<Engine1D> {
 public:
  // Memory held per particle [bytes]: the slope of `simulate`'s peak RSS against N
  // (docs/performance.md). A larger N than fits is refused (memory_limit.hpp).
  static constexpr double kBytesPerParticle = 49.0;
  static constexpr const char* kParticles = "1D rods";
  static constexpr int kDimension = 1;  // drivers read both engines alike and branch on this
  explicit Engine1D(const Scene& scene);

  // Place rod i at height z [length] with velocity v [length/time] now (tests, scripted starts);
  // the caller keeps the column ordered and above the bottom.
  void set_particle(long i, double z, double v);

  Tallies tallies();    // since start_averaging(), a ride in progress credited
  double wall_work() {  // tallies().wall_work without the copy (read per sample)
    if (riding_) credit_locked_interval();
    return obs_.tallies.wall_work;
  }

  bool locked() const { return riding_ > 0; }
  long riding() const { return riding_; }  // rods riding the bottom as one stack (0: none)

  double z(long i) const;                   // rod centre height at the current time [length]
  double v(long i) const;                   // rod velocity at the current time [length/time]
  double vz(long i) const { return v(i); }  // the 2D engine's name for it
  // Resting rods ride the plate or the stack below: no jam to report (the 2D engine's rate).
  double recent_events_per_free_time() const { return 0.0; }
  double kinetic_energy() const;  // from the rods, not from the integrals [energy]
  double total_energy() const;    // kinetic + m g z summed over rods [energy]

 private:
  friend class EventLoop<Engine1D>;
  double next_event_time() const { return tree_.min_time(); }
  enum class BoundaryEvent { WallHit, PlateHit, ImpactCheck, Detach };
  EventKind process_next_event(double until);                   // the next event in the tree (due: no bookkeeping)
  void credit_work_in_progress() { credit_locked_interval(); }  // a ride in progress
  int boundary_slot() const { return N_ - 1; }

  double pair_time(int i) const;  // predicted collision time of rods i and i + 1 (local)
  void predict_pair(int i);       // slot i: rods i and i + 1
  void predict_boundary();        // slot N-1: rod 0 against the bottom
  void schedule_plate_search();   // boundary slot: the exact plate time of impact from now
  void predict_all();
  void pair_collision(int i);
  void predict_range_around(int i);  // pairs i - 1 .. i + 1 (the boundary for i = 0)
  EventKind boundary_collision();
  void wall_impact(double z_wall, double wall_velocity);
  void set_lock_speed();  // at each rebase, from the heights' round-off
  // The support rods ride (rest on): the plate, or a static floor (height 0, never lets go).
  double support_height() const { return plate_ ? plate_->height(phase_at(now_)) : 0.0; }
  double support_velocity() const { return plate_ ? plate_->velocity(phase_at(now_)) : 0.0; }
  bool support_can_carry() const;  // it pushes now, and not only for this instant
  void start_riding();             // rod 0 rides the support
  void join_riding_stack();        // the first free rod comes to rest on the riding stack
  void release_stack();            // the riding rods fly free, in contact, at one velocity
  void credit_locked_interval();   // tally the support's work on the riding stack up to now
  void set_rod(int i, double z, double v);
  void rebase();
  void resync_integrals();
  void start_clock();

  bool can_ride_;  // rods can come to rest on the bottom (not a thermal wall)

  std::vector<double> b_, u_;                  // free-fall-frame intercept [length] and velocity [length/time]
  std::vector<double> scratch_z_, scratch_v_;  // rebase workspace
  EventTree tree_;
  BoundaryEvent boundary_event_ = BoundaryEvent::WallHit;

  long riding_ = 0;  // rods 0 .. riding_ - 1 ride the bottom as one stack
  double lock_time_ = 0.0, lock_energy_ = 0.0;
  double lock_speed_ = 0.0;  // relative speed below which a rod rides [length/time]
};

}  // namespace granular_langevin::core
