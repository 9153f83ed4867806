// rosrun granular_langevin simulator _scene:=SCENE.yaml [_real_time_factor:=1] [_replicas:=K] ...
#include "granular_langevin/nodes/node_main.hpp"
#include "granular_langevin/nodes/simulator_node.hpp"

int main(int argc, char** argv) {
  return granular_langevin::ros_wrappers::node_main<granular_langevin::ros_wrappers::SimulatorNode>(argc, argv,
                                                                                                    "simulator");
}
