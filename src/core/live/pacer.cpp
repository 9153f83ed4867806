#include "granular_langevin/core/live/pacer.hpp"

#include <algorithm>
#include <cmath>

namespace granular_langevin::core {

void Pacer::set_real_time_factor(double real_time_factor) {
  real_time_factor_ = real_time_factor;
  seconds_per_cg_ = 0.0;
}

void Pacer::set_physics_pace(double seconds_per_c_over_g) { seconds_per_cg_ = seconds_per_c_over_g; }

bool Pacer::follow_gas(double E_K, double mass, double gravity) {
  if (!(seconds_per_cg_ > 0.0)) return true;
  const double c_over_g = std::sqrt(2.0 * E_K / mass) / gravity;  // [time]
  if (!(c_over_g > 0.0) || !std::isfinite(c_over_g)) {
    real_time_factor_ = 0.0;
    return false;
  }
  real_time_factor_ = std::min(kMaxRealTimeFactor, c_over_g / seconds_per_cg_);
  return true;
}

void Pacer::start(double sim_time, Clock::time_point now) {
  repace(sim_time, now);
  start_sim_ = sim_time;
  start_wall_ = now;
  paused_ = 0.0;
}

void Pacer::repace(double sim_time, Clock::time_point now) {
  pace_sim_ = sim_time;
  pace_wall_ = now;
}

double Pacer::due(Clock::time_point now) const {
  return pace_sim_ + real_time_factor_ * std::chrono::duration<double>(now - pace_wall_).count();
}

double Pacer::streamed_wall(Clock::time_point now) const {
  return std::max(1e-9, std::chrono::duration<double>(now - start_wall_).count() - paused_);
}

double Pacer::achieved_rate(double sim_time, Clock::time_point now) const {
  return (sim_time - start_sim_) / streamed_wall(now);
}

}  // namespace granular_langevin::core
