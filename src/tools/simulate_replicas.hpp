// simulate --replicas K: K independent replicas of one scene on T threads. Without --bag their
// run summaries merged (core::merge_runs); with --bag OUT.bag, one bag per replica
// (OUT_r0.bag, OUT_r1.bag, ...) and, under "analysis", the merged analysis of those bags:
// analyze_bag OUT_r0.bag OUT_r1.bag ... prints the same.
#pragma once

#include <chrono>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <filesystem>
#include "granular_langevin/core/measure/replicas.hpp"
#include "granular_langevin/core/measure/run.hpp"

#include "granular_langevin/core/platform/output_file.hpp"
#include "granular_langevin/core/platform/stop_signal.hpp"
#include "granular_langevin/ros/bag_io.hpp"

namespace granular_langevin::tools {

inline int run_replicas(const core::Scene& scene, int replicas, int threads, const std::string& bag, bool overwrite,
                        std::size_t samples_per_message, bool json) {
  std::vector<nlohmann::json> parts(static_cast<std::size_t>(replicas));
  std::vector<core::RunSummary> runs(parts.size());        // without --bag
  std::vector<core::StreamSummary> streams(parts.size());  // with it
  std::vector<std::string> paths;
  for (int k = 0; !bag.empty() && k < replicas; ++k) paths.push_back(core::replica_path(bag, k));
  // Every bag's path judged before any work: a refusal of one must not leave the others written.
  if (!bag.empty() && (bag.back() == '/' || std::filesystem::is_directory(bag))) {
    std::cerr << "simulate: --bag " << bag << ": is a directory; name a file (OUT.bag makes OUT_r0.bag ...)\n";
    return 2;
  }
  try {
    for (const std::string& p : paths) core::check_new_file(p, overwrite, "--overwrite");
  } catch (const std::invalid_argument& e) {
    std::cerr << "simulate: --bag " << e.what() << "; no bag written\n";
    return 2;
  }
  try {  // the replicas that run at once must fit together, not each alone
    core::SampleStream::require_memory(
        scene, std::min(replicas, threads > 0 ? threads : core::default_replica_threads(replicas)));
  } catch (const core::SceneError& e) {
    std::cerr << "simulate: " << e.what() << "\n";
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  if (!bag.empty()) core::install_stop_signals();  // Ctrl-C: every bag closed and readable
  try {
    core::for_each_replica(replicas, threads, [&](int k) {
      core::Scene s = scene;
      s.seed = core::replica_seed(scene.seed, k);
      if (bag.empty()) {
        runs[std::size_t(k)] = core::run_scene(s);
        parts[std::size_t(k)] = core::to_json(runs[std::size_t(k)]);
      } else {
        parts[std::size_t(k)] =
            ros_wrappers::write_bag(s, paths[std::size_t(k)], samples_per_message, core::stop_requested(), nullptr,
                                    nullptr, overwrite, &streams[std::size_t(k)]);
      }
    });
  } catch (const std::invalid_argument& e) {  // a bag that cannot be written there
    std::cerr << "simulate: --bag " << e.what() << "\n";
    return 2;
  } catch (const core::ConfigError& e) {  // a scene or an option: names it
    std::cerr << "simulate: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "simulate: " << e.what() << "\n";
    return 1;
  }
  nlohmann::json j = core::fleet_summary(
      bag.empty() ? core::to_json(core::merge_runs(runs)) : core::to_json(core::merge_streams(streams)), parts);
  j["wall_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  j["threads"] = threads;
  bool complete = true;
  if (!bag.empty()) {
    for (const nlohmann::json& p : parts) complete &= p.value("bag_complete", true);
    j["bags"] = paths;
    try {
      j["analysis"] = analysis::to_json(ros_wrappers::analyze_bags(paths, analysis::AnalysisOptions{}));
    } catch (const std::exception& e) {  // e.g. a stream too short to analyse: the bags still stand
      j["analysis_error"] = e.what();
    }
  }
  if (const std::string note = j.value("steady_note", std::string()); !note.empty())
    std::cerr << "simulate: " << note << "\n";
  if (json) {
    std::cout << j.dump() << "\n";
  } else {
    for (const auto& [key, value] : j.items()) std::cout << key << ": " << value << "\n";
  }
  return complete ? 0 : 1;
}

}  // namespace granular_langevin::tools
