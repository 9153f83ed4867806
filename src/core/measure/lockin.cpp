#include "granular_langevin/core/measure/lockin.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "granular_langevin/core/measure/batch_means.hpp"

namespace granular_langevin::core {

LockinResponse lockin_response(double X, double Y, const std::vector<double>& block_X,
                               const std::vector<double>& block_Y, double A0) {
  const double R2 = X * X + Y * Y, R = std::sqrt(R2);
  const std::size_t B = std::min(block_X.size(), block_Y.size());
  std::vector<double> along(B), across(B);
  for (std::size_t b = 0; b < B; ++b) {
    along[b] = R > 0.0 ? (block_X[b] * X + block_Y[b] * Y) / R : block_X[b];
    across[b] = R > 0.0 ? (block_Y[b] * X - block_X[b] * Y) / R : block_Y[b];
  }
  LockinResponse out;
  out.zeta = {R / A0, batch_means_error(along).error / A0};
  out.theta = {std::atan2(Y, X),
               R > 0.0 ? batch_means_error(across).error / R : std::numeric_limits<double>::quiet_NaN()};
  const double sx = batch_means_error(block_X).error, sy = batch_means_error(block_Y).error;
  if (std::isnan(sx) || std::isnan(sy)) return out;  // fewer than 2 blocks: no errors, no bias
  out.noise = sx * sx + sy * sy;
  out.zeta.value = std::sqrt(std::max(0.0, R2 - out.noise)) / A0;
  return out;
}

}  // namespace granular_langevin::core
