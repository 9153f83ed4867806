// The analysis library against exact results: the aliased model PSD, Parseval, and the Whittle
// fit on exact synthetic Langevin records (docs/physics.md §6) in all damping regimes, with
// error bars checked against the scatter over replicas; lock-in with its bias correction.
#include <gtest/gtest.h>

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <complex>
#include <limits>
#include <thread>
#include <vector>

#include "../core/test_support.hpp"
#include "granular_langevin/analysis/gle.hpp"
#include "granular_langevin/analysis/langevin.hpp"
#include "granular_langevin/analysis/periodogram.hpp"
#include "granular_langevin/analysis/record_analysis.hpp"
#include "granular_langevin/analysis/whittle.hpp"

namespace an = granular_langevin::analysis;
namespace core = granular_langevin::core;
using core::testing::for_replicas;

namespace {

struct Regime {
  const char* name;
  double mu, Omega;
};
// Units c = g = 1, so these are mu-hat and Omega-hat; A = 2 mu (1D FDT with kT = m c^2 = 1).
const Regime kRegimes[] = {{"paper", 2.0, 1.5}, {"fig11", 0.6, 1.5}, {"critical", 3.0, 1.5}, {"overdamped", 8.0, 1.5}};

an::LangevinParams params(const Regime& r) { return {r.mu, r.Omega, 2.0 * r.mu}; }

// A record fitted as analyze_record fits it: moment start, end states, free fit in the band lo:hi.
an::WhittleFit fit_record(const an::SyntheticRecord& r, double dt, double lo, double hi, bool hann) {
  const std::size_t n = r.Z.size();
  double mz = 0.0, vz = 0.0, vv = 0.0;
  for (double z : r.Z) mz += z / double(n);
  for (std::size_t j = 0; j < n; ++j) vz += (r.Z[j] - mz) * (r.Z[j] - mz), vv += r.V[j] * r.V[j];
  const double Omega0 = std::sqrt(vv / vz);
  const an::Periodogram p = an::periodogram(r.Z.data(), an::fft_length(n - 1), dt, hann, r.V.data());
  an::WhittleOptions o;
  o.w_lo = lo, o.w_hi = hi;
  return an::whittle_fit(p, {}, o, {Omega0, Omega0, 2.0 * Omega0 * vv / double(n)});
}

an::WhittleFit fit_exact_record(const an::LangevinParams& truth, double dt, std::size_t n, std::uint64_t seed,
                                double lo, double hi, bool hann) {
  return fit_record(an::simulate_langevin(truth, dt, n, seed), dt, lo, hi, hann);
}

}  // namespace

TEST(LangevinModel, PropagatorIsTheMatrixExponentialInEveryRegime) {
  for (const Regime& r : kRegimes) {
    for (const double dt : {0.01, 0.1, 1.0}) {
      Eigen::Matrix2d Mx;
      Mx << 0.0, 1.0, -r.Omega * r.Omega, -r.mu;
      const Eigen::Matrix2d expm = (Mx * dt).exp();
      EXPECT_LT((an::propagator(params(r), dt) - expm).cwiseAbs().maxCoeff(), 1e-14) << r.name << dt;
    }
  }
  // 1e-9 off critical: the Taylor branch
  an::LangevinParams p{3.0, 1.5 * (1.0 + 1e-9), 6.0};
  Eigen::Matrix2d Mx;
  Mx << 0.0, 1.0, -p.Omega * p.Omega, -p.mu;
  EXPECT_LT((an::propagator(p, 0.1) - (Mx * 0.1).exp()).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(LangevinModel, AliasedPsdIsTheSumOverAliases) {
  const double dt = 0.5, ws = 2.0 * M_PI / dt;
  for (const Regime& r : kRegimes) {
    const an::AliasedPsd S(params(r), dt);
    for (const double w : {0.05, 0.7, 2.0, 5.0, 0.999 * M_PI / dt}) {
      double sum = 0.0;
      for (int j = -20000; j <= 20000; ++j) sum += an::continuous_psd(params(r), w + j * ws);
      EXPECT_NEAR(S(w), sum, 1e-9 * sum) << r.name << " w = " << w;
    }
  }
}

// The closed form against its definition, dt [C + 2 Re(B (1 - B)^-1 C)]_zz with B = Phi e^{-i w dt}
// as complex 2x2 matrices, from the lowest ordinate of a long record to Nyquist. Both subtract
// terms of size dt C_zz to get S, which near Nyquist is ~(dt Omega)^4 smaller, so they agree to
// 1e-10 relative or to the round-off of those terms (a few eps dt C_zz), whichever is larger.
TEST(LangevinModel, AliasedPsdClosedFormMatchesTheMatrixDefinition) {
  for (const double dt : {0.5, 0.1, 0.01}) {
    for (const Regime& r : kRegimes) {
      const an::AliasedPsd S(params(r), dt);
      const Eigen::Matrix2cd Phi = an::propagator(params(r), dt).cast<std::complex<double>>();
      const Eigen::Matrix2cd C = an::stationary_covariance(params(r)).cast<std::complex<double>>();
      for (const double w : {1e-4, 0.05, 0.7, 1.5, 2.0, 5.0, 0.999 * M_PI / dt}) {
        const Eigen::Matrix2cd B = Phi * std::polar(1.0, -w * dt);
        const Eigen::Matrix2cd R = B * (Eigen::Matrix2cd::Identity() - B).inverse() * C;
        const double expected = dt * (C(0, 0).real() + 2.0 * R(0, 0).real());
        const double roundoff = 64.0 * std::numeric_limits<double>::epsilon() * dt * C(0, 0).real();
        EXPECT_NEAR(S(w), expected, std::max(1e-10 * expected, roundoff)) << r.name << " dt = " << dt << " w = " << w;
      }
    }
  }
}

// The finite-record model against the exact expected periodogram at the Fourier frequencies,
// E[P_k] = dt sum_{|m| < n} (1 - |m| / n) gamma(m) e^{-i w_k m dt} with gamma(m) = [Phi^m C]_zz,
// in every regime, from records shorter than the correlation time to long ones.
TEST(LangevinModel, FiniteRecordPsdIsTheExpectedPeriodogram) {
  const double dt = 0.1;
  for (const Regime& r : kRegimes) {
    const Eigen::Matrix2d Phi = an::propagator(params(r), dt), C = an::stationary_covariance(params(r));
    for (const std::size_t n : {16ul, 100ul, 1000ul, 4096ul}) {
      std::vector<double> gamma(n);
      Eigen::Matrix2d power = Eigen::Matrix2d::Identity();
      for (std::size_t m = 0; m < n; ++m, power = power * Phi) gamma[m] = (power * C)(0, 0);
      const an::AliasedPsd S(params(r), dt, n);
      for (const std::size_t k : {1ul, 2ul, n / 7, n / 3, n / 2 - 1}) {
        const double w = 2.0 * M_PI * double(k) / (double(n) * dt);
        double expected = gamma[0];
        for (std::size_t m = 1; m < n; ++m)
          expected += 2.0 * (1.0 - double(m) / double(n)) * gamma[m] * std::cos(w * double(m) * dt);
        expected *= dt;
        const double roundoff = 64.0 * std::numeric_limits<double>::epsilon() * dt * C(0, 0) * double(n);
        EXPECT_NEAR(S(w), expected, std::max(1e-9 * expected, roundoff)) << r.name << " n = " << n << " k = " << k;
      }
    }
  }
}

TEST(Periodogram, ParsevalHoldsToRoundOff) {
  const an::SyntheticRecord rec = an::simulate_langevin(params(kRegimes[0]), 0.1, 4096, 3);
  const an::Periodogram p = an::periodogram(rec.Z.data(), rec.Z.size(), 0.1);
  double var = 0.0, mean = 0.0;
  for (double z : rec.Z) mean += z / rec.Z.size();
  for (double z : rec.Z) var += (z - mean) * (z - mean) / rec.Z.size();
  // Two-sided: Var = (dw / 2 pi) sum over k = 1 .. n-1 = (dw / 2 pi) (2 sum_{k<n/2} + P_{n/2}).
  const double dw = p.w[1];
  double s = 0.0;
  for (std::size_t k = 1; k < p.P.size() - 1; ++k) s += 2.0 * p.P[k];
  s += p.P.back();
  EXPECT_NEAR(s * dw / (2.0 * M_PI), var, 1e-12 * var);
}

namespace {
bool seven_smooth(std::size_t k) {
  for (std::size_t p : {2, 3, 5, 7})
    while (k > 1 && k % p == 0) k /= p;
  return k == 1;
}
}  // namespace

// fft_length against a brute force: the largest multiple_of x 7-smooth length <= n.
TEST(Periodogram, FftLengthIsTheLargestSmoothMultiple) {
  for (std::size_t m : {1, 7, 8, 11, 16, 20}) {
    for (std::size_t n = 0; n <= 3000; ++n) {
      std::size_t expected = 0;
      for (std::size_t L = n / m * m; L >= m && expected == 0; L -= m)
        if (seven_smooth(L / m)) expected = L;
      ASSERT_EQ(an::fft_length(n, m), expected) << "n = " << n << ", multiple_of = " << m;
    }
  }
  // Large primes, as a live record's length can be: cut by well under 1 %.
  for (std::size_t n : {4000037ul, 10000019ul, 1000000007ul}) {
    const std::size_t L = an::fft_length(n);
    EXPECT_TRUE(seven_smooth(L)) << n;
    EXPECT_LE(L, n);
    EXPECT_GT(double(L), 0.99 * double(n)) << n;
  }
  const std::size_t huge = std::numeric_limits<std::size_t>::max();
  EXPECT_TRUE(seven_smooth(an::fft_length(huge)));  // no overflow, no endless loop
  EXPECT_EQ(an::fft_length(5, 0), 0u);
}

// A record of a prime number of samples: the moments use every sample, the periodogram an
// FFT-friendly stretch of them (whole plate periods on a plate), and the fit is still right.
TEST(RecordAnalysis, PrimeLengthRecordsUseEverySampleAndAFastSpectrum) {
  const double dt = 0.1;
  const std::size_t n = 65537;  // prime
  const an::SyntheticRecord r = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, 901);
  core::Scene s = core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: thermal_wall, temperature: 0.5}\n");
  for (std::size_t length : {std::size_t(0), std::size_t(20011)}) {  // automatic, and a prime given
    an::AnalysisOptions o;
    o.segment_length = length;
    an::SampleRecord rec;
    rec.set_scene(s);
    rec.configure(o);
    ASSERT_TRUE(rec.append_com(0, 0.0, dt, r.Z, r.V, std::vector<double>(n, 0.5)));
    const an::RecordAnalysis a = an::analyze_record(rec, o);
    ASSERT_TRUE(a.ok) << a.message;
    EXPECT_EQ(a.samples, n);
    EXPECT_TRUE(seven_smooth(a.spectrum.n)) << a.spectrum.n;
    const std::size_t segments = (n - 1) / a.spectrum.n;
    EXPECT_EQ(std::size_t(a.spectrum.segments), segments);
    if (length > 0) {
      EXPECT_GT(double(a.spectrum.n), 0.98 * double(length));
    }
    double mean = 0.0;
    for (double z : r.Z) mean += z / double(n);
    EXPECT_NEAR(a.Z_mean.value, mean, 1e-12);  // all n samples
    const an::BandFit& f = a.fits.front();
    EXPECT_LT(std::abs(f.mu_hat.value - 2.0), 4 * f.mu_hat.error);
    EXPECT_LT(std::abs(f.omega_hat.value - 1.5), 4 * f.omega_hat.error);
    EXPECT_EQ(an::to_json(a)["spectrum_samples"], a.spectrum.n * segments);
  }
  // On a plate with 13 samples per period (a prime): segments stay whole periods.
  core::Scene plate = core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 0.99\nduration: 1\n"
      "boundary: {type: vibrating_plate, amplitude: 0.05, omega: 3.0}\n");
  const double dt_p = 2.0 * M_PI / 3.0 / 13.0;
  an::SampleRecord pr;
  pr.set_scene(plate);
  std::vector<double> ph(n), work(n);
  for (std::size_t j = 0; j < n; ++j) ph[j] = std::fmod(3.0 * double(j) * dt_p, 2.0 * M_PI), work[j] = 0.0;
  ASSERT_TRUE(pr.append_com(0, 0.0, dt_p, r.Z, r.V, std::vector<double>(n, 0.5)));
  ASSERT_TRUE(pr.append_plate(0, ph, work));
  const an::RecordAnalysis a = an::analyze_record(pr, an::AnalysisOptions{});
  EXPECT_EQ(a.samples, n);
  EXPECT_EQ(a.spectrum.n % 13, 0u);
  EXPECT_TRUE(seven_smooth(a.spectrum.n / 13)) << a.spectrum.n;
}

