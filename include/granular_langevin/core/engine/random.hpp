// Random streams (pcg-cpp) and the thermal-wall flux law (docs/physics.md §4.3).
#pragma once

#include <pcg_random.hpp>

#include <cmath>
#include <cstdint>

namespace granular_langevin::core {

using Rng = pcg64;

// One independent stream per (seed, purpose): purposes never share a sequence.
inline Rng make_rng(std::uint64_t seed, std::uint64_t stream) { return Rng(seed, stream); }

// Uniform on (0, 1]: ((bits >> 11) + 1) * 2^-53, so that log() never sees 0.
inline double uniform_open_closed(Rng& rng) { return (double((rng() >> 11) + 1)) * 0x1.0p-53; }

// Standard normal by Box-Muller on (0, 1] uniforms (deterministic across standard libraries,
// unlike std::normal_distribution).
inline double standard_normal(Rng& rng) {
  const double u = uniform_open_closed(rng), v = uniform_open_closed(rng);
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * M_PI * v);
}

// Normal speed leaving a thermal wall at k_B T0 / m = kT_over_m [length^2/time^2]: density
// p(v) = (v / kT_over_m) exp(-v^2 / (2 kT_over_m)), v > 0. v = 0 (a zero-length flight, drawn
// with probability 2^-53) is redrawn; 64 draws bound the loop, the last falls back to u = 1 - 2^-53.
inline double thermal_wall_speed(Rng& rng, double kT_over_m) {
  for (int attempt = 0; attempt < 64; ++attempt) {
    const double v = std::sqrt(-2.0 * kT_over_m * std::log(uniform_open_closed(rng)));
    if (v > 0.0) return v;
  }
  return std::sqrt(-2.0 * kT_over_m * std::log1p(-0x1.0p-53));
}

}  // namespace granular_langevin::core
