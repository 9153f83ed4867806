#include "granular_langevin/core/measure/run.hpp"

#include "granular_langevin/core/platform/memory_limit.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <vector>

#include "granular_langevin/core/measure/batch_means.hpp"
#include "granular_langevin/core/measure/lockin.hpp"
#include "granular_langevin/core/measure/sample_stream.hpp"

namespace granular_langevin::core {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

enum Obs {
  kEK,
  kEKx,
  kEKz,
  kZmean,
  kZvar,
  kKCM,
  kForce,
  kFlux,
  kInput,
  kDiss,
  kVirial,
  kPb,
  kPbScaled,
  kLockX,
  kLockY,
  kCount
};
using Values = std::array<double, kCount>;

// Every averaged quantity from one stretch of integrals and tallies (a block, or the whole run).
Values observe(const ComMoments& I, const Tallies& T, double shift, const Scene& s) {
  Values x;
  x.fill(kNaN);
  const double t = I.time;
  if (!(t > 0.0)) return x;
  const double M = s.N * s.mass, g = s.gravity;
  const double dz = I.Z / t;  // <Z> - shift
  x[kEK] = I.K / (t * s.N);
  x[kEKx] = I.Kx / (t * s.N);
  x[kEKz] = (I.K - I.Kx) / (t * s.N);
  x[kZmean] = shift + dz;
  x[kZvar] = I.Z2 / t - dz * dz;
  x[kKCM] = 0.5 * M * I.V2 / t;
  x[kForce] = T.wall_impulse / t;
  x[kFlux] = T.pair_impulse / t;
  x[kInput] = T.wall_input / t;
  x[kDiss] = T.pair_loss / t;
  // Virial (z): 2 <K_z> - M g <Z> + (wall + pair virials) / T = 0 in steady state (1D: K_z = K).
  x[kVirial] = (2.0 * (I.K - I.Kx) / t - M * g * x[kZmean] + (T.wall_virial + T.pair_virial) / t) / (M * g * x[kZmean]);
  if (s.boundary.type == BoundaryType::VibratingPlate) {
    const double A0 = s.boundary.amplitude, w = s.boundary.omega;
    // X = (2/T) int (Z - Zbar) sin wt dt by parts, less the end term (docs/physics.md §3.2).
    x[kLockX] = 2.0 / (w * t) * I.V_phasor.real();
    x[kLockY] = -2.0 / (w * t) * I.V_phasor.imag();
    x[kPb] = T.wall_work / t;
    x[kPbScaled] = x[kPb] / (M * g * A0 * w);
  }
  return x;
}

// Quantity k of each block, in time order.
std::vector<double> column(const std::vector<Values>& blocks, int k) {
  std::vector<double> out(blocks.size());
  for (std::size_t b = 0; b < blocks.size(); ++b) out[b] = blocks[b][k];
  return out;
}

Estimate with_error(double total, const std::vector<Values>& blocks, int k) {
  return {total, batch_means_error(column(blocks, k)).error};
}

// Warm-up, blocks, summary: the run is a stream (the same engine, warm-up and stops as every
// streamed run) whose exact event integrals are read at the blocks' ends and whose samples
// pass unread.
RunSummary run_stream(const Scene& scene, const RunOptions& options, std::chrono::steady_clock::time_point wall0,
                      const ThreadUsage& usage0) {
  SampleStream stream(scene, nullptr, /*exact_integrals=*/true);
  RunSummary out;
  out.scene = scene;
  if (options.profile_bin > 0.0)
    out.profile.emplace(options.profile_bin, HeightProfile::max_bins_for(scene.blocks, memory_limit_bytes()));
  const double frame_interval = stream.interval();
  long long frame = 0;
  // Averaging-time advance, stopping at each profile frame on the way.
  const auto advance = [&](double t_end) {
    while (out.profile) {
      const double t_frame = scene.warmup + double(frame + 1) * frame_interval;
      if (t_frame > t_end) break;
      if (!stream.run_to(t_frame)) return false;
      out.profile->add_frame(stream.particles().z);
      ++frame;
    }
    return stream.run_to(t_end);
  };

  bool running = stream.stop_reason() == StopReason::None;  // the warm-up ran to its end
  out.Z_start = stream.Z();
  out.V_start = stream.V();
  out.phase_start = stream.plate_phase();

  std::vector<Values> block_values;
  ComMoments previous_moments;
  Tallies previous_tallies;
  const double block = scene.duration / scene.blocks;
  for (int k = 1; running && k <= scene.blocks; ++k) {
    if (out.profile) out.profile->start_block();
    running = advance(scene.warmup + k * block);
    if (!running) break;  // a block cut short (collapse, limits) is not averaged
    const ComMoments m = stream.moments();
    const Tallies t = stream.tallies();
    block_values.push_back(observe(m - previous_moments, t - previous_tallies, stream.z_shift(), scene));
    previous_moments = m;
    previous_tallies = t;
  }
  out.blocks_completed = static_cast<int>(block_values.size());
  out.moments = previous_moments;
  out.tallies = previous_tallies;
  out.Z_end = stream.Z();
  out.V_end = stream.V();
  out.phase_end = stream.plate_phase();
  if (out.profile) {
    ParticleStates last = stream.particles();
    out.final_z = std::move(last.z), out.final_x = std::move(last.x), out.final_y = std::move(last.y);
  }

  out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  out.engine_usage = this_thread_usage() - usage0;
  out.sim_time = out.moments.time;
  out.end_time = stream.time();
  out.events = stream.events();
  out.collisions = stream.collisions();
  out.collapsed = stream.collapsed();
  out.stop_reason = stream.stop_reason();
  out.energy_residual = stream.energy_residual();
  out.min_separation = (scene.diameter + stream.min_gap()) / scene.diameter;
  out.min_wall_clearance = stream.min_wall_clearance() / scene.diameter;
  out.max_height = stream.max_height() / scene.diameter;

  const Values total = observe(out.moments, out.tallies, stream.z_shift(), scene);
  const auto est = [&](int k) { return with_error(total[k], block_values, k); };
  out.E_K = est(kEK);
  if (scene.dimension >= 2) {  // in 3D the horizontal part is x and y together
    out.E_K_x = est(kEKx);
    out.E_K_z = est(kEKz);
  }
  out.Z_mean = est(kZmean);
  out.Z_var = est(kZvar);
  out.K_CM = est(kKCM);
  out.wall_force = est(kForce);
  out.pair_flux = est(kFlux);
  out.energy_input_rate = est(kInput);
  out.dissipation_rate = est(kDiss);
  out.virial_residual = est(kVirial);
  SteadyInput steady;
  steady.block_time = block;
  steady.warmup = scene.warmup;
  for (const Values& v : block_values) {
    steady.E_K.push_back(v[kEK]), steady.Z.push_back(v[kZmean]);
    steady.input.push_back(v[kInput]), steady.dissipation.push_back(v[kDiss]);
  }
  steady.gas_time = std::sqrt(2.0 * total[kEK] / scene.mass) / scene.gravity;  // c/g
  steady.stored_energy = scene.N * total[kEK] + scene.N * scene.mass * scene.gravity * total[kZmean];
  out.steady = steady_state(steady);
  out.c = std::sqrt(2.0 * total[kEK] / scene.mass);
  out.recent_events_per_free_time = stream.recent_events_per_free_time();
  if (scene.boundary.type == BoundaryType::VibratingPlate) {
    PlateSummary p;
    p.lockin_X = total[kLockX], p.lockin_Y = total[kLockY];
    const LockinResponse response = lockin_response(p.lockin_X, p.lockin_Y, column(block_values, kLockX),
                                                    column(block_values, kLockY), scene.boundary.amplitude);
    p.zeta = response.zeta, p.theta = response.theta;
    const double R2 = p.lockin_X * p.lockin_X + p.lockin_Y * p.lockin_Y;
    p.zeta_bias = R2 > 0.0 ? response.noise / R2 : 0.0;
    p.P_b = est(kPb);
    p.P_b_scaled = est(kPbScaled);
    p.drive_omega_hat = scene.boundary.omega * out.c / scene.gravity;
    p.A0_omega_over_c = scene.boundary.amplitude * scene.boundary.omega / out.c;
    out.plate = p;
  }
  return out;
}

}  // namespace

