#include "granular_langevin/core/measure/hard_sphere_box.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "granular_langevin/core/engine/engine3d.hpp"
#include "granular_langevin/core/measure/batch_means.hpp"
#include "granular_langevin/core/measure/run.hpp"
#include "granular_langevin/core/measure/sample_stream.hpp"
#include "granular_langevin/core/platform/memory_limit.hpp"

namespace granular_langevin::core {

double carnahan_starling(double phi) {
  const double q = 1.0 - phi;
  return (1.0 + phi + phi * phi - phi * phi * phi) / (q * q * q);
}

double kolafa(double phi) {
  const double q = 1.0 - phi;
  return (1.0 + phi + phi * phi - 2.0 / 3.0 * phi * phi * phi * (1.0 + phi)) / (q * q * q);
}

double enskog_collision_rate(double phi, double kT, double mass, double diameter) {
  const double n = 6.0 * phi / (M_PI * diameter * diameter * diameter);
  const double g_contact = (kolafa(phi) - 1.0) / (4.0 * phi);
  return 4.0 * n * diameter * diameter * g_contact * std::sqrt(M_PI * kT / mass);
}

BoxSummary run_box(const Scene& scene) {
  const auto wall0 = std::chrono::steady_clock::now();
  const ThreadUsage usage0 = this_thread_usage();
  require_memory(scene.N, Engine3D::kBytesPerParticle, Engine3D::kParticles);
  Engine3D engine(scene);
  BoxSummary out;
  out.scene = scene;
  const double volume = scene.width * scene.depth * scene.boundary.height;
  out.packing_fraction = double(scene.N) * M_PI * std::pow(scene.diameter, 3) / (6.0 * volume);
  // Elastic collisions keep K exactly, so kT is one number for every block.
  const double kT = 2.0 * engine.kinetic_energy() / (3.0 * double(scene.N));
  out.kT = kT;
  std::vector<double> Z, rate;
  // No block averaged (a stop in the warm-up or the first block): no number, not 0.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.compressibility = out.collision_rate = {nan, nan};
  if (engine.advance_to(scene.warmup)) {
    const double block = scene.duration / scene.blocks;
    double t0 = engine.time(), W0 = engine.collision_virial();
    long long C0 = engine.collisions();  // a box has no wall: all pair collisions
    const double start = t0, W_start = W0;
    const long long C_start = C0;
    for (int k = 1; k <= scene.blocks; ++k) {
      if (!engine.advance_to(scene.warmup + k * block)) break;  // a block cut short is not averaged
      const double T = engine.time() - t0;
      Z.push_back(1.0 + (engine.collision_virial() - W0) / (3.0 * T * double(scene.N) * kT));
      rate.push_back(2.0 * double(engine.collisions() - C0) / (double(scene.N) * T));
      t0 = engine.time(), W0 = engine.collision_virial(), C0 = engine.collisions();
    }
    out.sim_time = t0 - start;
    if (!Z.empty()) {
      const double T = out.sim_time;
      out.compressibility = {1.0 + (W0 - W_start) / (3.0 * T * double(scene.N) * kT), batch_means_error(Z).error};
      out.collision_rate = {2.0 * double(C0 - C_start) / (double(scene.N) * T), batch_means_error(rate).error};
    }
  }
  out.blocks_completed = static_cast<int>(Z.size());
  out.compressibility_cs = carnahan_starling(out.packing_fraction);
  out.compressibility_kolafa = kolafa(out.packing_fraction);
  out.collision_rate_enskog = enskog_collision_rate(out.packing_fraction, kT, scene.mass, scene.diameter);
  out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  out.engine_usage = this_thread_usage() - usage0;
  out.end_time = engine.time();
  out.events = engine.events();
  out.collisions = engine.collisions();
  out.stop_reason = engine.stop_reason();
  out.energy_residual = engine.energy_residual();
  out.min_separation = (scene.diameter + engine.min_gap()) / scene.diameter;
  return out;
}

nlohmann::json to_json(const BoxSummary& s) {
  nlohmann::json j;
  put_run_header(j, s.scene,
                 {s.sim_time, s.end_time, s.wall_seconds, s.engine_usage, s.events, s.collisions, s.stop_reason,
                  s.blocks_completed});
  j["L_hat_x"] = s.scene.width / s.scene.diameter;
  j["L_hat_y"] = s.scene.depth / s.scene.diameter;
  j["L_hat_z"] = s.scene.boundary.height / s.scene.diameter;
  put_keys(j, s, kBoxEstimates, s.scene.dimension);
  put_keys(j, s, kBoxValues, s.scene.dimension);
  j["energy_residual"] = s.energy_residual;
  j["min_separation"] = s.min_separation;
  return j;
}

}  // namespace granular_langevin::core
