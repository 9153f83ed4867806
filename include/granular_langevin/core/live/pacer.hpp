// The pace of a live stream: the simulated time due at each wall instant, at a real-time factor
// given or at the physics pace (wall seconds per c/g of the gas, so that the COM oscillation the
// analyzer fits lasts about a wall second in any units), and the rate the stream achieved with
// its pauses left out. ROS-free: the simulator node and its tests share it.
#pragma once

#include <chrono>

namespace granular_langevin::core {

class Pacer {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr double kMaxRealTimeFactor = 1e12;  // [time per wall s]
  static constexpr double kMaxSecondsPerCg = 3600.0;  // [wall s per c/g]

  // A fixed real-time factor [time per wall s]; 0 = as fast as possible. The physics pace lets go.
  void set_real_time_factor(double real_time_factor);
  // The physics pace [wall s per c/g, > 0]; the factor follows the gas at follow_gas().
  void set_physics_pace(double seconds_per_c_over_g);
  // Under the physics pace: the factor from c = sqrt(2 E_K / m) of the gas now, at most
  // kMaxRealTimeFactor. False (and as fast as possible) if E_K gives no c/g; true otherwise,
  // and always true under a fixed factor.
  bool follow_gas(double E_K, double mass, double gravity);

  double real_time_factor() const { return real_time_factor_; }    // in force [time per wall s]
  double seconds_per_c_over_g() const { return seconds_per_cg_; }  // 0: a fixed factor
  bool paced() const { return real_time_factor_ > 0.0; }
  // Between /clock ticks [wall s]: every tick is a send to every node on sim time, so fewer at full speed.
  double clock_period() const { return paced() ? 1e-3 : 1e-2; }

  // A stream (re)starts at simulated time `sim_time`: pacing and the achieved rate count from here.
  void start(double sim_time, Clock::time_point now = Clock::now());
  // Pacing counts from here (a resume, a new pace); the achieved rate keeps its origin.
  void repace(double sim_time, Clock::time_point now = Clock::now());
  void add_pause(double wall_seconds) { paused_ += wall_seconds; }  // left out of the achieved rate

  double due(Clock::time_point now = Clock::now()) const;  // simulated time due by now [time]
  // Wall seconds streamed since start(), pauses left out (never 0) [wall s].
  double streamed_wall(Clock::time_point now = Clock::now()) const;
  // Simulated time per wall second since start(), pauses left out [time per wall s].
  double achieved_rate(double sim_time, Clock::time_point now = Clock::now()) const;

 private:
  double real_time_factor_ = 0.0;  // [time per wall s]
  double seconds_per_cg_ = 0.0;    // [wall s per c/g]; 0: fixed factor
  double pace_sim_ = 0.0;          // pacing's origin [time] ...
  Clock::time_point pace_wall_;    // ... at this wall time
  double start_sim_ = 0.0;         // the stream's start [time] ...
  Clock::time_point start_wall_;   // ... at this wall time
  double paused_ = 0.0;            // wall seconds paused since start [wall s]
};

}  // namespace granular_langevin::core
