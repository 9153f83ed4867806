// Scene from ROS parameters: the private parameter ~scene (a YAML file), its keys in the private
// namespace, or both (private keys override the file's). Everything goes through the core's
// one validator, so a bad value gets the same message as in a scene file.
#pragma once

#include <ros/node_handle.h>

#include <set>
#include <string>

#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::ros_wrappers {

// Throws core::SceneError naming the key and the allowed range. `node_keys` are the node's own
// private parameters, which are not scene keys.
core::Scene load_scene_from_params(const ros::NodeHandle& private_nh, const std::set<std::string>& node_keys);

// A node parameter that must be a finite number in [lo, hi]; throws core::ConfigError naming it.
double number_param(const ros::NodeHandle& private_nh, const std::string& key, double fallback, double lo, double hi);

// The same for a whole number (1.5 is refused, not rounded) and for a boolean (only true or
// false: a string such as "abc" is refused, not read as the fallback).
long long integer_param(const ros::NodeHandle& private_nh, const std::string& key, long long fallback, long long lo,
                        long long hi);
bool bool_param(const ros::NodeHandle& private_nh, const std::string& key, bool fallback);

// A node parameter naming a file the node will write ("" if unset: none); throws
// core::ConfigError naming it unless its directory exists and is writable, and, for a
// `summary` (rewritten whole), if it holds a ROS bag.
std::string output_file_param(const ros::NodeHandle& private_nh, const std::string& key, bool summary = true);

// Replaces the file at `path` whole with `text` (nothing if `path` is empty); a failure (a full
// disk) is logged, not thrown: the node runs on, and its topics and log still have the result.
void write_output_file(const std::string& path, const std::string& text);

}  // namespace granular_langevin::ros_wrappers
