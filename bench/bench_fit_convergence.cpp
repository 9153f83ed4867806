// Error against run time of the Langevin fit (docs/analysis.md): exact synthetic
// records (mu-hat = 2, Omega-hat = 1.5, A-hat = 4, dt-hat = 0.1, band w-hat <= 8, all three free)
// of growing length T-hat; the scatter of the estimates over replicas, the mean reported error,
// the wall seconds per fit, the log-log slope of scatter against T-hat and its constant
// (relative error times sqrt(T-hat)), beside the Fisher prediction (1.52, 0.676, 1.35)/sqrt(T-hat).
// Run: rosrun granular_langevin bench_fit_convergence [--regimes]
// --regimes: instead, a markdown table of fits in under-, critically and over-damped regimes.
// --calibration [REPLICAS]: instead, whether the reported errors are the scatter: exact records
// in every damping regime (high-Q and stiff included) and band from 0.2:8 to 0.02:Nyquist,
// untapered and Hann, fitted as analyze_record fits them; scatter over reported error per
// parameter, bias over scatter, fits failed, and fits reported ok but > 4 sigma off the truth.
// --lengths: instead, wall seconds of one periodogram (FFTW plan and transform) at record lengths
// with large prime factors against the FFT-friendly lengths analyze_record cuts them to, and of
// analyze_record itself on such a record (medians of 3).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <vector>

#include "granular_langevin/analysis/langevin.hpp"
#include "granular_langevin/analysis/periodogram.hpp"
#include "granular_langevin/analysis/record_analysis.hpp"
#include "granular_langevin/analysis/whittle.hpp"

namespace an = granular_langevin::analysis;

namespace {

// Mean, scatter and mean reported error of the three parameters over `reps` exact records.
struct Replicas {
  double mean[3] = {0, 0, 0}, sd[3] = {0, 0, 0}, reported[3] = {0, 0, 0};
  double gof = 0.0;  // mean goodness of fit (chi^2 per dof) of the fits not failed
  int failed = 0;
};

Replicas fit_replicas(const an::LangevinParams& truth, double dt, std::size_t n, int reps, double w_hi) {
  Replicas r;
  double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0};
  for (int k = 0; k < reps; ++k) {
    const an::SyntheticRecord rec = an::simulate_langevin(truth, dt, n + 1, 1000 + k);  // + its end state
    const an::Periodogram p = an::periodogram(rec.Z.data(), n, dt, false, rec.V.data());
    an::WhittleOptions o;
    o.w_hi = w_hi;
    const an::WhittleFit f = an::whittle_fit(p, {}, o, {1.0, 1.0, 1.0});
    if (!f.ok) {
      ++r.failed;
      continue;
    }
    const double v[3] = {f.params.mu, f.params.Omega, f.params.A}, e[3] = {f.mu_err, f.Omega_err, f.A_err};
    for (int a = 0; a < 3; ++a) s[a] += v[a], s2[a] += v[a] * v[a], r.reported[a] += e[a];
    r.gof += f.gof_chi2_per_dof;
  }
  const int good = reps - r.failed;
  r.gof /= good;
  for (int a = 0; a < 3; ++a) {
    r.mean[a] = s[a] / good;
    r.reported[a] /= good;
    r.sd[a] = std::sqrt(std::max(0.0, s2[a] / good - r.mean[a] * r.mean[a]) * good / (good - 1));
  }
  return r;
}

