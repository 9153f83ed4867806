#include "granular_langevin/core/measure/batch_means.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granular_langevin::core {

BatchMeansError batch_means_error(const std::vector<double>& blocks) {
  const std::size_t B = blocks.size();
  if (B < 2) return {std::numeric_limits<double>::quiet_NaN(), 0.0};
  double mean = 0.0;
  for (double x : blocks) mean += x;
  mean /= double(B);
  double ss = 0.0, lagged = 0.0;
  for (std::size_t b = 0; b < B; ++b) {
    const double d = blocks[b] - mean;
    ss += d * d;
    if (b + 1 < B) lagged += d * (blocks[b + 1] - mean);
  }
  const double rho = ss > 0.0 ? std::clamp(lagged / ss, 0.0, kMaxLag1) : 0.0;
  const double var_of_mean = ss / double(B - 1) / double(B) * (1.0 + rho) / (1.0 - rho);
  return {std::sqrt(var_of_mean), rho};
}

}  // namespace granular_langevin::core
