// error_vs_runtime SCENE.yaml --durations T1,T2,... --replicas R [--threads K]: how fast each
// estimate converges. For every duration, R independent runs (seeds 1..R) stream the scene's
// samples into the analysis in process (no bag, no master); the scatter over the replicas is the
// error at that run time, reported against simulated time (in c/g) and wall seconds, beside the
// mean reported error of one run. Prints JSON (one object per duration and estimate).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <iostream>
#include <mutex>
#include <thread>

#include "cli_support.hpp"
#include "granular_langevin/analysis/record_analysis.hpp"
#include "granular_langevin/core/measure/sample_stream.hpp"

namespace an = granular_langevin::analysis;
namespace core = granular_langevin::core;

namespace {

// The estimates followed, with their one-run errors, from one analysis.
std::vector<std::pair<std::string, core::Estimate>> estimates(const an::RecordAnalysis& a) {
  std::vector<std::pair<std::string, core::Estimate>> e = {{"E_K", a.E_K}, {"Z_mean", a.Z_mean}, {"K_CM", a.K_CM}};
  if (!a.fits.empty()) {
    e.push_back({"mu_hat", a.fits[0].mu_hat});
    e.push_back({"omega_hat", a.fits[0].omega_hat});
  }
  if (a.plate) {
    e.push_back({"zeta", a.plate->zeta});
    e.push_back({"P_b", a.plate->P_b});
    e.push_back({"K_CM_over_E_K", a.plate->K_CM_over_E_K});
  }
  if (a.thermal) e.push_back({"K_CM_over_kT_half", a.thermal->K_CM_over_kT_half});
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Error of each estimate against run time, from independent replicas"};
  std::string path;
  std::vector<double> durations;
  int replicas = 8;
  unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  app.add_option("scene", path, "scene YAML")->required();
  app.add_option("--durations", durations, "averaged simulated times")
      ->delimiter(',')
      ->required()
      ->check(granular_langevin::tools::number_above(0.0));
  app.add_option("--replicas", replicas, "independent runs per duration")->check(CLI::Range(2, 10000));
  app.add_option("--threads", threads, "runs in parallel")->check(CLI::Range(1u, 1024u));
  if (const int status = granular_langevin::tools::parse_arguments(app, argc, argv); status >= 0) return status;
  const std::optional<core::Scene> loaded = granular_langevin::tools::load_scene_or_report("error_vs_runtime", path);
  if (!loaded) return 2;
  const core::Scene base = *loaded;
  nlohmann::json out = nlohmann::json::array();
  for (const double T : durations) {
    struct Run {
      std::vector<std::pair<std::string, core::Estimate>> e;
      double wall = 0.0, sim_c_over_g = 0.0;
      bool collapsed = false;
    };
    std::vector<Run> runs(replicas);
    std::atomic<int> next{0};
    const auto worker = [&] {
      for (int k; (k = next++) < replicas;) {
        core::Scene s = base;
        s.duration = T;
        s.seed = std::uint64_t(k + 1);
        const auto t0 = std::chrono::steady_clock::now();
        core::SampleStream stream(s);
        an::SampleRecord rec;
        rec.set_scene(s);
        an::stream_into(stream, rec);
        const an::RecordAnalysis a = an::analyze_record(rec, an::AnalysisOptions{});
        runs[k].wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        runs[k].e = estimates(a);
        runs[k].sim_c_over_g = a.sim_time_c_over_g;
        runs[k].collapsed = stream.collapsed();
      }
    };
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
    // Collapsed runs are excluded, as the paper did.
    std::vector<const Run*> good;
    for (const Run& r : runs)
      if (!r.collapsed && !r.e.empty()) good.push_back(&r);
    nlohmann::json row;
    row["duration"] = T;
    row["replicas"] = good.size();
    row["collapsed"] = replicas - int(good.size());
    double wall = 0.0, simg = 0.0;
    for (const Run* r : good) wall += r->wall / good.size(), simg += r->sim_c_over_g / good.size();
    row["wall_seconds"] = wall;
    row["sim_time_c_over_g"] = simg;
    if (good.size() >= 2) {
      for (std::size_t q = 0; q < good.front()->e.size(); ++q) {
        // Over the runs that measured it: a fit that could not tell reports NaN, not a number.
        double s = 0, s2 = 0, rep = 0, n = 0;
        for (const Run* r : good) {
          const core::Estimate& e = r->e[q].second;
          if (!std::isfinite(e.value) || !std::isfinite(e.error)) continue;
          s += e.value, s2 += e.value * e.value, rep += e.error, ++n;
        }
        nlohmann::json& est = row["estimates"][good.front()->e[q].first];
        est["measured"] = n;  // of the runs
        if (n < 2) continue;
        const double mean = s / n;
        const double sd = std::sqrt(std::max(0.0, s2 / n - mean * mean) * n / (n - 1));
        est["mean"] = mean, est["scatter"] = sd, est["relative_error"] = sd / std::abs(mean), est["reported"] = rep / n;
      }
    }
    out.push_back(row);
    std::cerr << "duration " << T << ": " << good.size() << " runs, " << wall << " s each\n";
  }
  std::cout << out.dump() << "\n";
  return 0;
}
