// Inelastic-collapse detection (docs/physics.md §7): infinitely many collisions accumulating in
// finite time. The engine then stops and flags the run instead of spinning. Two signatures:
//  - Events piling up at one instant: a run of consecutive events whose time steps are all below
//    1e-12 of the system's time scale (a 1D column, a small gas).
//  - A cluster grinding to a halt inside a larger 2D gas, whose other events keep the steps
//    finite: a dense cold bed (N = 1000, L-hat = 10, Lambda = 10, r = 0.9) freezes a row of ten
//    disks spanning the box at exactly L = 10 d, and they collide ever faster, at relative
//    speeds drained to round-off (1e8 events per time unit at t = 6.8, no end in sight). Its
//    signature, between two rebases of the engine: more than kGrindingRate events per particle
//    per free-flight time d / c, with impacts whose normal relative speed is below kDrainedSpeed
//    c among them, for kGrindingIntervals intervals in a row. A hot gas at r = 0.9 (N = 500,
//    Lambda = 1000) has such micro-collapses too, and they let go: at most 7 such intervals in a
//    row over 2.7e8 events (docs/stability.md).
#pragma once

#include <algorithm>
#include <cmath>

namespace granular_langevin::core {

class CollapseDetector {
 public:
  static constexpr double kTinyFraction = 1e-12;  // of min(plate period, c/g)
  static constexpr long long kConsecutiveLimit = 100000;
  static constexpr double kDrainedSpeed = 1e-10;  // of c
  static constexpr double kGrindingRate = 1e4;    // events per particle per d / c
  static constexpr int kGrindingIntervals = 32;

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

  // Feed each pair impact's normal relative speed [length/time].
  void impact(double normal_speed) { drained_ += std::abs(normal_speed) < drained_speed_; }

  // At the end of an interval between rebases: its events per particle per free-flight time
  // d / c (c the thermal speed at its start) and its duration [time]. Then the next interval's
  // thermal speed c [length/time]. True once collapse is established.
  bool end_interval(double events_per_free_time, double duration, double next_speed) {
    if (duration > 0.0 && std::isfinite(events_per_free_time)) {
      window_[window_next_] = {events_per_free_time * duration, duration};
      window_next_ = (window_next_ + 1) % kWindow;
    }
    if (events_per_free_time > kGrindingRate && drained_ > 0) {
      if (++grinding_ >= kGrindingIntervals) collapsed_ = true;
    } else {
      grinding_ = 0;
    }
    drained_ = 0;
    drained_speed_ = kDrainedSpeed * next_speed;
    return collapsed_;
  }

  bool collapsed() const { return collapsed_; }

  // Events per particle per free-flight time over the last kWindow intervals, weighted by their
  // durations, so that a burst of a few short intervals does not dominate; 0 before any.
  double recent_events_per_free_time() const {
    double events = 0.0, time = 0.0;
    for (const auto& w : window_) events += w.events, time += w.time;
    return time > 0.0 ? events / time : 0.0;
  }

 private:
  static constexpr int kWindow = 16;
  struct Interval {
    double events = 0.0, time = 0.0;  // events per particle per free-flight time, times duration
  };
  Interval window_[kWindow];
  int window_next_ = 0;
  double tiny_step_ = 0.0;
  long long limit_ = kConsecutiveLimit;  // consecutive tiny steps that establish collapse
  long long run_ = 0;
  double drained_speed_ = 0.0;  // [length/time]
  long long drained_ = 0;       // drained impacts in this interval
  int grinding_ = 0;            // grinding intervals in a row
  bool collapsed_ = false;
};

}  // namespace granular_langevin::core
