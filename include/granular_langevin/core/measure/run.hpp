// One batch run of a scene: warm-up, then `blocks` equal averaging blocks. Every averaged
// quantity comes with its batch-means standard error; plate quantities exist only for plate
// scenes (std::optional), so a thermal-wall scene neither computes nor reports them.
#pragma once

#include <nlohmann/json.hpp>

#include <optional>
#include <string>

#include "granular_langevin/core/engine/engine_common.hpp"
#include "granular_langevin/core/engine/tallies.hpp"
#include "granular_langevin/core/measure/com_integrals.hpp"
#include "granular_langevin/core/measure/estimate.hpp"
#include "granular_langevin/core/measure/height_profile.hpp"
#include "granular_langevin/core/measure/keys.hpp"
#include "granular_langevin/core/measure/steady_state.hpp"
#include "granular_langevin/core/physics.hpp"
#include "granular_langevin/core/platform/thread_usage.hpp"
#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

struct PlateSummary {
  Estimate zeta;                          // COM response amplitude over A0 (lock-in, noise bias subtracted)
  double zeta_bias = 0.0;                 // the subtracted Var X + Var Y, relative to X^2 + Y^2
  Estimate theta;                         // COM response phase [rad]
  Estimate P_b;                           // plate power sum J v0 / T [energy/time]
  Estimate P_b_scaled;                    // P_b / (M g A0 omega)
  double drive_omega_hat = 0.0;           // the drive's omega c / g
  double A0_omega_over_c = 0.0;           // A0 omega / c
  double lockin_X = 0.0, lockin_Y = 0.0;  // (2/T) int (Z - Zbar) {sin, cos} omega t dt [length]
};

struct RunSummary {
  Scene scene;
  double sim_time = 0.0;  // averaged simulated time [time]
  double end_time = 0.0;  // simulated time the run reached, warm-up included [time]
  double wall_seconds = 0.0;
  ThreadUsage engine_usage;  // of the calling thread over wall_seconds
  long long events = 0, collisions = 0;
  bool collapsed = false;
  StopReason stop_reason = StopReason::None;  // a name (to_string) only in output
  int blocks_completed = 0;

  Estimate E_K;                              // time-averaged kinetic energy per particle [energy]
  Estimate E_K_x, E_K_z;                     // its horizontal and vertical parts (2D only) [energy]
  Estimate Z_mean;                           // <Z> [length]
  Estimate Z_var;                            // Var Z [length^2]
  Estimate K_CM;                             // (M/2) <V_z^2> [energy]
  Estimate wall_force;                       // mean force of the bottom on the particles [force]
  Estimate pair_flux;                        // pair impulse per time [force]
  Estimate energy_input_rate;                // wall input per time [energy/time]
  Estimate dissipation_rate;                 // pair loss per time [energy/time]
  Estimate virial_residual;                  // (2<K_z> - M g <Z> + wall and pair virials) / (M g <Z>)
  SteadyState steady;                        // drift of E_K and Z between the halves, energy balance
  double c = 0.0;                            // thermal velocity sqrt(2 E_K / m) [length/time]
  double recent_events_per_free_time = 0.0;  // at the end (2D; 0 in 1D): see jammed_note
  double energy_residual = 0.0;
  double min_separation = 0.0;      // smallest centre distance seen, in units of d
  double min_wall_clearance = 0.0;  // smallest bottom-to-wall gap seen, in units of d
  double max_height = 0.0;          // highest particle centre seen, in units of d
  // Resolution of positions: 64 ulps of the largest height or plate amplitude, in units of d.
  // Overlaps and clearances below this are round-off, not physics.
  double position_resolution() const;
  std::optional<PlateSummary> plate;
  // With RunOptions::profile_bin: the time-averaged height profile and the last configuration.
  std::optional<HeightProfile> profile;
  std::vector<double> final_x, final_y, final_z;  // [length]; final_x empty in 1D, final_y but in 3D

  // Totals over the averaging time, for identities checked by tests.
  ComMoments moments;
  Tallies tallies;
  double Z_start = 0.0, V_start = 0.0, Z_end = 0.0, V_end = 0.0;
  double phase_start = 0.0, phase_end = 0.0;
};

