// simulate SCENE.yaml [--duration T] [--seed S] [--json] [--bag OUT.bag | --profile BIN]
//          [--replicas K [--threads T]]: a batch run without a ROS master; with --bag, the sample
// stream is written to a bag instead of averaged; with --profile, the summary adds the height
// profile and the last positions; with --replicas, K independent runs on T threads, merged.
#include <CLI/CLI.hpp>

#include <iostream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "cli_support.hpp"
#include "granular_langevin/core/measure/hard_sphere_box.hpp"
#include "granular_langevin/core/measure/replicas.hpp"
#include "granular_langevin/core/measure/run.hpp"
#include "granular_langevin/core/platform/output_file.hpp"
#include "granular_langevin/core/platform/stop_signal.hpp"
#include "granular_langevin/ros/bag_io.hpp"
#include "granular_langevin/ros/telemetry.hpp"
#include "simulate_replicas.hpp"

int main(int argc, char** argv) {
  namespace core = granular_langevin::core;
  CLI::App app{"Run a granular_langevin scene without a ROS master and print its summary"};
  std::string scene_path;
  double duration = 0.0;
  long long seed = -1;
  bool json = false;
  std::string bag;
  std::size_t samples_per_message = granular_langevin::ros_wrappers::kDefaultSamplesPerMessage;
  double profile_bin = 0.0;  // [d]
  app.add_option("scene", scene_path, "scene YAML file")->required();
  app.add_option("--duration", duration, "averaged simulated time, overrides the scene's")
      ->check(granular_langevin::tools::number_above(0.0));
  // The scene's own range for its seed: a bag of a larger one would not load back.
  app.add_option("--seed", seed, "random seed, overrides the scene's")
      ->check(granular_langevin::tools::whole_number(0, core::kMaxSeed));
  app.add_flag("--json", json, "print one JSON object");
  app.add_option("--bag", bag, "write the sample stream to this new bag (same topics as the node)")
      ->check(granular_langevin::tools::output_path());
  bool overwrite = false;
  app.add_flag("--overwrite", overwrite, "let --bag replace an existing file");
  app.add_option("--samples-per-message", samples_per_message, "samples per telemetry message")
      ->check(granular_langevin::tools::whole_number(1, 1000000));
  app.add_option("--profile", profile_bin,
                 "add the time-averaged density against height (bins of this width, in d) and the "
                 "last positions to the summary")
      ->check(granular_langevin::tools::number_above(0.0))
      ->excludes("--bag");
  int replicas = 1, threads = 0;
  app.add_option("--replicas", replicas,
                 "independent replicas (replica k's seed derived from the scene's), merged in one summary; "
                 "with --bag, one bag per replica (OUT_r0.bag ...) and their merged analysis")
      ->check(granular_langevin::tools::whole_number(1, 4096));
  app.add_option("--threads", threads, "threads for the replicas (default: one each, at most the cores)")
      ->check(granular_langevin::tools::whole_number(1, 4096))
      ->needs("--replicas");
  if (const int status = granular_langevin::tools::parse_arguments(app, argc, argv); status >= 0) return status;
  if (threads == 0) threads = core::default_replica_threads(replicas);
  granular_langevin::tools::quiet_rosbag();

  if (!bag.empty() && granular_langevin::core::same_file_path(bag, scene_path)) {
    std::cerr << "simulate: --bag " << bag << ": is the scene file itself; name another file\n";
    return 2;
  }
  const std::optional<core::Scene> loaded = granular_langevin::tools::load_scene_or_report("simulate", scene_path);
  if (!loaded) return 2;
  core::Scene scene = *loaded;
  if (duration > 0.0) scene.duration = duration;
  if (seed >= 0) scene.seed = static_cast<std::uint64_t>(seed);

  const auto print = [json](const nlohmann::json& j) {
    if (json) {
      std::cout << j.dump() << "\n";
    } else {
      for (const auto& [key, value] : j.items()) std::cout << key << ": " << value << "\n";
    }
  };
  if (scene.boundary.type == core::BoundaryType::PeriodicBox) {
    const std::pair<bool, const char*> stream_options[] = {
        {!bag.empty(), "--bag"}, {profile_bin > 0.0, "--profile"}, {replicas > 1, "--replicas"}};
    for (const auto& [given, option] : stream_options)
      if (given) {
        std::cerr << "simulate: " << option
                  << ": not for a periodic_box scene (it has no centre of mass to stream, profile or merge)\n";
        return 2;
      }
    try {
      const core::BoxSummary summary = core::run_box(scene);
      std::ostringstream what;
      what << summary.blocks_completed << " of " << scene.blocks << " averaging blocks complete";
      if (const std::string note = core::early_stop_note(summary.stop_reason, summary.end_time, scene, what.str());
          !note.empty())
        std::cerr << "simulate: " << note << "\n";
      print(core::to_json(summary));
    } catch (const core::ConfigError& e) {
      std::cerr << "simulate: " << e.what() << "\n";
      return 2;
    }
    return 0;
  }
  if (replicas > 1) {
    if (profile_bin > 0.0) {
      std::cerr << "simulate: --profile: with one replica only (--replicas " << replicas << ")\n";
      return 2;
    }
    return granular_langevin::tools::run_replicas(scene, replicas, threads, bag, overwrite, samples_per_message, json);
  }
  try {
    nlohmann::json j;
    std::string early_stop;     // a run or stream that ended before its duration says so on stderr
    std::string jammed;         // and one that ended nearly jammed
    bool write_failed = false;  // the bag's disk filled up (or the like) mid-stream
    if (!bag.empty()) {
      // Ctrl-C stops the stream; the bag is closed and stays readable.
      core::install_stop_signals();
      try {
        j = granular_langevin::ros_wrappers::write_bag(scene, bag, samples_per_message, core::stop_requested(),
                                                       &early_stop, &jammed, overwrite);
      } catch (const std::invalid_argument& e) {  // the bag cannot be written there
        std::cerr << "simulate: --bag " << e.what() << "\n";
        return 2;
      }
      if (!j.value("bag_complete", true)) write_failed = true;
      if (j.value("steady", nlohmann::json()) == false)
        std::cerr << "simulate: " << j.value("steady_note", std::string()) << "\n";
    } else {
      core::RunOptions options;
      options.profile_bin = profile_bin * scene.diameter;
      const core::RunSummary summary = core::run_scene(scene, options);
      early_stop = core::early_stop_note(summary);
      if (const std::string note = core::steady_state_note(summary); !note.empty())
        std::cerr << "simulate: " << note << "\n";
      jammed = core::jammed_note(summary);
      j = core::to_json(summary);
    }
    if (!jammed.empty()) std::cerr << "simulate: " << jammed << "\n";
    if (!early_stop.empty()) std::cerr << "simulate: " << early_stop << "\n";
    print(j);
    if (write_failed) {  // the summary above still says what the bag holds
      std::cerr << "simulate: --bag " << bag << ": " << j.value("bag_error", std::string("write failed"))
                << "; the stream stopped there. The bag holds " << j.value("bag_messages", 0) << " whole batches ("
                << j.value("bag_samples", 0) << " samples): `rosbag reindex " << bag << "` makes them readable\n";
      return 1;
    }
  } catch (const core::ConfigError& e) {  // a scene or an option: names it
    std::cerr << "simulate: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {  // e.g. a disk that fills up while the bag is written
    std::cerr << "simulate: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