// Whittle fits of exact synthetic records: within 4 sigma of the truth, and the reported sigma
// within 25 % of the scatter over replicas (T-hat = 3277, dt-hat = 0.1, band w-hat <= 8).
TEST(WhittleFit, RecoversTheParametersWithHonestErrorBarsInEveryRegime) {
  const double dt = 0.1;
  const std::size_t n = 1 << 15;
  const int replicas = 40;
  for (const Regime& r : kRegimes) {
    double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0}, reported[3] = {0, 0, 0};
    int inside = 0;
    const std::vector<an::WhittleFit> fits = for_replicas(replicas, [&](int k) {
      const an::SyntheticRecord rec = an::simulate_langevin(params(r), dt, n, 100 + k);
      an::WhittleOptions o;
      o.w_lo = 0.0, o.w_hi = 8.0;
      return an::whittle_fit(an::periodogram(rec.Z.data(), n, dt), {}, o, {1.0, 1.0, 1.0});
    });
    for (const an::WhittleFit& f : fits) {
      ASSERT_TRUE(f.ok) << r.name << ": " << f.message;
      const double v[3] = {f.params.mu, f.params.Omega, f.params.A};
      const double e[3] = {f.mu_err, f.Omega_err, f.A_err};
      const double truth[3] = {r.mu, r.Omega, 2.0 * r.mu};
      bool ok = true;
      for (int a = 0; a < 3; ++a) {
        s[a] += v[a], s2[a] += v[a] * v[a], reported[a] += e[a] / replicas;
        ok &= std::abs(v[a] - truth[a]) < 4.0 * e[a];
      }
      inside += ok;
    }
    EXPECT_GE(inside, replicas - 2) << r.name;  // 4 sigma: essentially all
    const double truth[3] = {r.mu, r.Omega, 2.0 * r.mu};
    for (int a = 0; a < 3; ++a) {
      const double mean = s[a] / replicas;
      const double scatter = std::sqrt((s2[a] / replicas - mean * mean) * replicas / (replicas - 1));
      EXPECT_NEAR(reported[a], scatter, 0.25 * scatter) << r.name << " parameter " << a;
      EXPECT_LT(std::abs(mean - truth[a]), 4.0 * scatter / std::sqrt(replicas)) << r.name << " bias " << a;
    }
  }
}

// The goodness of fit: chi^2 per degree of freedom near 1 on records of the model itself, in
// every damping regime, and far above 1 on a spectrum with a second resonance that the fit
// still calls ok (its parameters are identifiable; the model is wrong).
TEST(WhittleFit, GoodnessOfFitIsOneForTheModelAndLargeWhenTheModelIsWrong) {
  const double dt = 0.1;
  const std::size_t n = 1 << 15;
  an::WhittleOptions o;
  o.w_lo = 0.0, o.w_hi = 8.0;
  for (const Regime& r : kRegimes) {
    const int replicas = 40;
    double sum = 0.0, worst = 0.0;
    const std::vector<an::WhittleFit> fits = for_replicas(replicas, [&](int k) {
      const an::SyntheticRecord rec = an::simulate_langevin(params(r), dt, n, 4000 + k);
      return an::whittle_fit(an::periodogram(rec.Z.data(), n, dt), {}, o, {1.0, 1.0, 1.0});
    });
    for (const an::WhittleFit& f : fits) {
      ASSERT_TRUE(f.ok) << r.name << ": " << f.message;
      sum += f.gof_chi2_per_dof;
      worst = std::max(worst, f.gof_chi2_per_dof);
    }
    // Measured: means 1.14-1.24, worst 2.97-3.47 (the Whittle fit does not minimise chi^2, so
    // its 3 parameters take less than 3 of the 10 groups' degrees of freedom: between 10 / 10
    // and 10 / 7).
    EXPECT_NEAR(sum / replicas, 1.15, 0.3) << r.name;
    EXPECT_LT(worst, 5.0) << r.name;
  }
  for (int k = 0; k < 5; ++k) {
    const an::SyntheticRecord a = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, 4100 + k);
    const an::SyntheticRecord b = an::simulate_langevin({0.2, 4.0, 0.4}, dt, n, 4200 + k);  // a sharp peak at 4
    std::vector<double> z(n);
    for (std::size_t j = 0; j < n; ++j) z[j] = a.Z[j] + b.Z[j];
    const an::WhittleFit f = an::whittle_fit(an::periodogram(z.data(), n, dt), {}, o, {1.0, 1.0, 1.0});
    EXPECT_TRUE(f.ok) << f.message;
    EXPECT_GT(f.gof_chi2_per_dof, 20.0) << "replica " << k;  // measured: 56-61
  }
}

// The record pipeline on a synthetic record with a drive: lock-in zeta and theta within their
// errors after the bias correction, the fits in scaled units, the FDR ratio 1.
TEST(RecordAnalysis, RecoversDriveResponseAndLangevinParameters) {
  core::Scene s = core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 0.99\nduration: 1\n"
      "boundary: {type: vibrating_plate, amplitude: 0.05, omega: 3.0}\n");
  const double period = 2.0 * M_PI / 3.0, dt = period / 16.0;
  const std::size_t n = 16 * 8000;
  const double zeta = 0.8, theta = -0.6, A0 = 0.05;
  int zeta_ok = 0, fit_ok = 0, ratio_ok = 0, model_ok = 0;
  const int replicas = 10;
  for (int k = 0; k < replicas; ++k) {
    const an::SyntheticRecord rec = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, 500 + k);
    an::SampleRecord r;
    r.set_scene(s);
    std::vector<double> Z(n), V(n), EK(n, 0.5), ph(n), work(n);
    for (std::size_t j = 0; j < n; ++j) {
      const double t = double(j) * dt;
      ph[j] = std::fmod(3.0 * t, 2.0 * M_PI);
      Z[j] = 10.0 + rec.Z[j] + A0 * zeta * std::sin(3.0 * t + theta);
      V[j] = rec.V[j];
      work[j] = 0.25 * t;
    }
    ASSERT_TRUE(r.append_com(0, 0.0, dt, Z, V, EK));
    ASSERT_TRUE(r.append_plate(0, ph, work));
    const an::RecordAnalysis a = an::analyze_record(r, an::AnalysisOptions{});
    ASSERT_TRUE(a.ok) << a.message;
    ASSERT_TRUE(a.plate.has_value());
    EXPECT_NEAR(a.c, 1.0, 1e-12);
    EXPECT_NEAR(a.plate->P_b.value, 0.25, 1e-9);
    zeta_ok += std::abs(a.plate->zeta.value - zeta) < 4.0 * a.plate->zeta.error &&
               std::abs(a.plate->theta.value - theta) < 4.0 * a.plate->theta.error;
    // K_CM / E_K: M <V^2> / (2 E_K) = A / (2 mu) = 1 here (E_K = 0.5, M = 1); the drive's
    // share is in Z, not V. The model: 1 + N m (A0 zeta w)^2 / (4 E_K) = 1.0072.
    const core::Estimate& ratio = a.plate->K_CM_over_E_K;
    ratio_ok += std::abs(ratio.value - 1.0) < 4.0 * ratio.error;
    const double excess = std::pow(A0 * zeta * 3.0, 2) / 2.0;
    const core::Estimate& model = a.plate->K_CM_over_E_K_model;
    model_ok += std::abs(model.value - 1.0 - excess) < 4.0 * model.error;
    // E_K is exact here, so the error is all zeta's: relative 2 sigma_zeta / zeta of the excess.
    EXPECT_NEAR(model.error / (model.value - 1.0), 2.0 * a.plate->zeta.error / a.plate->zeta.value, 1e-9);
    const an::BandFit& f = a.fits.front();
    fit_ok += std::abs(f.mu_hat.value - 2.0) < 4.0 * f.mu_hat.error &&
              std::abs(f.omega_hat.value - 1.5) < 4.0 * f.omega_hat.error &&
              std::abs(f.fdr_ratio.value - 1.0) < 4.0 * f.fdr_ratio.error;
    EXPECT_EQ(a.fits.size(), 2u);
  }
  EXPECT_GE(zeta_ok, replicas - 1);
  EXPECT_GE(fit_ok, replicas - 1);
  EXPECT_GE(ratio_ok, replicas - 1);
  EXPECT_GE(model_ok, replicas - 1);
}

