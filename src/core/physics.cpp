#include "granular_langevin/core/physics.hpp"

#include <cmath>

namespace granular_langevin::core {

double bromberg_meerson_lambda(const Scene& s) {
  return 0.5 * std::sqrt(M_PI) * (double(s.N) * s.diameter / s.width) * std::sqrt(1.0 - s.restitution * s.restitution);
}

}  // namespace granular_langevin::core
