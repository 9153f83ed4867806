// A measured value and its standard error: the one shape every estimate is reported in.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

namespace granular_langevin::core {

struct Estimate {
  double value = 0.0;
  double error = 0.0;  // standard error (batch means, lag-1 corrected; NaN with fewer than two blocks)
};

// j[key] = value and j[key + "_err"] = its standard error: every estimate in every JSON.
inline void put_estimate(nlohmann::json& j, const std::string& key, const Estimate& e) {
  j[key] = e.value;
  j[key + "_err"] = e.error;
}

}  // namespace granular_langevin::core