TEST(RecordAnalysis, ATooShortRecordSaysHowLongARunItNeeds) {
  // 40 samples on a thermal wall; 68 on a plate at 10 per period (whole periods: 60; 70 needed).
  const double dt = 0.5;
  an::SampleRecord wall;
  wall.set_scene(core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: thermal_wall, temperature: 0.5}\n"));
  ASSERT_TRUE(wall.append_com(0, 0.0, dt, std::vector<double>(40, 1.0), std::vector<double>(40, 0.0),
                              std::vector<double>(40, 0.5)));
  const an::RecordAnalysis a = an::analyze_record(wall, an::AnalysisOptions{});
  EXPECT_FALSE(a.ok);
  EXPECT_EQ(a.message, "fewer than 64 samples: 40, one every 0.5 time units (64 need a duration of at least 31.5)");

  an::SampleRecord plate;
  plate.set_scene(core::load_scene_yaml(
      "dimension: 1\nN: 10\nrestitution: 0.9\nduration: 1\nboundary: {type: vibrating_plate, Gamma: 10, omega: 1}\n"));
  const double pdt = 2.0 * M_PI / 10.0;
  const std::vector<double> x(68, 0.0);
  ASSERT_TRUE(plate.append_com(0, 0.0, pdt, x, x, x));
  ASSERT_TRUE(plate.append_plate(0, x, x));
  const an::RecordAnalysis b = an::analyze_record(plate, an::AnalysisOptions{});
  EXPECT_FALSE(b.ok);
  EXPECT_NE(b.message.find("fewer than 64 samples in whole plate periods: 60, one every 0.628"), std::string::npos)
      << b.message;
  EXPECT_NE(b.message.find("(70 need a duration of at least 43.3"), std::string::npos) << b.message;
}

TEST(RecordAnalysis, ADriveWithoutFluctuationsIsNotFittedAsADampingRegime) {
  // Rods riding the plate (1D, e_w < 1, Gamma < 1): the COM is the plate's sinusoid and nothing
  // else, so every band holds round-off. The analysis must say that, not offer a fit or blame
  // overdamping ("not separately identifiable ... widen the band past mu", as it used to).
  core::Scene s = core::load_scene_yaml(
      "dimension: 1\nN: 10\nrestitution: 0.9\nduration: 1\n"
      "boundary: {type: vibrating_plate, Gamma: 0.5, omega: 1, restitution: 0.5}\n");
  const double A0 = 0.5, dt = M_PI / 4.0;
  const std::size_t n = 8 * 4096;
  std::vector<double> Z(n), V(n), EK(n), ph(n), work(n, 0.0);
  for (std::size_t j = 0; j < n; ++j) {
    const double t = double(j) * dt;
    Z[j] = 5.0 + A0 * std::sin(t), V[j] = A0 * std::cos(t);
    EK[j] = 0.5 * V[j] * V[j];
    ph[j] = std::fmod(t, 2.0 * M_PI);
  }
  an::SampleRecord r;
  r.set_scene(s);
  ASSERT_TRUE(r.append_com(0, 0.0, dt, Z, V, EK));
  ASSERT_TRUE(r.append_plate(0, ph, work));
  const an::RecordAnalysis a = an::analyze_record(r, an::AnalysisOptions{});
  EXPECT_FALSE(a.ok);
  EXPECT_NE(a.message.find("no fluctuation in this band"), std::string::npos) << a.message;
  for (const an::BandFit& f : a.fits) EXPECT_FALSE(f.free.ok || f.fdt.ok);
  ASSERT_TRUE(a.plate.has_value());
  // The response is still measured: the plate's own, to the O(1/n) end term of a lock-in by parts
  // over n - 1 sample intervals, one short of whole periods.
  EXPECT_NEAR(a.plate->zeta.value, 1.0, 2.0 / double(n));
}

TEST(SampleRecord, GapsAreCountedAndRestartTheRecord) {
  an::SampleRecord r;
  r.set_scene(core::load_scene_yaml("dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: floor}\n"));
  const std::vector<double> x(10, 1.0);
  EXPECT_TRUE(r.append_com(0, 0.0, 0.1, x, x, x));
  EXPECT_TRUE(r.append_com(10, 1.0, 0.1, x, x, x));
  EXPECT_EQ(r.size(), 20u);
  EXPECT_TRUE(r.append_com(25, 2.5, 0.1, x, x, x));  // 5 lost, or late: held
  EXPECT_EQ(r.gaps(), 0u);
  EXPECT_EQ(r.held_batches(), 1u);
  r.flush();  // the stream ended without them: lost
  EXPECT_EQ(r.gaps(), 1u);
  EXPECT_EQ(r.lost_samples(), 5u);
  EXPECT_EQ(r.size(), 10u);
  EXPECT_EQ(r.first_index(), 25u);
}

TEST(SampleRecord, SideChannelsAlignWhicheverArrivesFirst) {
  an::SampleRecord r;
  r.set_scene(core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: vibrating_plate, Gamma: 2, omega: 1}\n"));
  const std::vector<double> x(10, 1.0);
  EXPECT_TRUE(r.append_plate(0, x, x));  // before its com batch
  EXPECT_TRUE(r.append_com(0, 0.0, 0.1, x, x, x));
  EXPECT_TRUE(r.append_com(10, 1.0, 0.1, x, x, x));
  EXPECT_EQ(r.size(), 10u);  // plate has 10, com 20
  EXPECT_TRUE(r.append_plate(10, x, x));
  EXPECT_EQ(r.size(), 20u);
  // A late subscriber: com from index 100, plate from 105. Its first batches wait (for
  // batches before them, as a reordered stream's would) until more come or the stream ends;
  // then the record starts at 105.
  an::SampleRecord late;
  late.set_scene(r.scene());
  EXPECT_TRUE(late.append_com(100, 10.0, 0.1, x, x, x));
  EXPECT_TRUE(late.append_plate(105, x, x));
  EXPECT_EQ(late.size(), 0u);
  late.flush();
  EXPECT_EQ(late.first_index(), 105u);
  EXPECT_EQ(late.size(), 5u);
}

// Channels in step whichever batch comes first, and the window's ring holds the newest samples
// of every channel, aligned: Z = index, phase = 2 index, work = index.
TEST(SampleRecord, ChannelsStayAlignedAndTheWindowHoldsTheNewest) {
  an::SampleRecord r;
  r.set_scene(core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: vibrating_plate, Gamma: 2, omega: 1}\n"));
  an::AnalysisOptions o;
  o.last = 1000;
  r.configure(o);
  const std::size_t batch = 37;
  const double dt = 0.25;
  for (std::uint64_t first = 0; first < 20000; first += batch) {
    std::vector<double> index(batch), twice(batch);
    for (std::size_t k = 0; k < batch; ++k) index[k] = double(first + k), twice[k] = 2.0 * double(first + k);
    const bool plate_first = (first / batch) % 3 == 0;  // the side channel sometimes leads
    if (plate_first) {
      EXPECT_TRUE(r.append_plate(first, twice, index));
    }
    EXPECT_TRUE(r.append_com(first, double(first) * dt, dt, index, index, index));
    if (!plate_first) {
      EXPECT_TRUE(r.append_plate(first, twice, index));
    }
    ASSERT_LE(r.accumulator()->held(), std::size_t(2) * an::kMaxSegmentSamples);
  }
  EXPECT_EQ(r.gaps(), 0u);
  const std::uint64_t end = 20000 / batch * batch + (20000 % batch ? batch : 0);
  EXPECT_EQ(r.first_index(), 0u);
  EXPECT_EQ(r.size(), end);
  EXPECT_EQ(r.accumulator()->samples(), end);
  const std::optional<an::StreamAccumulator> w = r.window_accumulator();
  ASSERT_TRUE(w);
  ASSERT_EQ(w->samples(), 1000u);
  EXPECT_EQ(w->z_shift(), double(end - 1000));  // its first Z is the window's first index
  EXPECT_EQ(w->total().work_first, double(end - 1000));
  EXPECT_EQ(w->total().work_last, double(end - 1));
  EXPECT_DOUBLE_EQ(w->total().Z, 999.0 * 1000.0 / 2.0);  // sum of Z - first Z over the window
}

namespace {
core::Scene unit_thermal_scene() {  // E_K = 0.5 per sample below: c = g = 1
  return core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: thermal_wall, temperature: 0.5}\n");
}

core::Scene plate_at_omega_3() {
  return core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 0.99\nduration: 1\n"
      "boundary: {type: vibrating_plate, amplitude: 0.05, omega: 3.0}\n");
}

std::vector<double> drive_phases(std::size_t n, double dt) {  // omega t mod 2 pi, omega = 3
  std::vector<double> phase(n);
  for (std::size_t j = 0; j < n; ++j) phase[j] = std::fmod(3.0 * double(j) * dt, 2.0 * M_PI);
  return phase;
}

an::SampleRecord fed(const core::Scene& s, const an::AnalysisOptions& o, const an::SyntheticRecord& r, double dt,
                     std::size_t n, std::size_t batch, const std::vector<double>* phase = nullptr) {
  an::SampleRecord rec;
  rec.set_scene(s);
  rec.configure(o);
  std::vector<double> E_K(n, 0.5);
  for (std::size_t j = 0; j < n; j += batch) {
    const std::size_t m = std::min(batch, n - j);
    const auto part = [&](const std::vector<double>& x) {
      return std::vector<double>(x.begin() + j, x.begin() + j + m);
    };
    const std::vector<double> work = part(r.Z);  // any cumulative series: its ends give P_b
    if (phase && (j / batch) % 2 == 1) rec.append_plate(j, part(*phase), work);
    rec.append_com(j, double(j) * dt, dt, part(r.Z), part(r.V), part(E_K));
    if (phase && (j / batch) % 2 == 0) rec.append_plate(j, part(*phase), work);
  }
  return rec;
}
}  // namespace

