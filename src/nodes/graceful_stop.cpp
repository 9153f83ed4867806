#include "granular_langevin/nodes/graceful_stop.hpp"

#include <ros/ros.h>
#include <ros/xmlrpc_manager.h>

#include <csignal>
#include <fstream>
#include <iterator>
#include <string>

#include <unistd.h>

#include "granular_langevin/core/platform/stop_signal.hpp"

namespace granular_langevin::ros_wrappers {

namespace {
// In place of roscpp's "shutdown" handler (which shuts roscpp down from the XML-RPC thread):
// params are (caller_id, reason); the reply is roscpp's own (1, "", 0).
void on_shutdown_request(XmlRpc::XmlRpcValue& params, XmlRpc::XmlRpcValue& result) {
  std::string reason;
  if (params.getType() == XmlRpc::XmlRpcValue::TypeArray && params.size() > 1 &&
      params[1].getType() == XmlRpc::XmlRpcValue::TypeString)
    reason = static_cast<std::string>(params[1]);
  ROS_WARN("shutdown requested (%s): finishing what is in hand first", reason.c_str());
  core::request_stop();
  result = ros::xmlrpc::responseInt(1, "", 0);
}
}  // namespace

void stop_gracefully() {
  core::install_stop_signals();
  const ros::XMLRPCManagerPtr& xmlrpc = ros::XMLRPCManager::instance();
  xmlrpc->unbind("shutdown");
  xmlrpc->bind("shutdown", on_shutdown_request);
}

bool end_parent_launch() {
  const pid_t parent = getppid();
  std::ifstream cmdline("/proc/" + std::to_string(parent) + "/cmdline");
  const std::string args((std::istreambuf_iterator<char>(cmdline)), std::istreambuf_iterator<char>());
  if (parent <= 1 || args.find("roslaunch") == std::string::npos) return false;
  return kill(parent, SIGINT) == 0;
}

}  // namespace granular_langevin::ros_wrappers