// simulate --json's keys: the exact event integrals' averages, each with its batch-means error.
inline constexpr EstimateKey<RunSummary> kRunEstimates[] = {{keys::E_K, &RunSummary::E_K},
                                                            {keys::E_K_x, &RunSummary::E_K_x},
                                                            {keys::E_K_xy, &RunSummary::E_K_x},
                                                            {keys::E_K_z, &RunSummary::E_K_z},
                                                            {keys::Z_mean, &RunSummary::Z_mean},
                                                            {keys::Z_var, &RunSummary::Z_var},
                                                            {keys::K_CM, &RunSummary::K_CM},
                                                            {keys::wall_force, &RunSummary::wall_force},
                                                            {keys::pair_flux, &RunSummary::pair_flux},
                                                            {keys::energy_input_rate, &RunSummary::energy_input_rate},
                                                            {keys::dissipation_rate, &RunSummary::dissipation_rate},
                                                            {keys::virial_residual, &RunSummary::virial_residual}};
inline constexpr ValueKey<RunSummary> kRunValues[] = {{keys::c, &RunSummary::c}};
inline constexpr EstimateKey<PlateSummary> kRunPlateEstimates[] = {{keys::zeta, &PlateSummary::zeta},
                                                                   {keys::theta, &PlateSummary::theta},
                                                                   {keys::P_b, &PlateSummary::P_b},
                                                                   {keys::P_b_scaled, &PlateSummary::P_b_scaled}};
inline constexpr ValueKey<PlateSummary> kRunPlateValues[] = {{keys::zeta_bias_correction, &PlateSummary::zeta_bias},
                                                             {keys::drive_omega_hat, &PlateSummary::drive_omega_hat},
                                                             {keys::A0_omega_over_c, &PlateSummary::A0_omega_over_c}};

struct RunOptions {
  // > 0: every sample interval of the scene (SampleStream's default when 0) the centre heights
  // go into a HeightProfile with bins of this width [length]; the last positions are kept.
  // Frames only stop the clock between events: the trajectory is the same as without them.
  double profile_bin = 0.0;
};

// The scene as a stream (SampleStream with its exact integrals on, samples passed unread),
// averaged block by block from the exact event integrals.
RunSummary run_scene(const Scene& scene, const RunOptions& options = {});

nlohmann::json to_json(const RunSummary& summary);

// What every batch run's JSON opens with (simulate's and the periodic box's): the scene's
// identity, its times and counts.
struct RunTimes {
  double sim_time, end_time, wall_seconds;  // [time], [time], [s]
  ThreadUsage engine_usage;
  long long events, collisions;
  StopReason stop_reason;
  int blocks_completed;
};
void put_run_header(nlohmann::json& j, const Scene& scene, const RunTimes& times);

// For a run that stopped before the end of its duration (collapse, max_events,
// max_wall_seconds): one line saying where it stopped and what its averages rest on, since a
// block cut short is not averaged; empty when the run went to its end.
std::string early_stop_note(const RunSummary& summary);

// Whether the mean wall force balances gravity (docs/physics.md §4.4), the steady-state check a run
// can make on itself: it is M g + M (V_end - V_start) / T exactly, so in a steady run it sits
// well within its batch error of M g (under 0.5 sigma in each of the 136 runs of the default
// Figs. 1/2 grid), while a COM still falling or in flight shows as a trend. false when it is
// more than 3 sigma and 1 % off M g (or the bottom was never touched); nullopt with fewer than 2
// blocks (no error bar). It cannot see a slow relaxation whose COM velocity is ~0 at both ends
// (a cooling gas), nor a transient so sparse in wall impacts that its error bar hides it.
std::optional<bool> wall_force_balanced(const RunSummary& summary);
// One line for a run that is not a steady state (SteadyState's note, or else a wall force that
// does not balance); empty for a steady one.
std::string steady_state_note(const RunSummary& summary);
// The run's jammed note (sample_stream.hpp), from its recent events per disk per d / c.
std::string jammed_note(const RunSummary& summary);

}  // namespace granular_langevin::core