// The streamed analysis is the in-memory one with the same segmentation: the Bartlett mean of the
// segments' periodograms (and end states), the moments and the lock-in of all samples, to round-off.
TEST(StreamAccumulator, EqualsTheInMemoryBartlettAnalysisToRoundOff) {
  const double dt = 2.0 * M_PI / 3.0 / 16.0;  // 16 samples per period of the drive below
  const std::size_t n = 40001, L = 4096;
  const an::SyntheticRecord r = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, 4242);
  const core::Scene plate = plate_at_omega_3();
  const std::vector<double> phase = drive_phases(n, dt);
  an::AnalysisOptions o;
  o.segment_length = L;
  const an::SampleRecord rec = fed(plate, o, r, dt, n, 1000, &phase);
  const an::RecordAnalysis a = an::analyze_record(rec, o);
  const std::size_t S = (n - 1) / L;
  ASSERT_EQ(a.spectrum.segments, int(S));
  ASSERT_EQ(a.spectrum.n, L);
  EXPECT_EQ(a.segment_length, L);
  const an::Periodogram ref = an::averaged_periodogram(r.Z.data(), S * L, dt, int(S), false, r.V.data());
  ASSERT_EQ(ref.P.size(), a.spectrum.P.size());
  for (std::size_t k = 1; k < ref.P.size(); ++k) {
    ASSERT_NEAR(a.spectrum.P[k], ref.P[k], 1e-12 * ref.P[k]) << k;
    ASSERT_NEAR(std::abs(a.spectrum.X_dZ[k] - ref.X_dZ[k]), 0.0, 1e-12 * std::abs(ref.X_dZ[k]) + 1e-300) << k;
  }
  EXPECT_NEAR(a.spectrum.dZdZ, ref.dZdZ, 1e-12 * ref.dZdZ);
  EXPECT_NEAR(a.spectrum.dVdV, ref.dVdV, 1e-12 * ref.dVdV);
  // Moments: every sample.
  double mean = 0.0, v2 = 0.0;
  for (std::size_t j = 0; j < n; ++j) mean += r.Z[j] / double(n), v2 += r.V[j] * r.V[j] / double(n);
  double var = 0.0;
  for (std::size_t j = 0; j < n; ++j) var += (r.Z[j] - mean) * (r.Z[j] - mean) / double(n);
  EXPECT_EQ(a.samples, n);
  EXPECT_NEAR(a.Z_mean.value, mean, 1e-12);
  EXPECT_NEAR(a.Z_var.value, var, 1e-10 * var);
  EXPECT_NEAR(a.K_CM.value, 0.5 * v2, 1e-12 * v2);
  // Lock-in by parts over every sample: the differences of Z at the half-way phases.
  const double half = 0.5 * plate.boundary.omega * dt;
  std::complex<double> D{};
  for (std::size_t j = 1; j < n; ++j) D += (r.Z[j] - r.Z[j - 1]) * std::polar(1.0, phase[j - 1] + half);
  const double X = D.real() / (std::sin(half) * double(n - 1)), Y = -D.imag() / (std::sin(half) * double(n - 1));
  ASSERT_TRUE(a.plate);
  EXPECT_NEAR(a.plate->lockin_X, X, 1e-12);
  EXPECT_NEAR(a.plate->lockin_Y, Y, 1e-12);
  // P_b from the work's ends over the whole stream.
  EXPECT_NEAR(a.plate->P_b.value, (r.Z[n - 1] - r.Z[0]) / (double(n - 1) * dt), 1e-12);
}

// The record analysis's lock-in errors against the scatter of independent Fig. 3 runs. The Z
// lock-in's end term made the scatter; one noise PSD for amplitude and phase claimed 2.3 times
// zeta's scatter and 0.59 of theta's.
TEST(RecordAnalysis, ZetaAndThetaErrorsAreTheScatterOfIndependentRuns) {
  const int replicas = 24;
  const std::vector<an::PlateAnalysis> runs = for_replicas(replicas, [](int k) {
    core::Scene s = core::testing::plate_scene(100, 0.99, 160.0, 2e5);
    s.seed = std::uint64_t(k) + 1;
    core::SampleStream stream(s);
    an::SampleRecord record;
    record.set_scene(s);
    an::stream_into(stream, record);
    return *an::analyze_record(record, an::AnalysisOptions{}).plate;
  });
  std::vector<core::Estimate> zetas, thetas;
  for (const an::PlateAnalysis& p : runs) zetas.push_back(p.zeta), thetas.push_back(p.theta);
  core::testing::expect_honest_errors(zetas, "zeta");
  core::testing::expect_honest_errors(thetas, "theta");
}

// Any batching of one stream (and either channel first) gives the same numbers, bit for bit:
// the samples go into the sums in stream order, and segments and the segment length's decision
// fall at sample positions, not at batch ends.
TEST(StreamAccumulator, AnyBatchingGivesTheSameNumbersBitForBit) {
  const double dt = 2.0 * M_PI / 3.0 / 13.0;
  const std::size_t n = 120000;
  const an::SyntheticRecord r = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, 77);
  const core::Scene plate = plate_at_omega_3();
  const std::vector<double> phase = drive_phases(n, dt);
  an::AnalysisOptions o;
  o.last = 5000;
  const std::string one = an::to_json(an::analyze_record(fed(plate, o, r, dt, n, n, &phase), o)).dump();
  for (const std::size_t batch : {1ul, 37ul, 4096ul, 65537ul}) {
    const an::SampleRecord rec = fed(plate, o, r, dt, n, batch, &phase);
    EXPECT_EQ(an::to_json(an::analyze_record(rec, o)).dump(), one) << "batches of " << batch;
    EXPECT_GT(rec.accumulator()->segments(), 2);
  }
}

// Memory does not grow with the stream: past its first segment the record holds at most one
// segment of samples, [blocks, 2 blocks) batch-means blocks and one periodogram.
TEST(StreamAccumulator, HoldsOneSegmentAndAFixedNumberOfBlocks) {
  const double dt = 0.1;
  const std::size_t n = 1 << 21;
  const an::SyntheticRecord r = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, 5);
  an::SampleRecord rec;
  rec.set_scene(unit_thermal_scene());
  const std::vector<double> E_K(4096, 0.5);
  for (std::size_t j = 0; j < n; j += 4096) {
    rec.append_com(j, double(j) * dt, dt, std::vector<double>(r.Z.begin() + j, r.Z.begin() + j + 4096),
                   std::vector<double>(r.V.begin() + j, r.V.begin() + j + 4096), E_K);
    const an::StreamAccumulator& acc = *rec.accumulator();
    if (acc.segments() > 0) {
      ASSERT_LE(acc.held(), acc.segment_length()) << j;
    }
    if (acc.samples() >= 64) {
      ASSERT_GE(acc.blocks().size(), 32u) << j;
      ASSERT_LT(acc.blocks().size(), 64u) << j;
    }
  }
  const an::StreamAccumulator& acc = *rec.accumulator();
  // The automatic length: 8 ordinates below the band's 0.2 (c = g = 1): 8 * 2 pi / 0.2 / dt.
  EXPECT_EQ(acc.segment_length(), an::fft_length(std::size_t(std::ceil(8.0 * 2.0 * M_PI / 0.2 / dt))));
  EXPECT_EQ(acc.segments(), int((n - 1) / acc.segment_length()));
  const an::RecordAnalysis a = an::analyze_record(rec, an::AnalysisOptions{});
  ASSERT_TRUE(a.ok) << a.message;
  EXPECT_EQ(a.samples, n);
  EXPECT_LT(std::abs(a.fits[0].mu_hat.value - 2.0), 4 * a.fits[0].mu_hat.error);
  EXPECT_LT(std::abs(a.fits[0].omega_hat.value - 1.5), 4 * a.fits[0].omega_hat.error);
}

// What the segments cost: over 10 replicas of two calibration regimes, the streamed fit's reported
// errors against the whole-record periodogram's (one segment of all samples), and both honest.
TEST(StreamAccumulator, SegmentedErrorsAreThoseOfTheWholeRecordFit) {
  const double dt = 0.1;
  const std::size_t n = 1 << 16;  // T-hat = 6554: 26 automatic segments
  for (const an::LangevinParams truth : {an::LangevinParams{2.0, 1.5, 4.0}, an::LangevinParams{0.5, 1.5, 1.0}}) {
    double err_seg = 0.0, err_whole = 0.0, s = 0.0, s2 = 0.0;
    const int replicas = 10;
    for (int k = 0; k < replicas; ++k) {
      const an::SyntheticRecord r = an::simulate_langevin(truth, dt, n, 300 + k);
      an::AnalysisOptions seg, whole;
      whole.segment_length = n - 1;
      const an::RecordAnalysis a = an::analyze_record(fed(unit_thermal_scene(), seg, r, dt, n, 8192), seg);
      const an::RecordAnalysis b = an::analyze_record(fed(unit_thermal_scene(), whole, r, dt, n, 8192), whole);
      ASSERT_TRUE(a.ok && b.ok) << a.message << b.message;
      ASSERT_GT(a.spectrum.segments, 20);
      ASSERT_EQ(b.spectrum.segments, 1);
      err_seg += a.fits[0].mu_hat.error / replicas, err_whole += b.fits[0].mu_hat.error / replicas;
      s += a.fits[0].mu_hat.value, s2 += a.fits[0].mu_hat.value * a.fits[0].mu_hat.value;
    }
    const double mean = s / replicas, sd = std::sqrt((s2 / replicas - mean * mean) * replicas / (replicas - 1));
    std::printf("mu = %g: reported mu-hat error, segmented %.4g, whole record %.4g (ratio %.3f); scatter %.4g\n",
                truth.mu, err_seg, err_whole, err_seg / err_whole, sd);
    EXPECT_NEAR(err_seg / err_whole, 1.0, 0.05) << "mu = " << truth.mu;
    EXPECT_NEAR(sd / err_seg, 1.0, 0.5) << "mu = " << truth.mu;  // 10 replicas: the scatter's own error ~24 %
  }
}

// A band far above the resonance sees only its tail: a fit there once "found" an Omega-hat above
// the Nyquist frequency and called it ok (3 of 60 records). None may be: nothing the sampling
// cannot resolve is reported as fitted. And the band as fitted is in the JSON.
TEST(RecordAnalysis, NoFittedRateAboveTheNyquistFrequency) {
  const double dt = 0.05, nyquist = M_PI / dt;  // c = g = 1: omega-hat = omega
  const std::size_t n = 80000;
  an::AnalysisOptions o;
  o.bands = {{30.0, 1000.0}};
  int ok = 0, nyquist_refused = 0;
  for (int k = 0; k < 30; ++k) {
    const an::SyntheticRecord r = an::simulate_langevin({0.6, 1.2, 0.72}, dt, n, 600 + k);
    an::SampleRecord rec;
    rec.set_scene(unit_thermal_scene());
    rec.configure(o);
    rec.append_com(0, 0.0, dt, r.Z, r.V, std::vector<double>(n, 0.5));
    const an::RecordAnalysis a = an::analyze_record(rec, o);
    ASSERT_EQ(a.fits.size(), 1u);
    const an::BandFit& b = a.fits[0];
    EXPECT_NEAR(b.hi_fitted, 0.999 * nyquist, 1e-6 * nyquist);
    EXPECT_EQ(an::to_json(a)["fits"][0]["band_fitted"][1], b.hi_fitted);
    nyquist_refused += b.free.message.find("above the Nyquist") != std::string::npos;
    if (!b.free.ok) continue;
    ++ok;
    EXPECT_LT(b.omega_hat.value, nyquist) << "seed " << 600 + k;
    EXPECT_LT(b.mu_hat.value, nyquist) << "seed " << 600 + k;
  }
  std::printf("band 30:Nyquist, 30 records: %d fits ok, %d refused above Nyquist\n", ok, nyquist_refused);
}

