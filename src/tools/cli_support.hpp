// Command-line helpers shared by the tools: every bad argument or scene exits with status 2
// after one message naming the option (or scene key) and its allowed range.
#pragma once

#include <console_bridge/console.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <iostream>
#include <optional>
#include <string>

#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::tools {

// Whether `text` is written as a plain decimal number (digits, one point, an exponent):
// strtod also takes hexadecimal ("0x10" read as 16), "inf" and "nan".
inline bool is_decimal(const std::string& text, bool integer) {
  const std::string allowed = integer ? "0123456789+-" : "0123456789+-.eE";
  return !text.empty() && text.find_first_not_of(allowed) == std::string::npos &&
         text.find_first_of("0123456789") != std::string::npos;
}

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
        if (used != text.size() || used == 0 || !is_decimal(text, false))
          return "'" + text + "' is not a decimal number";
        const bool ok = std::isfinite(v) && (inclusive ? v >= lo : v > lo);
        return ok ? std::string() : "must be a finite number " + range + ", got " + text;
      },
      range);
}

// A whole number in [lo, hi], written in decimal digits: "1.5", "-1" (for an unsigned option)
// and values past hi are refused, not rounded, wrapped or clamped.
inline CLI::Validator whole_number(long long lo, long long hi) {
  const std::string range = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        long long v = 0;
        std::size_t used = 0;
        try {
          v = std::stoll(text, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != text.size() || !is_decimal(text, true) || v < lo || v > hi)
          return "must be " + range + ", got " + text;
        return std::string();
      },
      range);
}

// An output path given on the command line: not empty.
inline CLI::Validator output_path() {
  return CLI::Validator(
      [](std::string& text) -> std::string { return text.empty() ? "needs a file path, got ''" : std::string(); },
      "PATH");
}

// rosbag reports a damaged or unwritable file on stderr through console_bridge before it throws;
// the tools say it in their own one line instead.
inline void quiet_rosbag() { console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE); }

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
  } catch (const core::ConfigError& e) {  // a scene or an option: names it
    std::cerr << tool << ": " << e.what() << "\n";
    return std::nullopt;
  }
}

}  // namespace granular_langevin::tools