RunSummary run_scene(const Scene& scene, const RunOptions& options) {
  const auto wall0 = std::chrono::steady_clock::now();
  const ThreadUsage usage0 = this_thread_usage();
  return run_stream(scene, options, wall0, usage0);
}

std::string early_stop_note(const RunSummary& s) {
  const int n = s.blocks_completed;
  std::ostringstream what;
  what << n << " of " << s.scene.blocks << " averaging blocks of " << s.scene.duration / s.scene.blocks
       << " complete, so ";
  if (n == 0)
    what << "no average was taken (a block cut short is not averaged; a shorter duration gives whole blocks)";
  else if (n == 1)
    what << "the averages rest on one block and have no error bars";
  else
    what << "the averages and their errors are over those " << n << " blocks";
  return early_stop_note(s.stop_reason, s.end_time, s.scene, what.str());
}

std::optional<bool> wall_force_balanced(const RunSummary& s) {
  if (s.blocks_completed < 2) return std::nullopt;
  const double Mg = double(s.scene.N) * s.scene.mass * s.scene.gravity;
  const double off = std::abs(s.wall_force.value - Mg);
  return !(off > 3.0 * s.wall_force.error && off > 0.01 * Mg);
}

std::string steady_state_note(const RunSummary& s) {
  const bool balanced = wall_force_balanced(s).value_or(true);
  // Only a transient is news: "too short to tell" stays in the JSON's steady_note.
  const std::string note = s.steady.steady && !*s.steady.steady ? s.steady.note : std::string();
  if (balanced) return note;
  const double Mg = double(s.scene.N) * s.scene.mass * s.scene.gravity;
  std::ostringstream os;
  os << std::setprecision(3) << (note.empty() ? "not a steady state: the" : "; and the") << " mean wall force is "
     << s.wall_force.value / Mg << " +- " << s.wall_force.error / Mg
     << " M g over the averaged time (M g in a steady state; the difference is M dV_z / T)";
  if (note.empty()) os << ": the averages are of a transient, which a longer warmup or duration lets settle";
  return note + os.str();
}