// A record that drifts is no steady state: no band's fit is ok, each says why and keeps its
// numbers; the verdict leads the record's message.
TEST(RecordAnalysis, ANonSteadyRecordHasNoFitInAnyBand) {
  const double dt = 0.1;
  const std::size_t n = 1 << 16;
  an::SyntheticRecord r = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, 31);
  for (std::size_t j = 0; j < n; ++j) r.Z[j] += 10.0 + 0.5 * double(j) / double(n);  // a 5 % drift of Z
  an::SampleRecord rec;
  rec.set_scene(unit_thermal_scene());
  rec.append_com(0, 0.0, dt, r.Z, r.V, std::vector<double>(n, 0.5));
  const an::RecordAnalysis a = an::analyze_record(rec, an::AnalysisOptions{});
  ASSERT_TRUE(a.steady.steady.has_value());
  EXPECT_FALSE(*a.steady.steady);
  EXPECT_FALSE(a.ok);
  ASSERT_EQ(a.fits.size(), 2u);
  for (const an::BandFit& b : a.fits) {
    EXPECT_FALSE(b.free.ok);
    EXPECT_FALSE(b.fdt.ok);
    EXPECT_EQ(b.free.message.rfind(a.steady.note, 0), 0u) << b.free.message;
    EXPECT_TRUE(std::isfinite(b.mu_hat.value));
  }
  EXPECT_EQ(an::to_json(a)["fits"][1]["ok"], false);
}

TEST(AnalysisOptions, BandsParseOrNameTheBadText) {
  EXPECT_EQ(an::parse_band("0.2:8"), (std::pair<double, double>{0.2, 8.0}));
  for (const char* bad : {"8:0.2", "x:1", "1", "-1:2", "1:inf"}) {
    try {
      an::parse_band(bad);
      ADD_FAILURE() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
}

// The exact finite-record identity behind the likelihood: for the sampled Langevin process
// s_{j+1} = Phi s_j + e_j, the DFT of Z over n samples is X_k = b_k . Delta + z_k [(1 - z_k
// Phi)^-1 E_k]_Z with Delta = s_0 - s_n and E_k the DFT of the innovations. So the corrected
// ordinate q |X_k - b_k . Delta|^2 is q |z [(1 - z Phi)^-1 E_k]_Z|^2, which this computes from the
// innovations themselves, untapered and tapered (the taper mixing neighbours as X_k / 2 -
// (X_{k-1} + X_{k+1}) / 4), in every regime, at a short record where the raw ordinates are
// leakage by orders of magnitude near Nyquist.
TEST(EndCorrection, CorrectedOrdinatesAreTheFilteredInnovations) {
  using cd = std::complex<double>;
  const double dt = 0.1;
  const std::size_t n = 512;
  for (const Regime& r : kRegimes) {
    const an::LangevinParams p = params(r);
    const an::SyntheticRecord rec = an::simulate_langevin(p, dt, n + 1, 17);
    const Eigen::Matrix2d Phi = an::propagator(p, dt);
    std::vector<cd> E0(n / 2 + 2), E1(n / 2 + 2);  // DFT of the innovations, k = 0 .. n/2 + 1
    for (std::size_t k = 0; k < E0.size(); ++k) {
      for (std::size_t j = 0; j < n; ++j) {
        const Eigen::Vector2d s(rec.Z[j], rec.V[j]), next(rec.Z[j + 1], rec.V[j + 1]);
        const Eigen::Vector2d e = next - Phi * s;
        const cd zj = std::polar(1.0, -2.0 * M_PI * double(k) * double(j) / double(n));
        E0[k] += e(0) * zj, E1[k] += e(1) * zj;
      }
    }
    const auto filtered = [&](std::size_t k) {  // z [(1 - z Phi)^-1 E_k]_Z
      const cd z = std::polar(1.0, -2.0 * M_PI * double(k) / double(n));
      const cd den = 1.0 - Phi.trace() * z + Phi.determinant() * z * z;
      return z * ((1.0 - Phi(1, 1) * z) * E0[k] + Phi(0, 1) * z * E1[k]) / den;
    };
    for (const bool hann : {false, true}) {
      const an::Periodogram per = an::periodogram(rec.Z.data(), n, dt, hann, rec.V.data());
      ASSERT_TRUE(per.has_end_states());
      std::vector<std::size_t> ks;
      for (std::size_t k = 2; k + 2 < per.w.size(); ++k) ks.push_back(k);
      const std::vector<double> corrected = an::end_corrected(per, ks, p);
      const double q = dt / (double(n) * (hann ? 3.0 / 8.0 : 1.0));
      double leakage = 0.0;  // the largest raw / corrected ratio seen
      for (std::size_t i = 0; i < ks.size(); ++i) {
        const std::size_t k = ks[i];
        const cd Y = hann ? 0.5 * filtered(k) - 0.25 * (filtered(k - 1) + filtered(k + 1)) : filtered(k);
        const double expected = q * std::norm(Y);
        ASSERT_NEAR(corrected[i], expected, 1e-8 * per.P[k] + 1e-12 * expected)
            << r.name << " hann " << hann << " k " << k;
        leakage = std::max(leakage, per.P[k] / expected);
      }
      if (!hann) {
        EXPECT_GT(leakage, 10.0) << r.name << ": the raw ordinates should be far off here";
      }
    }
  }
}

// Short records fitted up to Nyquist (T-hat = 500, dt-hat = 0.1, band w-hat <= 31), where the
// end effect outgrows the w^-4 tail: the infinite-record model biases mu by ~+19 %, and the
// exact end-corrected likelihood has no bias and honest errors. Means over 100 replicas
// against their own standard errors.
TEST(WhittleFit, EndCorrectionRemovesTheLeakageBiasOfShortRecords) {
  const double dt = 0.1;
  const std::size_t n = 5000;
  const int replicas = 100;
  for (const bool corrected : {true, false}) {
    double s[2] = {0, 0}, s2[2] = {0, 0}, reported = 0.0;
    int fitted = 0;
    for (int k = 0; k < replicas; ++k) {
      const an::SyntheticRecord rec = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n + 1, 3000 + k);
      const an::Periodogram p = an::periodogram(rec.Z.data(), n, dt, false, corrected ? rec.V.data() : nullptr);
      an::WhittleOptions o;
      o.w_hi = 0.999 * M_PI / dt;
      o.finite_record = false;  // without end states: the infinite-record PSD
      const an::WhittleFit f = an::whittle_fit(p, {}, o, {1.0, 1.0, 1.0});
      if (!f.ok) continue;
      ++fitted;
      EXPECT_EQ(f.end_corrected, corrected);
      const double rel[2] = {f.params.mu / 2.0 - 1.0, f.params.Omega / 1.5 - 1.0};
      for (int a = 0; a < 2; ++a) s[a] += rel[a], s2[a] += rel[a] * rel[a];
      reported += f.mu_err / 2.0;
    }
    ASSERT_GE(fitted, replicas - 3) << "corrected " << corrected;
    double bias[2], sd[2];
    for (int a = 0; a < 2; ++a) {
      bias[a] = s[a] / fitted;
      sd[a] = std::sqrt((s2[a] / fitted - bias[a] * bias[a]) * fitted / (fitted - 1));
    }
    if (corrected) {
      for (int a = 0; a < 2; ++a) EXPECT_LT(std::abs(bias[a]), 4.0 * sd[a] / std::sqrt(fitted)) << "parameter " << a;
      EXPECT_NEAR(sd[0] / (reported / fitted), 1.0, 0.25) << "mu: scatter over reported error";
    } else {
      EXPECT_GT(bias[0], 0.1) << "the infinite-record model was expected to overestimate mu here";
    }
  }
}

// The error bars against the scatter over replicas of exact records, as analyze_record fits
// them (moment start, end states, free fit), in the regimes and bands where a fit must be
// honest: scatter over mean reported error in [0.8, 1.25] for mu, Omega and A, no significant
// bias, no fit reported ok beyond 4 sigma, and in bands that cannot identify the model, every
// fit says so. bench_fit_convergence --calibration prints the full table.
TEST(WhittleFit, ErrorBarsAreTheScatterInEveryRegimeAndBand) {
  struct Case {
    const char* name;
    double mu, Omega, T, lo, hi;
    bool hann, identifiable;
  };
  const double dt = 0.05;
  const Case cases[] = {{"paper", 2.0, 1.5, 2000, 0.2, 8.0, false, true},
                        {"paper, Hann", 2.0, 1.5, 2000, 0.2, 8.0, true, true},
                        {"paper to Nyquist", 2.0, 1.5, 2000, 0.02, 62.0, false, true},
                        {"paper to Nyquist, Hann", 2.0, 1.5, 2000, 0.02, 62.0, true, true},
                        {"critical, 0.5:20", 3.0, 1.5, 2000, 0.5, 20.0, false, true},
                        {"overdamped to Nyquist", 8.0, 1.5, 2000, 0.02, 62.0, false, true},
                        {"high Q to Nyquist", 0.01, 1.5, 20000, 0.02, 62.0, false, true},
                        {"stiff, below its resonance", 2.0, 40.0, 2000, 0.2, 8.0, false, false},
                        {"strongly overdamped, below mu", 40.0, 1.5, 2000, 0.2, 8.0, false, false}};
  const int replicas = 60;
  std::uint64_t seed = 70000;
  for (const Case& c : cases) {
    const an::LangevinParams truth{c.mu, c.Omega, 2.0 * c.mu};
    const double t[3] = {truth.mu, truth.Omega, truth.A};
    const std::size_t n = static_cast<std::size_t>(c.T / dt);
    double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0}, rep[3] = {0, 0, 0};
    int good = 0;
    const std::vector<an::WhittleFit> fits = for_replicas(
        replicas, [&](int k) { return fit_exact_record(truth, dt, n, seed + std::uint64_t(k), c.lo, c.hi, c.hann); });
    seed += replicas;
    for (int k = 0; k < replicas; ++k) {
      const an::WhittleFit& f = fits[std::size_t(k)];
      if (!f.ok) continue;
      ++good;
      const double v[3] = {f.params.mu, f.params.Omega, f.params.A}, e[3] = {f.mu_err, f.Omega_err, f.A_err};
      for (int a = 0; a < 3; ++a) {
        s[a] += v[a], s2[a] += v[a] * v[a], rep[a] += e[a];
        EXPECT_LT(std::abs(v[a] - t[a]), 4.0 * e[a]) << c.name << ", replica " << k << ", parameter " << a;
      }
    }
    if (!c.identifiable) {
      EXPECT_EQ(good, 0) << c.name << ": fits reported ok in a band that cannot identify the model";
      continue;
    }
    ASSERT_GE(good, replicas - 2) << c.name;
    for (int a = 0; a < 3; ++a) {
      const double mean = s[a] / good;
      const double sd = std::sqrt((s2[a] / good - mean * mean) * good / (good - 1));
      const double ratio = sd / (rep[a] / good);
      EXPECT_GE(ratio, 0.8) << c.name << ", parameter " << a;
      EXPECT_LE(ratio, 1.25) << c.name << ", parameter " << a;
      EXPECT_LT(std::abs(mean - t[a]), 4.0 * sd / std::sqrt(good)) << c.name << ", bias of parameter " << a;
    }
  }
}

