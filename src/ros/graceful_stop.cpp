#include "granular_langevin/ros/graceful_stop.hpp"

#include <ros/ros.h>
#include <ros/xmlrpc_manager.h>

#include <string>

#include "granular_langevin/core/stop_signal.hpp"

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

}  // namespace granular_langevin::ros_wrappers
