// Standard error of a time average from the means of consecutive blocks of the record (batch
// means), shared by the run summary (simulate, the simulator node) and the record analysis.
//
// Hand-written because it is one of the product's estimators. Plain batch means, s / sqrt(B),
// assume independent blocks. When the observable's correlation time is not short against a
// block (short runs; the slow energy fluctuations of a granular gas) neighbouring blocks are
// correlated and s / sqrt(B) is too small: 8 replicas of short Fig. 3 runs scattered 2x more
// than they reported (docs/error_vs_runtime.md). So the variance is scaled by (1 + rho) / (1 -
// rho), the factor for block means that follow an AR(1) with rho the lag-1 autocorrelation of
// the block means. rho is taken in [0, kMaxLag1]: a negative estimate is noise (its mean is
// -1/B for independent blocks), and a value near 1 means a trend no error bar describes.
#pragma once

#include <vector>

namespace granular_langevin::core {

constexpr double kMaxLag1 = 0.9;  // at most a factor sqrt(19) = 4.4 on the error

struct BatchMeansError {
  double error;  // NaN with fewer than two blocks
  double lag1;   // the lag-1 autocorrelation used, in [0, kMaxLag1]
};

// `blocks`: the block means, in time order.
BatchMeansError batch_means_error(const std::vector<double>& blocks);

}  // namespace granular_langevin::core
