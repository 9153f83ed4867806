// Dimensionless numbers of a scene that the paper's figures are drawn against.
#pragma once

#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

// Bromberg-Livne-Meerson lambda = (sqrt(pi)/2) N_h sqrt(1 - r^2), N_h = N d / L (docs/physics.md
// section 2.2; 2D scenes).
double bromberg_meerson_lambda(const Scene& scene);
// The density inverts at the wall above this lambda (Bromberg, Livne and Meerson).
constexpr double kLambdaCritical = 1.0656859208;

}  // namespace granular_langevin::core