int regimes() {
  struct Case {
    const char* name;
    double mu, Omega, w_hi;
  };
  const Case list[] = {{"underdamped (paper, 2.0, 1.5)", 2.0, 1.5, 8.0},
                       {"underdamped (Fig. 11, 0.6, 1.5)", 0.6, 1.5, 8.0},
                       {"critical (3.0, 1.5)", 3.0, 1.5, 8.0},
                       {"1e-6 off critical", 3.0, 1.5 * (1 + 1e-6), 8.0},
                       {"overdamped (8.0, 1.5)", 8.0, 1.5, 8.0},
                       {"strongly overdamped (40, 1.5), band <= 8", 40.0, 1.5, 8.0},
                       {"strongly overdamped (40, 1.5), band <= 31 (Nyquist)", 40.0, 1.5, 31.0}};
  std::printf(
      "Exact synthetic records, A = 2 mu (FDT, kT = m c^2 = 1), dt-hat = 0.1, T-hat = 8000, end states,\n"
      "band w-hat <= 8 unless stated, all three free, 20 replicas: mean +- scatter (mean reported\n"
      "error) over the fits not flagged as failed (not identifiable in the band); their mean\n"
      "goodness of fit (chi^2 per dof, ~1 when the model describes the band).\n\n");
  std::printf(
      "| regime | mu-hat | Omega-hat | A-hat | failed fits | goodness of fit |\n"
      "|---|---|---|---|---|---|\n");
  for (const Case& g : list) {
    const Replicas r = fit_replicas({g.mu, g.Omega, 2.0 * g.mu}, 0.1, 80000, 20, g.w_hi);
    std::printf("| %s |", g.name);
    const bool any = r.failed < 19;  // a scatter needs two fits
    for (int a = 0; a < 3; ++a) {
      if (any)
        std::printf(" %.4f +- %.4f (%.4f) |", r.mean[a], r.sd[a], r.reported[a]);
      else
        std::printf(" — |");
    }
    if (any)
      std::printf(" %d | %.2f |\n", r.failed, r.gof);
    else
      std::printf(" %d | — |\n", r.failed);
  }
  return 0;
}

// Moment start, as analyze_record's: Var V / Var Z = Omega^2, mu = Omega, A = 2 mu Var V.
an::LangevinParams moment_start(const an::SyntheticRecord& r) {
  double vz = 0, vv = 0, mz = 0;
  for (double z : r.Z) mz += z / double(r.Z.size());
  for (std::size_t j = 0; j < r.Z.size(); ++j) vz += (r.Z[j] - mz) * (r.Z[j] - mz), vv += r.V[j] * r.V[j];
  const double Omega = std::sqrt(vv / vz);
  return {Omega, Omega, 2.0 * Omega * vv / double(r.Z.size())};
}

