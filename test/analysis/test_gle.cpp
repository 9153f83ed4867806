// The generalised Langevin equation (gle.hpp) against exact results: its sampled PSD is the sum
// of its autocovariances, a record of the Markovian model has no memory to find, and records of
// the GLE itself are fitted with honest errors and tell it from the Markovian model.
#include <gtest/gtest.h>

#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>
#include <vector>

#include "../core/test_support.hpp"
#include "granular_langevin/analysis/gle.hpp"
#include "granular_langevin/analysis/partial.hpp"
#include "granular_langevin/analysis/periodogram.hpp"

namespace an = granular_langevin::analysis;
namespace core = granular_langevin::core;
using core::testing::for_replicas;

namespace {
// A resonance over a slow memory, as the Fig. 3 COM's spectrum looks (units c = g = 1).
const an::GleParams kMemory{1.5, 0.6, 1.2, 4.0, 1.5, 0.0};
an::GleParams with_fdt2(an::GleParams p) {
  p.B = p.A * p.gamma1 / (p.gamma0 * p.tau * p.tau);
  return p;
}

// Each log-parameter's replicas: errors honest against their scatter, and the mean within
// `bias_errors` mean errors of the truth.
void expect_calibrated(const std::vector<std::vector<core::Estimate>>& runs, const double* truth,
                       const char* const* names, double bias_errors) {
  for (std::size_t a = 0; a < runs.size(); ++a) {
    const double replicas = double(runs[a].size());
    double mean = 0.0, err = 0.0;
    for (const core::Estimate& e : runs[a]) mean += e.value / replicas, err += e.error / replicas;
    std::printf("%-9s truth %.4f mean %.4f error %.4f error/scatter %.3f\n", names[a], truth[a], mean, err,
                core::testing::error_over_scatter(runs[a]));
    core::testing::expect_honest_errors(runs[a], names[a]);
    EXPECT_LT(std::abs(mean - truth[a]), bias_errors * err) << names[a];
  }
}
}  // namespace

// S(w) = dt sum_k C(k dt) e^{-i w k dt}, C(k dt) = [Phi^k C]_zz: summed directly to convergence.
TEST(Gle, SampledPsdIsTheSumOfTheAutocovariances) {
  const an::GleParams p = with_fdt2(kMemory);
  const double dt = 0.1;
  const Eigen::Matrix3d Phi = (an::gle_drift(p) * dt).exp(), C = an::gle_stationary_covariance(p);
  // The Lyapunov equation holds.
  const Eigen::Matrix3d M = an::gle_drift(p);
  Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
  Q(1, 1) = p.A, Q(2, 2) = p.B;
  EXPECT_LT((M * C + C * M.transpose() + Q).cwiseAbs().maxCoeff(), 1e-12);
  const an::GlePsd S(p, dt);
  for (const double w : {0.05, 0.5, 1.5, 4.0, 30.0}) {
    double sum = C(0, 0);
    Eigen::Matrix3d power = Eigen::Matrix3d::Identity();
    for (int k = 1; k < 20000; ++k) {
      power = power * Phi;
      sum += 2.0 * (power * C)(0, 0) * std::cos(w * k * dt);
    }
    EXPECT_NEAR(S(w), dt * sum, 1e-9 * std::abs(dt * sum)) << "w = " << w;
  }
  // Without memory it is the Langevin model's.
  const an::GleParams markov{1.5, 0.8, 0.0, 1.0, 1.6, 0.0};
  const an::AliasedPsd L({0.8, 1.5, 1.6}, dt, 0);
  for (const double w : {0.05, 1.5, 30.0}) EXPECT_NEAR(an::GlePsd(markov, dt)(w), L(w), 1e-10 * L(w));
}

// Exact GLE records: their variance of Z is the stationary one, the fit's errors are the scatter,
// and the likelihood ratio rejects the Markovian model; exact Langevin records do not.
TEST(Gle, FitsOfExactRecordsAreHonestAndTheLikelihoodRatioFindsTheMemory) {
  const double dt = 0.1, lo = 0.05, hi = 8.0;
  const std::size_t n = 1 << 17;
  const an::GleParams truth = with_fdt2(kMemory);
  const int replicas = 30;
  const std::vector<an::GleComparison> fits = for_replicas(replicas, [&](int k) {
    const an::SyntheticRecord r = an::simulate_gle(truth, dt, n, 300 + std::uint64_t(k));
    return an::compare_gle(an::periodogram(r.Z.data(), n, dt), {}, lo, hi, {1.0, 1.5, 2.0});
  });
  const double t[5] = {std::log(truth.Omega), std::log(truth.gamma0), std::log(truth.gamma1), std::log(truth.tau),
                       std::log(truth.A)};
  std::vector<std::vector<core::Estimate>> runs(5);
  int rejected = 0;
  for (const an::GleComparison& c : fits) {
    ASSERT_TRUE(c.gle.ok) << c.gle.message;
    rejected += c.lr_p_value < 1e-3;
    for (int a = 0; a < 5; ++a) runs[a].push_back({c.gle.theta(a), std::sqrt(c.gle.cov(a, a))});
  }
  const char* names[5] = {"ln Omega", "ln gamma0", "ln gamma1", "ln tau", "ln A"};
  expect_calibrated(runs, t, names, 4.0 / std::sqrt(double(replicas)));
  EXPECT_EQ(rejected, replicas);
  const std::vector<an::GleComparison> nulls = for_replicas(replicas, [&](int k) {
    const an::SyntheticRecord r = an::simulate_langevin({0.8, 1.5, 1.6}, dt, n, 700 + std::uint64_t(k));
    return an::compare_gle(an::periodogram(r.Z.data(), n, dt), {}, lo, hi, {1.0, 1.5, 2.0});
  });
  int kept = 0;
  for (const an::GleComparison& c : nulls) kept += c.lr_p_value >= 1e-3;
  EXPECT_GE(kept, replicas - 1);
}