std::string jammed_note(const RunSummary& s) {
  return jammed_note(s.recent_events_per_free_time, s.scene, s.collapsed);
}

double RunSummary::position_resolution() const {  // max_height is in d already
  return 64.0 * std::numeric_limits<double>::epsilon() *
         std::max(max_height, scene.boundary.amplitude / scene.diameter);
}

void put_run_header(nlohmann::json& j, const Scene& scene, const RunTimes& t) {
  j["dimension"] = scene.dimension;
  j["N"] = scene.N;
  j["restitution"] = scene.restitution;
  j["boundary"] = to_string(scene.boundary.type);
  j["seed"] = scene.seed;
  j["sim_time"] = t.sim_time;
  j["warmup"] = scene.warmup;
  j["end_time"] = t.end_time;
  j["wall_seconds"] = t.wall_seconds;
  j["events"] = t.events;
  j["collisions"] = t.collisions;
  j["events_per_wall_second"] = t.wall_seconds > 0.0 ? double(t.events) / t.wall_seconds : 0.0;
  put_engine_usage(j, t.engine_usage, t.wall_seconds);
  j["stop_reason"] = to_string(t.stop_reason);
  j["blocks"] = t.blocks_completed;
}

nlohmann::json to_json(const RunSummary& s) {
  using nlohmann::json;
  json j;
  put_run_header(j, s.scene,
                 {s.sim_time, s.end_time, s.wall_seconds, s.engine_usage, s.events, s.collisions, s.stop_reason,
                  s.blocks_completed});
  j["collapsed"] = s.collapsed;
  put_keys(j, s, kRunEstimates, s.scene.dimension);
  if (s.scene.dimension == 2) {
    j["L_hat"] = s.scene.width / s.scene.diameter;
    j["events_per_free_time"] = s.recent_events_per_free_time;  // jammed above kJammedRate
    if (s.scene.boundary.type == BoundaryType::ThermalWall) {
      j["Lambda"] = s.scene.boundary.temperature / (s.scene.mass * s.scene.gravity * s.scene.diameter);
      j["lambda"] = bromberg_meerson_lambda(s.scene);
      j["lambda_c"] = kLambdaCritical;
    }
  } else if (s.scene.dimension == 3) {
    j["L_hat_x"] = s.scene.width / s.scene.diameter;
    j["L_hat_y"] = s.scene.depth / s.scene.diameter;
    j["events_per_free_time"] = s.recent_events_per_free_time;
    if (s.scene.boundary.type == BoundaryType::ThermalWall)
      j["Lambda"] = s.scene.boundary.temperature / (s.scene.mass * s.scene.gravity * s.scene.diameter);
  }
  if (const std::optional<bool> balanced = wall_force_balanced(s))
    j["wall_force_balanced"] = *balanced;
  else
    j["wall_force_balanced"] = nullptr;
  put_steady_state(j, s.steady);
  put_keys(j, s, kRunValues, s.scene.dimension);
  j["energy_residual"] = s.energy_residual;
  j["snap_energy"] = s.tallies.snap_energy;
  j["min_separation"] = s.min_separation;
  j["min_wall_clearance"] = s.min_wall_clearance;
  j["max_height"] = s.max_height;
  j["position_resolution"] = s.position_resolution();
  if (s.plate) {
    const PlateSummary& p = *s.plate;
    j["Gamma"] = s.scene.boundary.Gamma;
    put_keys(j, p, kRunPlateEstimates, s.scene.dimension);
    put_keys(j, p, kRunPlateValues, s.scene.dimension);
  }
  if (s.profile) {
    j["profile"] = s.profile->to_json(s.scene);
    j["snapshot"] = snapshot_json(s.final_x, s.final_y, s.final_z, s.scene);
  }
  return j;
}

}  // namespace granular_langevin::core
