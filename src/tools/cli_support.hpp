// Command-line helpers shared by the tools: every bad argument exits with status 2 (as a bad
// scene does) after one message naming the option and its allowed range.
#pragma once

#include <CLI/CLI.hpp>

#include <cmath>
#include <string>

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

}  // namespace granular_langevin::tools
