// SIGINT and SIGTERM as a request to stop, not an exit: a program that installs this finishes
// its current step, sends or writes what it has made (telemetry, a bag, a summary), then returns,
// so an interrupted run loses nothing it had made. The ROS nodes init roscpp with
// NoSigintHandler: roscpp's own handler closed their publishers and subscribers at once (the
// simulator lost 8-16 % of a cut run's samples, the analyzer the tail of its queue: README).
#pragma once

#include <atomic>

namespace granular_langevin::core {

void install_stop_signals();                // SIGINT and SIGTERM set the flag
const std::atomic<bool>& stop_requested();  // set once either signal came

}  // namespace granular_langevin::core
