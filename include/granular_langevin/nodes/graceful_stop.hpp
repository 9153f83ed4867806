// The nodes hold data they must still send or analyse when told to stop, so every way of
// stopping one only asks: SIGINT and SIGTERM (Ctrl-C, the end of a launch, kill), and the
// master's XML-RPC shutdown request (`rosnode kill`, a new node of the same name), all set
// core::stop_requested(); the node's loop then finishes and calls ros::shutdown() itself.
// roscpp's own handlers closed the publishers and subscribers at once, so a simulator cut
// mid-stream lost samples it had made, and the analyzer the tail of its queue.
#pragma once

namespace granular_langevin::ros_wrappers {

// Once, after ros::init(..., ros::init_options::NoSigintHandler) and the first NodeHandle, and
// before advertising or subscribing: replacing the XML-RPC handler while a subscriber was
// connecting stalled the simulator's /status for seconds (2 of 5 runs of slow_scene.test;
// 0 of 12 with the handler replaced first).
void stop_gracefully();

// At a stream's end under roslaunch: SIGINT to the roslaunch that started this node, which then
// ends every node of the launch as Ctrl-C does (a required node's exit would print the
// "REQUIRED process has died" banner at a normal end). Under anything else nothing is sent,
// and false returned.
bool end_parent_launch();

}  // namespace granular_langevin::ros_wrappers
