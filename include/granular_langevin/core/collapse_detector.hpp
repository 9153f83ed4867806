// Inelastic-collapse detection (PHYSICS.md section 7): a run of consecutive events whose time
// steps are all below 1e-12 of the system's time scale means infinitely many collisions are
// accumulating in finite time. The engine then stops and flags the run instead of spinning.
#pragma once

namespace granular_langevin::core {

class CollapseDetector {
 public:
  static constexpr double kTinyFraction = 1e-12;        // of min(plate period, c/g)
  static constexpr long long kConsecutiveLimit = 100000;

  void set_time_scale(double time_scale) { tiny_step_ = kTinyFraction * time_scale; }

  // Feed each event's time step; true once collapse is established.
  bool step(double dt) {
    if (dt < tiny_step_) {
      if (++run_ >= kConsecutiveLimit) collapsed_ = true;
    } else {
      run_ = 0;
    }
    return collapsed_;
  }

  bool collapsed() const { return collapsed_; }

 private:
  double tiny_step_ = 0.0;
  long long run_ = 0;
  bool collapsed_ = false;
};

}  // namespace granular_langevin::core
