// Event tallies shared by the 1D and 2D engines: sums over collisions, differenced per block.
#pragma once

#include <algorithm>
#include <cmath>

namespace granular_langevin::core {

struct Tallies {
  double pair_loss = 0.0;     // sum of m/4 (1 - r^2) u_n^2 over pair collisions [energy]
  double pair_virial = 0.0;   // sum of (z_j - z_i) J_{j,z} over pair collisions [length momentum]
  double pair_impulse = 0.0;  // sum of |J| over pair collisions [momentum]
  double wall_input = 0.0;    // kinetic + potential energy given to particles by the wall [energy]
  double wall_impulse = 0.0;  // sum of J_z given by the wall (mean force = this / time) [momentum]
  double wall_work = 0.0;     // plate work sum J v0, P_b = this / time (plate scenes) [energy]
  double wall_virial = 0.0;   // sum of z_centre J_z at wall contacts [length momentum]
  // Potential energy moved by snapping particles onto contact (gaps of a few ulps of the
  // heights): part of the collision rule, kept so that the energy audit closes exactly.
  double snap_energy = 0.0;  // [energy]
  long long pair_collisions = 0;
  long long wall_collisions = 0;

  // One list of the fields, so that adding a tally cannot miss an operator.
  template <class Op>
  Tallies& combine(const Tallies& o, Op op) {
    op(pair_loss, o.pair_loss);
    op(pair_virial, o.pair_virial);
    op(pair_impulse, o.pair_impulse);
    op(wall_input, o.wall_input);
    op(wall_impulse, o.wall_impulse);
    op(wall_work, o.wall_work);
    op(wall_virial, o.wall_virial);
    op(snap_energy, o.snap_energy);
    op(pair_collisions, o.pair_collisions);
    op(wall_collisions, o.wall_collisions);
    return *this;
  }
  // Energy the books say the particles gained: wall input - pair loss + snap [energy].
  double energy_gain() const { return wall_input - pair_loss + snap_energy; }

  Tallies& operator-=(const Tallies& o) {
    return combine(o, [](auto& a, auto b) { a -= b; });
  }
  Tallies& operator+=(const Tallies& o) {
    return combine(o, [](auto& a, auto b) { a += b; });
  }
};

inline Tallies operator-(Tallies a, const Tallies& b) { return a -= b; }

// Energy audit of a whole run: (E - E0) - the books' gain, relative to the largest of |E0|, |E|,
// the wall input and the pair loss. Round-off level when every event was tallied.
inline double audit_residual(double E0, double E, const Tallies& life) {
  const double scale = std::max({std::abs(E0), std::abs(E), std::abs(life.wall_input), life.pair_loss});
  return ((E - E0) - life.energy_gain()) / scale;
}

}  // namespace granular_langevin::core