int calibration(int reps) {
  struct Case {
    const char* name;
    double mu, Omega, T;
  };
  // dt-hat = 0.05 (Nyquist 62.8); A = 2 mu. High Q needs T >> 1 / mu.
  const double dt = 0.05;
  const Case cases[] = {{"underdamped (2, 1.5)", 2.0, 1.5, 2000},
                        {"Fig. 11 (0.6, 1.5)", 0.6, 1.5, 2000},
                        {"critical (3, 1.5)", 3.0, 1.5, 2000},
                        {"overdamped (8, 1.5)", 8.0, 1.5, 2000},
                        {"strongly overdamped (40, 1.5)", 40.0, 1.5, 2000},
                        {"high Q (0.01, 1.5)", 0.01, 1.5, 50000},
                        {"stiff (2, 40)", 2.0, 40.0, 2000}};
  const std::pair<double, double> bands[] = {{0.2, 8.0}, {0.5, 20.0}, {0.05, 30.0}, {0.02, 62.0}};
  std::printf(
      "Exact synthetic records (A = 2 mu, dt-hat = %.2f), %d replicas per row, fitted free from the\n"
      "moment start as analyze_record fits them. Per parameter: scatter over mean reported error,\n"
      "and bias over scatter; 'failed' fits said they cannot tell; '> 4 sigma' counts fits\n"
      "reported ok with any parameter more than 4 reported errors from the truth.\n\n",
      dt, reps);
  std::printf(
      "| regime | T-hat | band | taper | mu | Omega | A | failed | > 4 sigma | goodness of fit |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n");
  int total = 0, beyond = 0;
  std::uint64_t seed = 5000;  // every record its own seed: rows do not share their luck
  for (const Case& c : cases) {
    const an::LangevinParams truth{c.mu, c.Omega, 2.0 * c.mu};
    const std::size_t n = static_cast<std::size_t>(c.T / dt);
    std::vector<an::SyntheticRecord> recs;
    for (int k = 0; k < reps; ++k) recs.push_back(an::simulate_langevin(truth, dt, n, seed++));
    for (const auto& [lo, hi] : bands) {
      for (const bool hann : {false, true}) {
        double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0}, rep[3] = {0, 0, 0}, gof = 0;
        int failed = 0, off = 0;
        for (const an::SyntheticRecord& r : recs) {
          const an::Periodogram p = an::periodogram(r.Z.data(), an::fft_length(n - 1), dt, hann, r.V.data());
          an::WhittleOptions o;
          o.w_lo = lo, o.w_hi = hi;
          const an::WhittleFit f = an::whittle_fit(p, {}, o, moment_start(r));
          ++total;
          if (!f.ok) {
            ++failed;
            continue;
          }
          const double v[3] = {f.params.mu, f.params.Omega, f.params.A}, e[3] = {f.mu_err, f.Omega_err, f.A_err};
          const double t[3] = {truth.mu, truth.Omega, truth.A};
          bool far = false;
          for (int a = 0; a < 3; ++a) {
            s[a] += v[a], s2[a] += v[a] * v[a], rep[a] += e[a];
            far |= std::abs(v[a] - t[a]) > 4.0 * e[a];
          }
          off += far, beyond += far;
          gof += f.gof_chi2_per_dof;
        }
        const int good = reps - failed;
        std::printf("| %s | %.0f | %g:%g | %s |", c.name, c.T, lo, hi, hann ? "Hann" : "none");
        const double t[3] = {truth.mu, truth.Omega, truth.A};
        for (int a = 0; a < 3; ++a) {
          if (good < 3) {
            std::printf(" — |");
            continue;
          }
          const double mean = s[a] / good;
          const double sd = std::sqrt(std::max(0.0, s2[a] / good - mean * mean) * good / (good - 1));
          std::printf(" %.2f, %+.2f |", sd / (rep[a] / good), (mean - t[a]) / sd);
        }
        std::printf(" %d | %d | %.2f |\n", failed, off, good > 0 ? gof / good : 0.0);
        std::fflush(stdout);
      }
    }
  }
  std::printf("\n%d fits, %d reported ok beyond 4 sigma\n", total, beyond);
  return 0;
}

