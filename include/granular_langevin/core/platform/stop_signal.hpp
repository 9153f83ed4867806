// SIGINT and SIGTERM as a request to stop, not an exit: a program that installs this finishes
// its current step, sends or writes what it has made (telemetry, a bag, a summary), then returns,
// so an interrupted run loses nothing it had made. The ROS nodes add roscpp's shutdown request
// to it (ros_wrappers::stop_gracefully).
#pragma once

#include <atomic>

namespace granular_langevin::core {

void install_stop_signals();                // SIGINT and SIGTERM call request_stop(); SIGXFSZ ignored (a full disk)
void request_stop();                        // async-signal-safe
const std::atomic<bool>& stop_requested();  // set once request_stop() was called

}  // namespace granular_langevin::core
