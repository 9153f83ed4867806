// Bad input a user can fix: a parameter, an option or a file's field out of its allowed range.
// The message names the field and the range; tools exit 2 on it, nodes refuse to start.
#pragma once

#include <stdexcept>

namespace granular_langevin::core {

struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace granular_langevin::core