// At the edge of identification a band refuses some records and keeps others. The decision
// must not pick the lucky ones: the fits kept are unbiased to within a quarter of their error
// (allowing the mean's own standard error), or the band is refused for (nearly) every record.
// Regimes: an overdamped corner just below the band, a strongly overdamped one far below it, each
// at two lengths, a band far above the resonance, and the first at a length that resolves it.
TEST(WhittleFit, FitsKeptAtTheEdgeOfIdentificationAreUnbiased) {
  struct Case {
    const char* name;
    double mu, Omega, dt, T, lo, hi;
  };
  const Case cases[] = {{"corner just below 0.2:8, T 2000", 5.0, 0.8, 0.05, 2000, 0.2, 8.0},
                        {"corner just below 0.2:8, T 8000", 5.0, 0.8, 0.05, 8000, 0.2, 8.0},
                        {"mu 30 in 0.05:25, T 2000", 30.0, 1.0, 0.05, 2000, 0.05, 25.0},
                        {"mu 30 in 0.05:25, T 8000", 30.0, 1.0, 0.05, 8000, 0.05, 25.0},
                        {"30:Nyquist, T 4000", 0.6, 1.2, 0.05, 4000, 30.0, 62.8},
                        {"corner just below 0.2:8, T 32000", 5.0, 0.8, 0.05, 32000, 0.2, 8.0}};
  const int replicas = 60;
  std::uint64_t seed = 90000;
  for (const Case& c : cases) {
    const an::LangevinParams truth{c.mu, c.Omega, 2.0 * c.mu};
    const std::size_t n = static_cast<std::size_t>(c.T / c.dt);
    const std::vector<an::WhittleFit> fits = for_replicas(
        replicas, [&](int k) { return fit_exact_record(truth, c.dt, n, seed + std::uint64_t(k), c.lo, c.hi, false); });
    seed += replicas;
    int kept = 0;
    double z[2] = {0, 0};
    for (const an::WhittleFit& f : fits) {
      if (!f.ok) continue;
      ++kept;
      const double zk[2] = {(f.params.mu - truth.mu) / f.mu_err, (f.params.Omega - truth.Omega) / f.Omega_err};
      for (int a = 0; a < 2; ++a) {
        z[a] += zk[a];
        EXPECT_LT(std::abs(zk[a]), 4.0) << c.name << ": kept mu = " << f.params.mu << " +- " << f.mu_err
                                        << ", Omega = " << f.params.Omega << " +- " << f.Omega_err;
      }
    }
    std::printf("%s: %d of %d kept, mean z of mu %.3f, of Omega %.3f\n", c.name, kept, replicas,
                kept ? z[0] / kept : 0.0, kept ? z[1] / kept : 0.0);
    RecordProperty(std::string(c.name) + " kept", kept);
    if (kept <= 2) continue;  // refused for (nearly) every record
    for (int a = 0; a < 2; ++a)
      EXPECT_LT(std::abs(z[a] / kept), 0.25 + 1.0 / std::sqrt(double(kept))) << c.name << ", parameter " << a;
  }
}

// Where the model is wrong the fit is the Whittle projection, and its errors must be those of
// the values the projection converges to. A COM that is a resonance over a slow overdamped
// excess (two independent Langevin processes summed: no Markov model of Z, V): the model is
// rejected, and the robust errors are the scatter about the pseudo-true values, which come from
// the exact spectrum (the model's own errors claimed 0.71 of Omega's scatter here).
TEST(WhittleFit, ARejectedModelsErrorsAreTheScatterAboutItsPseudoTrueValues) {
  const double dt = 0.1, lo = 0.2, hi = 8.0;
  const std::size_t n = 1 << 16;
  const an::LangevinParams resonance{0.5, 1.5, 1.0}, slow{1.0, 0.3, 0.2};
  const an::AliasedPsd S1(resonance, dt, 0), S2(slow, dt, 0);
  an::WhittleOptions o;
  o.w_lo = lo, o.w_hi = hi;
  const an::LangevinParams pseudo = an::whittle_projection([&](double w) { return S1(w) + S2(w); }, dt, o, resonance);
  const int replicas = 120;
  const std::vector<an::WhittleFit> fits = for_replicas(replicas, [&](int k) {
    an::SyntheticRecord r = an::simulate_langevin(resonance, dt, n, 5000 + std::uint64_t(k));
    const an::SyntheticRecord s = an::simulate_langevin(slow, dt, n, 6000 + std::uint64_t(k));
    for (std::size_t j = 0; j < n; ++j) r.Z[j] += s.Z[j], r.V[j] += s.V[j];
    return fit_record(r, dt, lo, hi, false);
  });
  std::vector<core::Estimate> mu, Omega, A;
  for (const an::WhittleFit& f : fits) {
    ASSERT_TRUE(f.ok) << f.message;
    if (!f.misspecified_errors) continue;
    mu.push_back({f.params.mu, f.mu_err}), Omega.push_back({f.params.Omega, f.Omega_err});
    A.push_back({f.params.A, f.A_err});
  }
  const auto bias = [](const std::vector<core::Estimate>& runs, double truth) {
    double mean = 0.0, err = 0.0;
    for (const core::Estimate& e : runs) mean += e.value / double(runs.size()), err += e.error / double(runs.size());
    return (mean - truth) / err;
  };
  std::printf(
      "pseudo-true mu %.4f Omega %.4f A %.4f; %zu of %d rejected; error/scatter %.3f %.3f %.3f; "
      "bias/error %.3f %.3f %.3f\n",
      pseudo.mu, pseudo.Omega, pseudo.A, mu.size(), replicas, core::testing::error_over_scatter(mu),
      core::testing::error_over_scatter(Omega), core::testing::error_over_scatter(A), bias(mu, pseudo.mu),
      bias(Omega, pseudo.Omega), bias(A, pseudo.A));
  ASSERT_GE(mu.size(), std::size_t(replicas - 2));  // the model is rejected in (nearly) every record
  const std::pair<const std::vector<core::Estimate>*, double> checks[] = {
      {&mu, pseudo.mu}, {&Omega, pseudo.Omega}, {&A, pseudo.A}};
  for (const auto& [runs, truth] : checks) {
    const double ratio = core::testing::error_over_scatter(*runs);
    EXPECT_GT(ratio, 0.8);
    EXPECT_LT(ratio, 1.25);
    // A quarter of the error, and twice the mean's own standard error (0.18 here).
    EXPECT_LT(std::abs(bias(*runs, truth)), 0.25 + 2.0 / std::sqrt(double(runs->size())));
  }
}

// Bartlett-averaged periodograms: the Gamma(K) likelihood gives unbiased fits with honest errors.
TEST(WhittleFit, AveragedSegmentsFitWithinErrors) {
  const double dt = 0.1;
  const std::size_t n = 1 << 16;
  int inside = 0;
  const int replicas = 12;
  for (int k = 0; k < replicas; ++k) {
    const an::SyntheticRecord rec = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, 900 + k);
    const an::Periodogram p = an::averaged_periodogram(rec.Z.data(), n, dt, 16);
    ASSERT_EQ(p.segments, 16);
    ASSERT_EQ(p.n, n / 16);
    an::WhittleOptions o;
    o.w_hi = 8.0;
    const an::WhittleFit f = an::whittle_fit(p, {}, o, {1.0, 1.0, 1.0});
    ASSERT_TRUE(f.ok) << f.message;
    inside += std::abs(f.params.mu - 2.0) < 4 * f.mu_err && std::abs(f.params.Omega - 1.5) < 4 * f.Omega_err &&
              std::abs(f.params.A - 4.0) < 4 * f.A_err;
    // about as informative as the raw periodogram over the same band (T-hat = 6554: mu ~ 2 %)
    EXPECT_LT(f.mu_err / 2.0, 0.04);
  }
  EXPECT_GE(inside, replicas - 1);
}

// Replicas merged: the mean spectrum of R records fits within errors, with errors ~ 1/sqrt(R)
// of one record's; records of different scenes are refused.
TEST(RecordAnalysis, ReplicasMergeIntoOneSpectrum) {
  core::Scene s = core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: thermal_wall, temperature: 0.5}\n");
  const double dt = 0.1;
  const std::size_t n = 1 << 15;
  std::vector<an::SampleRecord> recs;
  for (int k = 0; k < 4; ++k) {
    const an::SyntheticRecord r = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, 700 + k);
    an::SampleRecord rec;
    s.seed = k + 1;
    rec.set_scene(s);
    rec.append_com(0, 0.0, dt, r.Z, r.V, std::vector<double>(n, 0.5));  // E_K = 0.5: c = g = 1
    recs.push_back(rec);
  }
  const an::RecordAnalysis one = an::analyze_record(recs[0], an::AnalysisOptions{});
  const an::RecordAnalysis all = an::analyze_replicas(recs, an::AnalysisOptions{});
  ASSERT_TRUE(all.ok) << all.message;
  EXPECT_EQ(all.replicas, 4);
  EXPECT_EQ(all.samples, 4 * n);
  EXPECT_EQ(all.spectrum.segments, 4 * one.spectrum.segments);
  const an::BandFit& f = all.fits.front();
  EXPECT_LT(std::abs(f.mu_hat.value - 2.0), 4 * f.mu_hat.error);
  EXPECT_LT(std::abs(f.omega_hat.value - 1.5), 4 * f.omega_hat.error);
  EXPECT_NEAR(f.mu_hat.error / one.fits.front().mu_hat.error, 0.5, 0.15);
  // One seed twice is one trajectory twice (a bag given twice): refused, naming both records.
  std::vector<an::SampleRecord> twice = {recs[0], recs[1], recs[0]};
  try {
    an::analyze_replicas(twice, an::AnalysisOptions{});
    ADD_FAILURE() << "a record pooled with itself";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("records 1 and 3 have the same seed 1"), std::string::npos) << e.what();
  }
  core::Scene other = s;
  other.N = 2;
  recs[1].set_scene(other);
  EXPECT_THROW(an::analyze_replicas(recs, an::AnalysisOptions{}), std::invalid_argument);
}

