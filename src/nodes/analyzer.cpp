// rosrun granular_langevin analyzer [_bands:=0.2:8,0.5:20] [_window:=262144] [_replicas:=K] ...
#include "granular_langevin/nodes/analyzer_node.hpp"
#include "granular_langevin/nodes/node_main.hpp"

int main(int argc, char** argv) {
  return granular_langevin::ros_wrappers::node_main<granular_langevin::ros_wrappers::AnalyzerNode>(argc, argv,
                                                                                                   "analyzer");
}
