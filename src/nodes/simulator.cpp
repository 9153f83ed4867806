// rosrun granular_langevin simulator _scene:=SCENE.yaml [_real_time_factor:=1] ...
#include <ros/ros.h>

#include "granular_langevin/ros/simulator_node.hpp"

int main(int argc, char** argv) {
  ros::init(argc, argv, "simulator", ros::init_options::NoSigintHandler);  // the node's own: it sends first
  // Held outside the try: if the node's constructor throws, its handles go, and the last handle
  // going shuts roscpp down, which would swallow the ROS_FATAL below.
  ros::NodeHandle nh, private_nh("~");
  try {
    granular_langevin::ros_wrappers::SimulatorNode node{nh, private_nh};
    return node.run();
  } catch (const granular_langevin::core::SceneError& e) {
    ROS_FATAL("%s", e.what());  // names the parameter and its allowed range
    return 2;
  } catch (const std::exception& e) {  // e.g. publishing failed on the pipe's thread
    ROS_FATAL("simulator: %s", e.what());
    return 1;
  }
}
