#include "granular_langevin/core/live/knobs.hpp"

namespace granular_langevin::core {

PhysicsKnobs knobs_of(const Scene& scene) {
  PhysicsKnobs k;
  k.restitution = scene.restitution;
  if (scene.boundary.type == BoundaryType::VibratingPlate)
    k.Gamma = scene.boundary.Gamma, k.omega = scene.boundary.omega;
  if (scene.boundary.type == BoundaryType::ThermalWall)
    k.Lambda = scene.boundary.temperature / (scene.mass * scene.gravity * scene.diameter);
  return k;
}

std::optional<Scene> retuned(const Scene& scene, const PhysicsKnobs& knobs, const std::string& where) {
  Scene s = scene;
  s.restitution = knobs.restitution;
  if (s.boundary.type == BoundaryType::VibratingPlate) {
    s.boundary.Gamma = knobs.Gamma, s.boundary.omega = knobs.omega;
    s.boundary.amplitude = knobs.Gamma * s.gravity / (knobs.omega * knobs.omega);
  }
  if (s.boundary.type == BoundaryType::ThermalWall)
    s.boundary.temperature = knobs.Lambda * s.mass * s.gravity * s.diameter;
  const std::string yaml = scene_to_yaml(s);
  if (yaml == scene_to_yaml(scene)) return std::nullopt;
  return load_scene_yaml(yaml, where);  // the scene file's one validator, on the whole scene as it would run
}

}  // namespace granular_langevin::core
