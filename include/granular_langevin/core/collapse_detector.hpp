// Inelastic-collapse detection (PHYSICS.md section 7): a run of consecutive events whose time
// steps are all below 1e-12 of the system's time scale means infinitely many collisions are
// accumulating in finite time. The engine then stops and flags the run instead of spinning.
#pragma once

#include <algorithm>

namespace granular_langevin::core {

class CollapseDetector {
 public:
  static constexpr double kTinyFraction = 1e-12;        // of min(plate period, c/g)
  static constexpr long long kConsecutiveLimit = 100000;

  void set_time_scale(double time_scale) { tiny_step_ = kTinyFraction * time_scale; }
  // N particles may each have an event at one instant without anything collapsing (a 2D lattice
  // start whose rows sit on cell edges: 5e5 disks made 1e5 crossings at t = 0 and were flagged),
  // so the run must also be longer than 10 events a particle.
  void scale_to(long particles) { limit_ = std::max(kConsecutiveLimit, 10LL * particles); }

  // Feed each event's time step; true once collapse is established.
  bool step(double dt) {
    if (dt < tiny_step_) {
      if (++run_ >= limit_) collapsed_ = true;
    } else {
      run_ = 0;
    }
    return collapsed_;
  }

  bool collapsed() const { return collapsed_; }

 private:
  double tiny_step_ = 0.0;
  long long limit_ = kConsecutiveLimit;  // consecutive tiny steps that establish collapse
  long long run_ = 0;
  bool collapsed_ = false;
};

}  // namespace granular_langevin::core