// Messages dropped on a stalled subscriber's queues: each channel loses its own batches. Every
// index is counted once (received, or lost in a named gap), and the record goes on after a gap
// in a side channel (it used to stop growing there and count the same gap again per batch,
// 13 times the whole stream in one run).
TEST(SampleRecord, LossesOnSeveralChannelsAreCountedOnceAndTheRecordGoesOn) {
  an::SampleRecord r;
  r.set_scene(core::load_scene_yaml(
      "dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: vibrating_plate, Gamma: 2, omega: 1}\n"));
  const std::vector<double> x(10, 1.0);
  for (std::uint64_t first = 0; first < 200; first += 10) {
    const bool com_lost = first == 50 || first == 60, plate_lost = first == 60 || first == 70 || first == 120;
    if (!com_lost) r.append_com(first, 0.1 * double(first), 0.1, x, x, x);
    if (!plate_lost) r.append_plate(first, x, x);
  }
  r.flush();  // the stream's end: what waits for the lost batches goes in
  // Lost: com 50-69, plate 60-79 and 120-129: indices 50-79 and 120-129, two gaps, 40 samples.
  EXPECT_EQ(r.gaps(), 2u);
  EXPECT_EQ(r.lost_samples(), 40u);
  EXPECT_EQ(r.com_received(), 180u);
  EXPECT_EQ(r.com_lost(), 20u);
  EXPECT_EQ(r.com_received() + r.com_lost(), r.com_end());
  // The record is the stretch after the last gap, whole in both channels.
  EXPECT_EQ(r.first_index(), 130u);
  EXPECT_EQ(r.size(), 70u);
  EXPECT_EQ(r.accumulator()->samples(), 70u);  // all of it in every channel, handed on
}

// The live display grid: bin k is the same w-hat for every record length, holds the mean of
// its ordinates, and is NaN until one falls in it.
TEST(Periodogram, GridBinsAreFixedWhateverTheRecord) {
  std::vector<double> centres;
  for (const std::size_t n : {256u, 1000u, 65536u}) {
    an::Periodogram p;
    p.dt = 0.1, p.n = n;
    for (std::size_t k = 0; k <= n / 2; ++k) {
      p.w.push_back(2.0 * M_PI * double(k) / (double(n) * p.dt));
      p.P.push_back(3.0);
    }
    const an::BinnedSpectrum g = an::grid_bin(p, {}, 2.0, 1.5, -3, 3);
    ASSERT_EQ(g.w.size(), 60u);
    if (centres.empty()) centres = g.w;
    EXPECT_EQ(g.w, centres);  // the same frequencies at every length
    EXPECT_NEAR(g.w[30], std::pow(10.0, 0.05), 1e-12);
    int counted = 0;
    for (std::size_t i = 0; i < g.w.size(); ++i) {
      counted += g.count[i];
      if (g.count[i] == 0)
        EXPECT_TRUE(std::isnan(g.P[i])) << i;
      else
        EXPECT_DOUBLE_EQ(g.P[i], 2.0) << i;  // 3 / 1.5
    }
    // Every ordinate with k >= 1 lies in [1e-3, 1e3) once scaled by 2 (w up to 2 pi 5 * 2 = 62.8).
    EXPECT_EQ(counted, int(n / 2));
  }
}

// A reset (indices from 0 again) is one gap; the com channel's account starts again with the
// new stream, as the simulator's own sample count does.
// A batch sent twice, or one that comes after its successor, is no restart: the record keeps
// every index once, in index order, and goes on (it used to start again at each, dropping up to
// 97 % of a bag, and then to count a late batch as lost).
TEST(SampleRecord, RepeatedAndReorderedBatchesAreKeptOnceByIndex) {
  an::SampleRecord r;
  r.set_scene(core::load_scene_yaml("dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: floor}\n"));
  std::vector<double> x(10);
  const auto batch = [&](std::uint64_t first) {
    for (std::size_t k = 0; k < 10; ++k) x[k] = double(first + k);
    return x;
  };
  for (std::uint64_t first : {0, 10, 10, 20, 40, 30, 50, 15}) {  // 10 twice, 30 after 40, 15..24 overlapping
    const std::vector<double> b = batch(first);
    r.append_com(first, 0.1 * double(first), 0.1, b, b, b);
  }
  EXPECT_EQ(r.repeated_samples(), 10u + 10u);  // the second 10, all of 15..24
  EXPECT_EQ(r.gaps(), 0u);
  EXPECT_EQ(r.lost_samples(), 0u);
  EXPECT_EQ(r.held_batches(), 0u);
  EXPECT_EQ(r.first_index(), 0u);
  EXPECT_EQ(r.size(), 60u);
  EXPECT_EQ(r.accumulator()->z_shift(), 0.0);     // and in index order
  EXPECT_EQ(r.accumulator()->total().Z, 1770.0);  // sum of Z over 0..59
  // Overlapping the newest batch: only the new part counts.
  const std::vector<double> b = batch(55);
  r.append_com(55, 5.5, 0.1, b, b, b);
  EXPECT_EQ(r.size(), 65u);
  EXPECT_EQ(r.repeated_samples(), 25u);
  EXPECT_EQ(r.com_received() + r.com_lost(), r.com_end());
}

// A batch that never comes: the ones after it wait (at most kMaxHeld of them), then the record
// counts the loss and restarts; at the stream's end flush() lets the waiting ones in.
TEST(SampleRecord, ALostBatchIsAGapOnceTheHeldOnesOverflowOrTheStreamEnds) {
  const auto stream = [](std::size_t after) {
    an::SampleRecord r;
    r.set_scene(core::load_scene_yaml("dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: floor}\n"));
    const std::vector<double> x(10, 1.0);
    r.append_com(0, 0.0, 0.1, x, x, x);
    for (std::size_t k = 0; k < after; ++k) r.append_com(20 + 10 * k, 2.0 + double(k), 0.1, x, x, x);  // 10..19 lost
    return r;
  };
  an::SampleRecord waiting = stream(an::SampleRecord::kMaxHeld);
  EXPECT_EQ(waiting.held_batches(), an::SampleRecord::kMaxHeld);
  EXPECT_EQ(waiting.gaps(), 0u);
  EXPECT_EQ(waiting.size(), 10u);
  waiting.flush();
  EXPECT_EQ(waiting.held_batches(), 0u);
  EXPECT_EQ(waiting.gaps(), 1u);
  EXPECT_EQ(waiting.lost_samples(), 10u);
  EXPECT_EQ(waiting.size(), 10u * an::SampleRecord::kMaxHeld);  // the record after the gap
  EXPECT_EQ(waiting.first_index(), 20u);
  an::SampleRecord overflowed = stream(an::SampleRecord::kMaxHeld + 1);
  EXPECT_EQ(overflowed.held_batches(), 0u);
  EXPECT_EQ(overflowed.gaps(), 1u);
  EXPECT_EQ(overflowed.lost_samples(), 10u);
  EXPECT_EQ(overflowed.size(), 10u * (an::SampleRecord::kMaxHeld + 1));
  EXPECT_EQ(overflowed.com_received() + overflowed.com_lost(), overflowed.com_end());
}

// A stream's first batch may come after its second (a reordered bag): it is this stream's, not
// a new one, when it was made earlier; a reset's first batch is made after everything before it.
TEST(SampleRecord, AFirstBatchThatComesLateIsNoRestartButAResetIs) {
  const core::Scene s =
      core::load_scene_yaml("dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: floor}\n");
  const std::vector<double> x(10, 1.0);
  an::SampleRecord late;
  late.set_scene(s);
  late.append_com(10, 1.0, 0.1, x, x, x, 2.0);
  late.append_com(0, 0.0, 0.1, x, x, x, 1.0);
  late.append_com(20, 2.0, 0.1, x, x, x, 3.0);
  EXPECT_EQ(late.size(), 30u);
  EXPECT_EQ(late.first_index(), 0u);
  EXPECT_EQ(late.gaps(), 0u);
  an::SampleRecord reset;  // a late subscriber's first batches, then a reset before they went in
  reset.set_scene(s);
  reset.append_com(40, 4.0, 0.1, x, x, x, 5.0);
  reset.append_com(50, 5.0, 0.1, x, x, x, 6.0);
  reset.append_com(0, 0.0, 0.1, x, x, x, 9.0);
  reset.append_com(10, 1.0, 0.1, x, x, x, 10.0);
  EXPECT_EQ(reset.size(), 20u);
  EXPECT_EQ(reset.first_index(), 0u);
  EXPECT_EQ(reset.gaps(), 1u);  // the restart
  EXPECT_EQ(reset.held_batches(), 0u);
}

TEST(SampleRecord, ARestartStartsTheComAccountAgain) {
  an::SampleRecord r;
  r.set_scene(core::load_scene_yaml("dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: floor}\n"));
  const std::vector<double> x(10, 1.0);
  r.append_com(0, 0.0, 0.1, x, x, x);
  r.append_com(20, 2.0, 0.1, x, x, x);      // 10 lost
  r.append_com(0, 0.0, 0.1, x, x, x, 5.0);  // the restart: its producer's clock went on
  r.append_com(10, 1.0, 0.1, x, x, x, 6.0);
  r.append_com(0, 0.0, 0.1, x, x, x, 5.0);  // its first batch again: no restart
  EXPECT_EQ(r.repeated_samples(), 10u);
  EXPECT_EQ(r.gaps(), 2u);           // the loss and the restart
  EXPECT_EQ(r.lost_samples(), 10u);  // kept across the restart
  EXPECT_EQ(r.com_received(), 20u);
  EXPECT_EQ(r.com_lost(), 0u);
  EXPECT_EQ(r.com_received() + r.com_lost(), r.com_end());
}

