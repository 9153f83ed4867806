#include "granular_langevin/core/platform/stop_signal.hpp"

#include <csignal>

namespace granular_langevin::core {

namespace {
std::atomic<bool> g_stop_requested{false};
static_assert(std::atomic<bool>::is_always_lock_free, "a signal handler may only touch lock-free atomics");
extern "C" void on_stop_signal(int) { request_stop(); }
}  // namespace

void request_stop() { g_stop_requested.store(true); }

void install_stop_signals() {
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  // A file-size limit (ulimit -f) is a full disk: the write fails with EFBIG and the recording
  // stops as on a full disk, where SIGXFSZ's default killed the process without a summary.
  std::signal(SIGXFSZ, SIG_IGN);
}

const std::atomic<bool>& stop_requested() { return g_stop_requested; }

}  // namespace granular_langevin::core
