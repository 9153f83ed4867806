// rosrun granular_langevin analyzer [_bands:=0.2:8,0.5:20] [_window:=262144] ...
#include <ros/ros.h>

#include "granular_langevin/ros/analyzer_node.hpp"

int main(int argc, char** argv) {
  ros::init(argc, argv, "analyzer", ros::init_options::NoSigintHandler);  // the node's own: it drains first
  ros::NodeHandle nh, private_nh("~");  // outside the try: see simulator.cpp
  try {
    granular_langevin::ros_wrappers::AnalyzerNode node{nh, private_nh};
    return node.run();
  } catch (const granular_langevin::core::SceneError& e) {
    ROS_FATAL("%s", e.what());  // names the parameter and its allowed range
    return 2;
  } catch (const std::exception& e) {
    ROS_FATAL("analyzer: %s", e.what());
    return 1;
  }
}
