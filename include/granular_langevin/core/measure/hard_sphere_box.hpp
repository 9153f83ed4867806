// A periodic_box scene as a batch run: elastic hard spheres without gravity, whose pressure and
// collision rate are the hard-sphere fluid's (docs/physics.md §4.6), so that a user can check the
// 3D engine against the equations of state at any packing fraction. The box has no centre of
// mass to stream: it has no sample stream, bag or Langevin analysis.
#pragma once

#include <nlohmann/json.hpp>

#include "granular_langevin/core/engine/engine_common.hpp"
#include "granular_langevin/core/measure/estimate.hpp"
#include "granular_langevin/core/measure/keys.hpp"
#include "granular_langevin/core/measure/schema.hpp"
#include "granular_langevin/core/platform/thread_usage.hpp"
#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

// The hard-sphere fluid at packing fraction phi: Carnahan-Starling's and Kolafa's P / (n kT),
// and the Enskog collision rate per sphere with the contact value g(d) = (Z - 1) / (4 phi) of
// Kolafa's Z [1/time, for kT and m in the scene's units and d = diameter].
double carnahan_starling(double phi);
double kolafa(double phi);
double enskog_collision_rate(double phi, double kT, double mass, double diameter);

struct BoxSummary {
  Scene scene;
  double sim_time = 0.0;  // averaged simulated time [time]
  double end_time = 0.0;  // simulated time reached, warm-up included [time]
  double wall_seconds = 0.0;
  ThreadUsage engine_usage;
  long long events = 0, collisions = 0;
  StopReason stop_reason = StopReason::None;
  int blocks_completed = 0;

  double packing_fraction = 0.0;
  double kT = 0.0;           // 2 K / (3 N), conserved to round-off [energy]
  Estimate compressibility;  // P / (n kT) = 1 + virial / (3 T N kT), batch means over blocks
  Estimate collision_rate;   // 2 pair collisions / (N T) [1/time]
  double compressibility_cs = 0.0, compressibility_kolafa = 0.0;
  double collision_rate_enskog = 0.0;  // [1/time]
  double energy_residual = 0.0;
  double min_separation = 0.0;  // smallest centre distance seen [d]
};

inline constexpr EstimateKey<BoxSummary> kBoxEstimates[] = {{keys::compressibility, &BoxSummary::compressibility},
                                                            {keys::collision_rate, &BoxSummary::collision_rate}};
inline constexpr ValueKey<BoxSummary> kBoxValues[] = {
    {keys::packing_fraction, &BoxSummary::packing_fraction},
    {keys::kT, &BoxSummary::kT},
    {keys::compressibility_cs, &BoxSummary::compressibility_cs},
    {keys::compressibility_kolafa, &BoxSummary::compressibility_kolafa},
    {keys::collision_rate_enskog, &BoxSummary::collision_rate_enskog}};

// Warm-up (the FCC start melts), then the scene's blocks; stops (max_events, max_wall_seconds)
// as any run's, a block cut short not averaged.
BoxSummary run_box(const Scene& scene);
nlohmann::json to_json(const BoxSummary& summary);

}  // namespace granular_langevin::core
