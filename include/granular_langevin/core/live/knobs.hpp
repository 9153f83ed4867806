// The physics a user may turn while a scene streams (the simulator's knobs), in the paper's
// numbers: the restitution r; Gamma = A w^2 / g and w for a plate; Lambda = k T0 / (m g d) for a
// thermal wall. ROS-free: the node maps its dynamic_reconfigure configs onto these.
#pragma once

#include <optional>
#include <string>

#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

struct PhysicsKnobs {
  double restitution = 1.0;
  double Gamma = 0.0;   // plate: A w^2 / g [dimensionless]
  double omega = 0.0;   // plate: w [1/time]
  double Lambda = 0.0;  // thermal wall: k T0 / (m g d) [dimensionless]
};

PhysicsKnobs knobs_of(const Scene& scene);  // the knobs' values in force (the other boundaries' 0)
// The scene with the knobs' physics (the amplitude from Gamma and w, T0 from Lambda; the values
// a boundary does not have are ignored), validated as a scene file is, or nullopt if that is the
// physics already in force. Throws SceneError naming a bad value, `where` saying whose.
std::optional<Scene> retuned(const Scene& scene, const PhysicsKnobs& knobs, const std::string& where);

}  // namespace granular_langevin::core
