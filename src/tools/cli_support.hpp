// Command-line helpers shared by the tools: every bad argument or scene exits with status 2
// after one message naming the option (or scene key) and its allowed range.
#pragma once

#include <CLI/CLI.hpp>

#include <cmath>
#include <iostream>
#include <optional>
#include <string>

#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::tools {

// A finite number above lo (or at least lo when inclusive); CLI11's own range checks print the
// largest double as the upper end, which tells a user nothing.
inline CLI::Validator number_above(double lo, bool inclusive = false) {
  const std::string range = (inclusive ? ">= " : "> ") + CLI::detail::to_string(lo);
  return CLI::Validator(
      [lo, inclusive, range](std::string& text) -> std::string {
        double v = 0.0;
        std::size_t used = 0;
        try {
          v = std::stod(text, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != text.size() || used == 0) return "'" + text + "' is not a number";
        const bool ok = std::isfinite(v) && (inclusive ? v >= lo : v > lo);
        return ok ? std::string() : "must be a finite number " + range + ", got " + text;
      },
      range);
}

// Parses the arguments: -1 to go on, else the exit status (0 after --help, 2 for a bad one).
inline int parse_arguments(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  return -1;
}

// The scene file, or nothing after one line "TOOL: message" naming the bad key (exit with 2).
inline std::optional<core::Scene> load_scene_or_report(const std::string& tool, const std::string& path) {
  try {
    return core::load_scene_file(path);
  } catch (const core::SceneError& e) {
    std::cerr << tool << ": " << e.what() << "\n";
    return std::nullopt;
  }
}

}  // namespace granular_langevin::tools