double median_seconds(const std::function<void()>& run) {
  double t[3];
  for (double& x : t) {
    const auto t0 = std::chrono::steady_clock::now();
    run();
    x = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  std::sort(t, t + 3);
  return t[1];
}

int lengths() {
  const double dt = 0.1;
  std::printf(
      "| n | largest prime factor | periodogram at n [s] | fft_length(n) | periodogram there [s] | "
      "analyze_record at n [s] |\n|---|---|---|---|---|---|\n");
  for (const std::size_t n : {1000003ul, 4000037ul, 8000024ul, 10000019ul}) {
    const an::SyntheticRecord r = an::simulate_langevin({2.0, 1.5, 4.0}, dt, n, 7);
    std::size_t rest = n, largest = 1;
    for (std::size_t p = 2; p * p <= rest; ++p)
      while (rest % p == 0) rest /= p, largest = p;
    largest = std::max(largest, rest);
    const std::size_t L = an::fft_length(n);
    const double at_n = median_seconds([&] { an::periodogram(r.Z.data(), n, dt); });
    const double at_L = median_seconds([&] { an::periodogram(r.Z.data(), L, dt); });
    an::SampleRecord rec;
    rec.set_scene(granular_langevin::core::load_scene_yaml(
        "dimension: 1\nN: 1\nrestitution: 1\nduration: 1\nboundary: {type: thermal_wall, temperature: 0.5}\n"));
    rec.append_com(0, 0.0, dt, r.Z, r.V, std::vector<double>(n, 0.5));
    const double whole = median_seconds([&] { an::analyze_record(rec, an::AnalysisOptions{}); });
    std::printf("| %zu | %zu | %.3f | %zu | %.3f | %.3f |\n", n, largest, at_n, L, at_L, whole);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::strcmp(argv[1], "--regimes") == 0) return regimes();
  if (argc > 1 && std::strcmp(argv[1], "--lengths") == 0) return lengths();
  if (argc > 1 && std::strcmp(argv[1], "--calibration") == 0) return calibration(argc > 2 ? std::atoi(argv[2]) : 25);
  const an::LangevinParams truth{2.0, 1.5, 4.0};
  const double dt = 0.1, fisher[3] = {1.52, 0.676, 1.35};
  const char* names[3] = {"mu", "Omega", "A"};
  const std::vector<double> lengths = {500, 2000, 8000, 32000, 128000};
  std::vector<double> logT, logErr[3];
  std::printf("%9s %5s | %-32s | %-32s | %-32s | %9s\n", "T-hat", "reps", "mu: scatter / reported / bias",
              "Omega: scatter / reported / bias", "A: scatter / reported / bias", "s per fit");
  for (const double T : lengths) {
    const std::size_t n = static_cast<std::size_t>(T / dt);
    const int reps = T > 50000 ? 16 : 40;
    double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0}, rep[3] = {0, 0, 0}, wall = 0.0;
    for (int k = 0; k < reps; ++k) {
      const an::SyntheticRecord r = an::simulate_langevin(truth, dt, n + 1, 1000 + k);  // + its end state
      const auto t0 = std::chrono::steady_clock::now();
      const an::Periodogram p = an::periodogram(r.Z.data(), n, dt, false, r.V.data());
      an::WhittleOptions o;
      o.w_hi = 8.0;
      const an::WhittleFit f = an::whittle_fit(p, {}, o, {1.0, 1.0, 1.0});
      wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double v[3] = {f.params.mu, f.params.Omega, f.params.A}, e[3] = {f.mu_err, f.Omega_err, f.A_err};
      for (int a = 0; a < 3; ++a) s[a] += v[a], s2[a] += v[a] * v[a], rep[a] += e[a] / reps;
    }
    const double tv[3] = {truth.mu, truth.Omega, truth.A};
    std::printf("%9.0f %5d |", T, reps);
    logT.push_back(std::log(T));
    for (int a = 0; a < 3; ++a) {
      const double mean = s[a] / reps;
      const double sd = std::sqrt(std::max(0.0, s2[a] / reps - mean * mean) * reps / (reps - 1));
      logErr[a].push_back(std::log(sd / tv[a]));
      std::printf(" %8.4f / %8.4f / %+7.4f      |", sd / tv[a], rep[a] / tv[a], (mean - tv[a]) / tv[a]);
    }
    std::printf(" %9.4f\n", wall / reps);
  }
  std::printf("\nrelative error = C / sqrt(T-hat)^(-2 slope): least squares over the lengths above\n");
  for (int a = 0; a < 3; ++a) {
    double mx = 0, my = 0;
    for (std::size_t i = 0; i < logT.size(); ++i) mx += logT[i], my += logErr[a][i];
    mx /= logT.size(), my /= logT.size();
    double sxy = 0, sxx = 0;
    for (std::size_t i = 0; i < logT.size(); ++i)
      sxy += (logT[i] - mx) * (logErr[a][i] - my), sxx += (logT[i] - mx) * (logT[i] - mx);
    const double slope = sxy / sxx;
    // constant at slope -1/2: mean of rel err * sqrt(T)
    double c = 0;
    for (std::size_t i = 0; i < logT.size(); ++i) c += std::exp(logErr[a][i] + 0.5 * logT[i]) / logT.size();
    std::printf("  %-6s slope %+.3f (expected -0.5), constant %.3f (Fisher, docs/physics.md §6.3: %.3f)\n", names[a],
                slope, c, fisher[a]);
  }
  return 0;
}