// A noise that doubles halfway leaves every mean alone (E_K, Z) but not the COM's fluctuations:
// the steady-state test sees it in the blocks' variance of Z and mean V_z^2, and no band is
// fitted. Stationary records of the same process and length stay steady: 20 seeds each.
TEST(RecordAnalysis, ANoiseThatChangesIsNotASteadyState) {
  const double dt = 0.1;
  const std::size_t n = 1 << 16;
  const auto analysed = [&](std::uint64_t seed, bool doubled) {
    an::SyntheticRecord r = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, seed);
    if (doubled) {
      const an::SyntheticRecord loud = an::simulate_langevin({2.0, 1.5, 8.0}, dt, n / 2, seed + 1000);
      std::copy(loud.Z.begin(), loud.Z.end(), r.Z.begin() + n / 2);
      std::copy(loud.V.begin(), loud.V.end(), r.V.begin() + n / 2);
    }
    for (double& z : r.Z) z += 10.0;
    an::SampleRecord rec;
    rec.set_scene(unit_thermal_scene());
    rec.append_com(0, 0.0, dt, r.Z, r.V, std::vector<double>(n, 0.5));
    return an::analyze_record(rec, an::AnalysisOptions{});
  };
  int flagged = 0, steady = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const an::RecordAnalysis loud = analysed(seed, true);
    ASSERT_TRUE(loud.steady.steady.has_value());
    if (!*loud.steady.steady) {
      ++flagged;
      EXPECT_NE(loud.steady.note.find("variance of Z"), std::string::npos) << loud.steady.note;
      for (const an::BandFit& b : loud.fits) EXPECT_FALSE(b.free.ok);
    }
    const an::RecordAnalysis calm = analysed(seed, false);
    ASSERT_TRUE(calm.steady.steady.has_value());
    steady += *calm.steady.steady;
    EXPECT_TRUE(*calm.steady.steady) << seed << ": " << calm.steady.note;
  }
  EXPECT_EQ(flagged, 20);
  EXPECT_EQ(steady, 20);
}

// model_ok: the goodness of fit's p-value against 1e-3. Exact records of the Langevin model pass
// (and their p-values are not piled at 0); a COM that is the sum of two such processes, whose
// spectrum no single Lorentzian is, is rejected with its numbers kept and said what they are.
TEST(RecordAnalysis, TheModelCheckPassesTheModelAndRejectsTwoResonances) {
  const double dt = 0.1;
  const std::size_t n = 1 << 16;
  const auto analysed = [&](const an::SyntheticRecord& r) {
    an::SampleRecord rec;
    rec.set_scene(unit_thermal_scene());
    std::vector<double> Z = r.Z;
    for (double& z : Z) z += 10.0;
    rec.append_com(0, 0.0, dt, Z, r.V, std::vector<double>(n, 0.5));
    return an::analyze_record(rec, an::AnalysisOptions{});
  };
  int passed = 0, below_01 = 0, fitted = 0;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    const an::RecordAnalysis a = analysed(an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, seed));
    for (const an::BandFit& b : a.fits) {
      if (!b.free.ok) continue;
      ++fitted;
      ASSERT_TRUE(b.free.model_ok().has_value());
      passed += *b.free.model_ok();
      below_01 += b.free.gof_p_value < 0.1;
      EXPECT_EQ(an::model_message(b), "");
    }
  }
  RecordProperty("model_ok", std::to_string(passed) + " of " + std::to_string(fitted));
  RecordProperty("p_below_0.1", std::to_string(below_01));
  ASSERT_GE(fitted, 50);
  EXPECT_GE(passed, fitted - 1);                    // one in a thousand is rejected by chance
  EXPECT_LE(below_01, int(0.25 * double(fitted)));  // ~10 % for a calibrated statistic
  EXPECT_GE(below_01, 1);
  an::SyntheticRecord two = an::simulate_langevin({0.3, 0.7, 1.0}, dt, n, 77);
  const an::SyntheticRecord fast = an::simulate_langevin({0.5, 3.0, 9.0}, dt, n, 78);
  for (std::size_t j = 0; j < n; ++j) two.Z[j] += fast.Z[j], two.V[j] += fast.V[j];
  const an::RecordAnalysis a = analysed(two);
  ASSERT_FALSE(a.fits.empty());
  const an::BandFit& b = a.fits.front();
  ASSERT_TRUE(b.free.ok) << b.free.message;
  ASSERT_TRUE(b.free.model_ok().has_value());
  EXPECT_FALSE(*b.free.model_ok()) << b.free.gof_chi2_per_dof;
  EXPECT_TRUE(std::isfinite(b.mu_hat.value));  // the projection's numbers are kept
  EXPECT_NE(an::model_message(b).find("rejected"), std::string::npos);
  const nlohmann::json j = an::to_json(a);
  EXPECT_EQ(j["fits"][0]["model_ok"], false);
  EXPECT_EQ(j["model_ok"], false);
}

// analyze_record with the GLE asked for: each band's JSON carries its gle object, the memory of
// an exact GLE record found in the scaled units the Markovian fit uses (c = g = 1 here); not
// asked for, no band has one.
TEST(RecordAnalysis, TheGleIsFittedInEveryBandOnlyWhenAskedFor) {
  const double dt = 0.1;
  const std::size_t n = 1 << 17;
  const an::GleParams truth{1.5, 0.6, 1.2, 4.0, 1.5, 1.5 * 1.2 / (0.6 * 16.0)};
  an::SyntheticRecord r = an::simulate_gle(truth, dt, n, 41);
  for (double& z : r.Z) z += 10.0;
  an::SampleRecord rec;
  rec.set_scene(unit_thermal_scene());
  rec.append_com(0, 0.0, dt, r.Z, r.V, std::vector<double>(n, 0.5));
  an::AnalysisOptions o;
  o.bands = {{0.05, 8.0}, {0.2, 8.0}};
  EXPECT_FALSE(an::to_json(an::analyze_record(rec, o))["fits"][0].contains("gle"));
  o.gle = true;
  const nlohmann::json j = an::to_json(an::analyze_record(rec, o));
  ASSERT_EQ(j["fits"].size(), 2u);
  for (const auto& f : j["fits"]) ASSERT_TRUE(f.contains("gle")) << f.dump();
  const nlohmann::json& g = j["fits"][0]["gle"];
  ASSERT_TRUE(g["ok"].get<bool>()) << g.dump();
  EXPECT_LT(g["lr_p_value"].get<double>(), 1e-3);
  EXPECT_NEAR(g["tau_hat"].get<double>(), truth.tau, 4.0 * g["tau_hat_err"].get<double>());
  EXPECT_NEAR(g["gamma1_hat"].get<double>(), truth.gamma1, 4.0 * g["gamma1_hat_err"].get<double>());
  EXPECT_NEAR(g["mu_hat_at_zero"].get<double>(), truth.gamma0 + truth.gamma1, 0.5);
  EXPECT_EQ(g["errors"], "model");  // the GLE describes its own record
}

// The partial spectrum through the record's path (stream accumulator, segments, JSON): only when
// asked; on a record whose E_K follows the slow force, the oscillator's own Omega and mu; and the
// same numbers whether the samples come at once or in batches.
TEST(RecordAnalysis, ThePartialFitIsTheOscillatorsOwnAndStreamsAsItAnalysesWhole) {
  const double dt = 0.05;
  const std::size_t n = 1 << 17;
  const an::GleParams truth{1.5, 2.0, 0.0, 4.0, 1.0, 3.0 / 16.0};
  an::SyntheticRecord r = an::simulate_gle(truth, dt, n, 43);
  for (double& z : r.Z) z += 10.0;
  std::vector<double> E_K(n);  // c = g = 1 on average; the force seen through the bed's energy
  for (std::size_t k = 0; k < n; ++k) E_K[k] = 0.5 + 0.01 * r.Y[k];
  an::AnalysisOptions o;
  o.bands = {{0.2, 8.0}};
  const auto analyse = [&](std::size_t batch) {
    an::SampleRecord rec;
    rec.set_scene(unit_thermal_scene());
    rec.configure(o, nullptr, true);  // what the accumulation needs of the options, as analyze_bag sets it
    for (std::size_t at = 0; at < n; at += batch) {
      const std::size_t m = std::min(batch, n - at);
      rec.append_com(at, double(at) * dt, dt, std::vector<double>(r.Z.begin() + at, r.Z.begin() + at + m),
                     std::vector<double>(r.V.begin() + at, r.V.begin() + at + m),
                     std::vector<double>(E_K.begin() + at, E_K.begin() + at + m));
    }
    return an::to_json(an::analyze_record(rec, o));
  };
  EXPECT_FALSE(analyse(n)["fits"][0].contains("partial"));
  o.partial = true;
  const nlohmann::json whole = analyse(n);
  const nlohmann::json& p = whole["fits"][0]["partial"];
  ASSERT_TRUE(p["ok"].get<bool>()) << p.dump();
  EXPECT_GE(p["segments"].get<int>(), 8);
  EXPECT_NEAR(p["omega_hat"].get<double>(), truth.Omega, 4.0 * p["omega_hat_err"].get<double>()) << p.dump();
  EXPECT_NEAR(p["mu_hat"].get<double>(), truth.gamma0, 4.0 * p["mu_hat_err"].get<double>()) << p.dump();
  // Z's coherence with the force is S_YY / (A + S_YY), S_YY = B tau^2 / (1 + w^2 tau^2); its
  // Bartlett estimate from m segments reads (1 - c)^2 / m high.
  const double m = p["segments"].get<double>(), T = 2.0 * M_PI / (whole["segment_length"].get<double>() * dt);
  double expected = 0.0;
  int count = 0;
  for (double w = T; w <= 8.0; w += T) {
    if (w < 0.2) continue;
    const double S = truth.B * truth.tau * truth.tau / (1.0 + w * w * truth.tau * truth.tau), c = S / (truth.A + S);
    expected += c + (1.0 - c) * (1.0 - c) / m, ++count;
  }
  EXPECT_NEAR(p["coherence"].get<double>(), expected / count, 0.02) << expected / count;
  EXPECT_EQ(p["errors"], "model");
  EXPECT_LT(whole["fits"][0]["gof_p_value"].get<double>(), 1e-3);  // the Markovian model of Z alone is rejected
  EXPECT_EQ(analyse(4099)["fits"][0]["partial"], p);
}
