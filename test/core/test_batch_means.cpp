// Batch-means errors against the exact variance of the mean of an AR(1) series (unit variance,
// x_t = phi x_{t-1} + sqrt(1 - phi^2) e_t): independent samples, and correlation times from an
// eighth of a block to a whole block, where plain batch means report too small an error.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "granular_langevin/core/engine/random.hpp"
#include "granular_langevin/core/measure/batch_means.hpp"

namespace core = granular_langevin::core;

namespace {

// Exact Var(mean of n samples) of the stationary AR(1) above.
double ar1_var_of_mean(double phi, std::size_t n) {
  const double N = double(n);
  return ((1.0 + phi) / (1.0 - phi) - 2.0 * phi * (1.0 - std::pow(phi, N)) / (N * (1.0 - phi) * (1.0 - phi))) / N;
}

struct Coverage {
  double corrected, plain;  // mean reported variance over the exact one
};

Coverage coverage(double phi, std::size_t blocks, std::size_t per_block, int replicas) {
  core::Rng rng = core::make_rng(42, 3);
  const std::size_t n = blocks * per_block;
  double sum_corrected = 0.0, sum_plain = 0.0;
  const double kick = std::sqrt(1.0 - phi * phi);
  std::vector<double> means(blocks);
  for (int r = 0; r < replicas; ++r) {
    double x = core::standard_normal(rng);  // a fresh stationary start
    for (std::size_t b = 0; b < blocks; ++b) {
      double s = 0.0;
      for (std::size_t j = 0; j < per_block; ++j) {
        s += x;
        x = phi * x + kick * core::standard_normal(rng);
      }
      means[b] = s / double(per_block);
    }
    const core::BatchMeansError e = core::batch_means_error(means);
    sum_corrected += e.error * e.error;
    double m = 0.0, ss = 0.0;
    for (double v : means) m += v / double(blocks);
    for (double v : means) ss += (v - m) * (v - m);
    sum_plain += ss / double(blocks - 1) / double(blocks);
  }
  const double exact = ar1_var_of_mean(phi, n);
  return {sum_corrected / replicas / exact, sum_plain / replicas / exact};
}

}  // namespace

TEST(BatchMeans, ErrorsMatchTheExactVarianceOfTheMeanOfAnAr1Series) {
  const std::size_t blocks = 32, per_block = 256;
  for (const double tau : {0.0, 32.0, 64.0, 128.0, 256.0}) {  // correlation time [samples]
    const double phi = tau > 0.0 ? std::exp(-1.0 / tau) : 0.0;
    const Coverage c = coverage(phi, blocks, per_block, 1500);
    // Measured: corrected 1.14, 1.08, 1.06, 1.09, 1.16; plain 1.00, 0.88, 0.75, 0.56, 0.36. The
    // correction errs on the safe side (its rho is never negative) by at most ~8 % in the error.
    EXPECT_GT(c.corrected, 0.9) << "tau = " << tau;
    EXPECT_LT(c.corrected, 1.3) << "tau = " << tau;
    if (tau >= 128.0) {
      EXPECT_LT(c.plain, 0.65) << "tau = " << tau << ": the case needs the correction";
    }
  }
}

TEST(BatchMeans, FewerThanTwoBlocksHaveNoError) {
  EXPECT_TRUE(std::isnan(core::batch_means_error({}).error));
  EXPECT_TRUE(std::isnan(core::batch_means_error({1.0}).error));
  EXPECT_EQ(core::batch_means_error({2.0, 2.0, 2.0}).error, 0.0);
}