// The finite-record form is the mean periodogram: against the Langevin model's own (no memory)
// and, with memory, the Fejer-weighted sum of the autocovariances.
TEST(Gle, FiniteRecordPsdIsTheExpectedPeriodogram) {
  const double dt = 0.1;
  const std::size_t n = 512;
  const an::AliasedPsd L({0.8, 1.5, 1.6}, dt, n);
  const an::GleParams markov{1.5, 0.8, 0.0, 1.0, 1.6, 0.0};
  const an::GleParams p = with_fdt2(kMemory);
  const Eigen::Matrix3d Phi = (an::gle_drift(p) * dt).exp(), C = an::gle_stationary_covariance(p);
  for (const std::size_t k : {1u, 3u, 40u, 200u}) {
    const double w = 2.0 * M_PI * double(k) / (double(n) * dt);
    EXPECT_NEAR(an::GlePsd(markov, dt, n)(w), L(w), 1e-9 * L(w)) << k;
    double sum = C(0, 0);
    Eigen::Matrix3d power = Eigen::Matrix3d::Identity();
    for (std::size_t j = 1; j < n; ++j) {
      power = power * Phi;
      sum += 2.0 * (1.0 - double(j) / double(n)) * (power * C)(0, 0) * std::cos(w * double(j) * dt);
    }
    EXPECT_NEAR(an::GlePsd(p, dt, n)(w), dt * sum, 1e-9 * dt * sum) << k;
  }
}

// The partial spectrum (partial.hpp) on exact records of a COM driven by a white noise and by a
// slow coloured force it can see: the GLE embedding without memory (gamma1 = 0) and with Y's
// noise free, so that Y is an Ornstein-Uhlenbeck force, as the bed's kinetic energy is to the
// COM. The Markovian model of Z alone is rejected; the one of Z given Y is the oscillator's own,
// (Omega, gamma0, A), with honest errors.
TEST(Partial, TheLangevinFitOfZGivenTheSlowForceIsTheOscillatorsOwn) {
  const double dt = 0.05, lo = 0.2, hi = 8.0;
  const std::size_t segment = 4096, m = 32, n = segment * m;
  const an::GleParams truth{1.5, 2.0, 0.0, 4.0, 1.0, 3.0 / 16.0};  // the force's share at w -> 0: 3 A
  const int replicas = 60;
  struct Both {
    an::PartialFit partial;
    double markov_p;
  };
  const std::vector<Both> fits = for_replicas(replicas, [&](int k) {
    const an::SyntheticRecord r = an::simulate_gle(truth, dt, n, 900 + std::uint64_t(k));
    const an::Periodogram p = an::averaged_periodogram(r.Z.data(), n, dt, int(m), false, nullptr, r.Y.data());
    const an::LangevinParams start{1.5, 1.5, 2.0};
    const an::GleComparison plain = an::compare_gle(p, {}, lo, hi, start);
    return Both{an::fit_partial(p, {}, lo, hi, start), plain.markov.gof_p_value};
  });
  // theta = ln(Omega, mu, A)
  const double t[3] = {std::log(truth.Omega), std::log(truth.gamma0), std::log(truth.A)};
  std::vector<std::vector<core::Estimate>> runs(3);
  int rejected = 0, model_rejects_partial = 0;
  for (const Both& b : fits) {
    ASSERT_TRUE(b.partial.fit.ok) << b.partial.message;
    EXPECT_EQ(b.partial.segments, int(m));
    rejected += b.markov_p < 1e-3;
    model_rejects_partial += b.partial.fit.gof_p_value < 1e-3;
    for (int a = 0; a < 3; ++a) runs[a].push_back({b.partial.fit.theta(a), std::sqrt(b.partial.fit.cov(a, a))});
  }
  const char* names[3] = {"ln Omega", "ln mu", "ln A"};
  // unbiased to within a quarter of an error, with the replicas' own uncertainty of the mean
  expect_calibrated(runs, t, names, 0.25 + 2.0 / std::sqrt(double(replicas)));
  std::printf("Markovian fit of Z rejected in %d of %d; the partial fit's gof rejects %d\n", rejected, replicas,
              model_rejects_partial);
  EXPECT_GE(rejected, replicas * 9 / 10);
  EXPECT_LE(model_rejects_partial, 2);
}

// Without a second channel, or with too few segments, there is no partial fit, and it says why.
TEST(Partial, NeedsTheSecondChannelAndEnoughSegments) {
  const an::SyntheticRecord r = an::simulate_gle({1.5, 2.0, 0.0, 4.0, 1.0, 0.2}, 0.05, 1 << 14, 5);
  const an::Periodogram none = an::averaged_periodogram(r.Z.data(), r.Z.size(), 0.05, 16);
  EXPECT_FALSE(an::fit_partial(none, {}, 0.2, 8.0, {1.5, 1.5, 1.0}).fit.ok);
  EXPECT_TRUE(an::partial_periodogram(none).P.empty());
  const an::Periodogram few = an::averaged_periodogram(r.Z.data(), r.Z.size(), 0.05, 4, false, nullptr, r.Y.data());
  const an::PartialFit f = an::fit_partial(few, {}, 0.2, 8.0, {1.5, 1.5, 1.0});
  EXPECT_FALSE(f.fit.ok);
  EXPECT_NE(f.message.find(">= 8 periodogram segments"), std::string::npos) << f.message;
  EXPECT_EQ(an::partial_periodogram(few).segments, 3);
}
