// Scene: everything that defines one run, validated once at load time.
//
// Units: the scene chooses mass m, diameter d and gravity g (defaults 1); every other value is
// in those units (time in sqrt(d/g) when d = g = 1). Bad input throws SceneError naming the key
// and the allowed range, so no engine is ever built from an invalid scene.
#pragma once

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "granular_langevin/core/platform/config_error.hpp"

namespace granular_langevin::core {

// A scene (file, message or keys) that does not validate: one kind of configuration error.
struct SceneError : ConfigError {
  using ConfigError::ConfigError;
};

// PeriodicBox: 3D only, z periodic too, no gravity and no bottom: the elastic hard-sphere fluid
// whose pressure and collision rate check the engine against its equations of state.
enum class BoundaryType { VibratingPlate, ThermalWall, Floor, PeriodicBox };

// Positions carry round-off of a few ulps of the largest coordinate (overlaps of 1.5e-5 d were
// seen at heights ~1e11 d; RunSummary's position_resolution counts 64 ulps). At this many d,
// 64 ulps are 1e-2 d: beyond it contacts are not resolved (a 2D plate at Gamma = 1e7 reached
// 2e15 d and ran on with disks overlapping by 0.9 d). Scenes whose own length scales (Lambda d,
// A0, L) exceed it are refused; an engine that launches a particle above it stops
// (StopReason::ResolutionLost). [dimensionless: a length in d]
constexpr double kResolvedHeight = 1e-2 / (64.0 * std::numeric_limits<double>::epsilon());
// What every message about that limit says of the positions beyond it.
constexpr const char* kBeyondResolvedHeight = "double positions resolve a contact worse than 1e-2 d";

// The scene's unit scales (mass, diameter, gravity) lie in [kLeastUnit, kLargestUnit], so that
// the analysis's products of them stay finite. [in the user's units]
constexpr double kLeastUnit = 1e-30;
constexpr double kLargestUnit = 1e30;
// The largest seed: every integer up to it is exact in the double YAML reads it as.
constexpr long long kMaxSeed = 1LL << 53;
// The coldest thermal wall, as Lambda = k T0 / (m g d). [dimensionless]
constexpr double kLeastLambda = 1e-6;
// The densest periodic box a scene may ask for (the fluid freezes above 0.494; the start is an
// FCC lattice, which may refuse a box whose shape fits it worse). [dimensionless]
constexpr double kMaxPackingFraction = 0.55;

const char* to_string(BoundaryType type);

struct BoundarySpec {
  BoundaryType type = BoundaryType::Floor;
  // vibrating_plate: z0(t) = amplitude * sin(omega * t); Gamma = amplitude * omega^2 / g.
  double Gamma = 0.0;      // dimensionless peak plate acceleration over g
  double amplitude = 0.0;  // A0 [length]
  double omega = 0.0;      // angular frequency [rad / time]
  // vibrating_plate and floor: normal restitution of particle-wall impacts (e_w).
  double restitution = 1.0;  // dimensionless, (0, 1]
  // thermal_wall: k_B T0 of the wall [energy]; Lambda = k_B T0 / (m g d) is the same thing.
  double temperature = 0.0;
  // periodic_box: its height L_z (scene key height, or packing_fraction with the base) [length].
  double height = 0.0;

  double period() const;  // plate period 2 pi / omega [time]; 0 without a plate
};

struct Scene {
  int dimension = 1;  // 1: rods in a column; 2: disks, periodic in x; 3: spheres, periodic in x and y
  long N = 0;
  double restitution = 1.0;  // pair normal restitution r, (0, 1]
  double duration = 0.0;     // simulated time that is averaged over, after warm-up [time]
  double warmup = 0.0;       // simulated time discarded before averaging [time]
  std::uint64_t seed = 1;
  double mass = 1.0;      // m [mass]
  double diameter = 1.0;  // d [length]
  double gravity = 1.0;   // g [length / time^2]
  double width = 0.0;     // 2D, 3D: periodic width L (L_x) [length] (scene key width, or L_hat = L/d)
  double depth = 0.0;     // 3D: periodic depth L_y [length] (scene key depth, or L_hat)
  BoundarySpec boundary;
  double initial_temperature = 0.0;  // k_B T of the initial Maxwellian [energy]; 0 = derived
  double tc = 0.0;                   // TC-model duration t_c [time]; 0 = off (plain inelastic)
  long long max_events = 0;          // hard stop after this many events; 0 = none
  double max_wall_seconds = 0.0;     // hard stop after this wall time [s]; 0 = none
  int blocks = 32;                   // batch-means blocks for standard errors
  // Spacing of the streamed COM samples [time]; 0 = default (8 per plate period, or c/g/20
  // with c from the initial temperature). Used by the sample stream, not by batch averages.
  double sample_interval = 0.0;
};

// Parse and validate. `source` names the input in messages (a file path, "<string>").
Scene load_scene_yaml(const std::string& yaml_text, const std::string& source = "<string>");
Scene load_scene_file(const std::string& path);
// The text of a scene file; throws SceneError for a path that is not a regular file of at most
// kMaxSceneBytes.
constexpr long kMaxSceneBytes = 1 << 20;  // [bytes]
std::string read_scene_text(const std::string& path);

// The scene as YAML that load_scene_yaml reads back to the same scene (every key written, the
// plate as Gamma and omega). Travels with the stream (the node's latched scene topic, bags).
std::string scene_to_yaml(const Scene& scene);

}  // namespace granular_langevin::core
