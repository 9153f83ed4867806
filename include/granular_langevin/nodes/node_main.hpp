// The one main of every node: init without roscpp's SIGINT handler (the node's own stops the
// stream or drains first), construct, run; bad configuration exits 2 naming the field, anything
// else 1, each with one ROS_FATAL line.
#pragma once

#include <ros/ros.h>

#include <cstdio>
#include <exception>

#include "granular_langevin/core/platform/config_error.hpp"

namespace granular_langevin::ros_wrappers {

template <class Node>
int node_main(int argc, char** argv, const char* name) {
  // Line by line into roslaunch's pipe: block-buffered, the two nodes' lines reached the
  // console out of order and late.
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  ros::init(argc, argv, name, ros::init_options::NoSigintHandler);
  // Held outside the try: if the node's constructor throws, its handles go, and the last handle
  // going shuts roscpp down, which would swallow the ROS_FATAL below.
  ros::NodeHandle nh, private_nh("~");
  try {
    Node node{nh, private_nh};
    return node.run();
  } catch (const core::ConfigError& e) {  // a parameter or the scene: names it and its range
    ROS_FATAL("%s", e.what());
    return 2;
  } catch (const std::exception& e) {  // e.g. publishing failed on a pipe's thread
    ROS_FATAL("%s: %s", name, e.what());
    return 1;
  }
}

}  // namespace granular_langevin::ros_wrappers
