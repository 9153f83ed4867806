// The engines' one seam to what a run measures: every engine hands its pair and wall events to
// one Observers object as records, and the observers keep the exact COM integrals, the tallies
// the energy audit closes on, the collapse detector and the audit's extremes. A concrete class,
// inlined, so the hot path pays no virtual call (DynamO's output plugins, statically bound).
#pragma once

#include <algorithm>
#include <limits>

#include "granular_langevin/core/engine/collapse_detector.hpp"
#include "granular_langevin/core/engine/tallies.hpp"
#include "granular_langevin/core/measure/com_integrals.hpp"
#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

// A pair collision that changed velocities, at local time t.
struct PairRecord {
  double t;          // [time]
  double loss;       // kinetic energy lost, m/4 (1 - r^2) u_n^2 [energy]
  double impulse;    // |J| [momentum]
  double virial_z;   // (z_j - z_i) J_{j,z} [length momentum]
  double snap;       // potential energy the snap onto contact moved (1D) [energy]
  double kx_change;  // horizontal kinetic energy change (2D, 3D) [energy]
};

// The bottom changing a particle's normal velocity from vin to vout at local time t.
struct WallRecord {
  double t;
  double vin, vout;  // [length/time]
  double z_contact;  // the particle's centre at contact [length]
  double v_wall;     // the wall's velocity [length/time]
  double clearance;  // the gap it was snapped across (a few ulps) [length]
};

class Observers {
 public:
  explicit Observers(const Scene& s)
      : integ(s.N, s.mass, s.gravity, s.boundary.type == BoundaryType::VibratingPlate ? s.boundary.omega : 0.0,
              s.boundary.amplitude),
        m_(s.mass),
        g_(s.gravity) {}

  // A contact's gap (centre distance minus d, or bottom minus wall), seen whether or not the
  // velocities change.
  void gap(double g) { min_gap = std::min(min_gap, g); }
  void clearance(double c) { min_clear = std::min(min_clear, c); }

  // horizontal: the engine has horizontal motion, whose energy the integrals follow.
  template <bool horizontal>
  void pair(const PairRecord& e) {
    tallies.pair_loss += e.loss;
    tallies.pair_impulse += e.impulse;
    if constexpr (horizontal) {
      tallies.pair_virial += e.virial_z;
    } else {
      tallies.snap_energy += e.snap;
    }
    ++tallies.pair_collisions;
    integ.add_loss(e.loss, e.t);
    if constexpr (horizontal) integ.add_kx_change(e.kx_change, e.t);
  }

  // An impact on the bottom: tallied, counted, its apex noted, the COM's momentum and energy
  // jump. push: a 1D rod joining a riding stack (the wall pushes through it, no impact counted).
  void wall(const WallRecord& e, bool push = false) {
    integ.advance_to(e.t);
    const double J = m_ * (e.vout - e.vin), dK = 0.5 * m_ * (e.vout * e.vout - e.vin * e.vin);
    tallies.wall_input += dK;
    tallies.wall_impulse += J;
    tallies.wall_work += J * e.v_wall;
    tallies.wall_virial += e.z_contact * J;
    tallies.snap_energy -= m_ * g_ * e.clearance;
    if (push) return;
    ++tallies.wall_collisions;
    if (e.vout > 0.0) max_height = std::max(max_height, e.z_contact + 0.5 * e.vout * e.vout / g_);  // apex
  }
  void wall_jump(const WallRecord& e) {
    integ.add_jump(m_ * (e.vout - e.vin), 0.5 * m_ * (e.vout * e.vout - e.vin * e.vin));
  }

  ComIntegrals integ;
  Tallies tallies, tallies_before_averaging;
  CollapseDetector detector;
  double min_gap = std::numeric_limits<double>::infinity();    // smallest pair gap seen [length]
  double min_clear = std::numeric_limits<double>::infinity();  // particle bottom minus wall [length]
  double max_height = 0.0;                                     // highest centre or apex seen [length]

 private:
  double m_, g_;  // [mass], [length/time^2]
};

}  // namespace granular_langevin::core
