// simulate SCENE.yaml [--duration T] [--seed S] [--json]: a batch run without a ROS master.
#include <CLI/CLI.hpp>

#include <iostream>

#include "granular_langevin/core/run.hpp"

int main(int argc, char** argv) {
  namespace core = granular_langevin::core;
  CLI::App app{"Run a granular_langevin scene without a ROS master and print its summary"};
  std::string scene_path;
  double duration = 0.0;
  long long seed = -1;
  bool json = false;
  app.add_option("scene", scene_path, "scene YAML file")->required();
  app.add_option("--duration", duration, "averaged simulated time, overrides the scene's")
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "random seed, overrides the scene's")->check(CLI::NonNegativeNumber);
  app.add_flag("--json", json, "print one JSON object");
  CLI11_PARSE(app, argc, argv);

  core::Scene scene;
  try {
    scene = core::load_scene_file(scene_path);
  } catch (const core::SceneError& e) {
    std::cerr << "simulate: " << e.what() << "\n";
    return 2;
  }
  if (duration > 0.0) scene.duration = duration;
  if (seed >= 0) scene.seed = static_cast<std::uint64_t>(seed);

  try {
    const core::RunSummary summary = core::run_scene(scene);
    const auto j = core::to_json(summary);
    if (json) {
      std::cout << j.dump() << "\n";
    } else {
      for (const auto& [key, value] : j.items()) std::cout << key << ": " << value << "\n";
    }
  } catch (const core::SceneError& e) {
    std::cerr << "simulate: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
