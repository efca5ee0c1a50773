#pragma once
// Shared by the four daemons: systemd notification and the debug stall hook.
//
//   tn::daemon::notify("READY=1");        // sd_notify when built with libsystemd, else a no-op
//   tn::daemon::install_stall_hook();     // SIGUSR2 -> the next maybe_stall() blocks once
//   while (running) { tn::daemon::maybe_stall(); tn::daemon::watchdog(); ... }   // the main loop
//
// The stall lasts $TN_DEBUG_STALL_S seconds (default 3, [0, 600]): a test sends SIGUSR2 and sees
// WATCHDOG=1 stop for that long, because the watchdog is fed only from the daemon's main loop.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <thread>

#if TN_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

#include "tn/core/log.hpp"

namespace tn::daemon {

inline void notify(const char* state) {
#if TN_HAVE_SYSTEMD
  sd_notify(0, state);
#else
  (void)state;
#endif
}

inline std::atomic<bool>& stall_requested() {
  static std::atomic<bool> flag{false};
  return flag;
}

inline void install_stall_hook() {
  (void)stall_requested();  // constructed before the handler can run
  struct sigaction sa {};
  sa.sa_handler = [](int) { stall_requested().store(true); };
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  ::sigaction(SIGUSR2, &sa, nullptr);
}

/// Blocks once for $TN_DEBUG_STALL_S s (default 3) after each SIGUSR2; returns true if it did.
inline bool maybe_stall(const char* who) {
  if (!stall_requested().exchange(false)) return false;
  double s = 3.0;
  if (const char* e = std::getenv("TN_DEBUG_STALL_S"); e && *e) {
    char* end = nullptr;
    const double v = std::strtod(e, &end);
    if (end && *end == '\0' && v >= 0 && v <= 600) s = v;
  }
  log::warn(who, ": SIGUSR2: stalling the main loop for ", s, " s (debug hook)");
  std::this_thread::sleep_for(std::chrono::duration<double>(s));
  return true;
}

/// WATCHDOG=1 at most every `period_s` (steady clock); call from the main loop.
class Watchdog {
 public:
  explicit Watchdog(double period_s = 0.1) : period_(std::chrono::duration<double>(period_s)) {}
  void feed() {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < period_) return;
    last_ = now;
    notify("WATCHDOG=1");
  }

 private:
  std::chrono::duration<double> period_;
  std::chrono::steady_clock::time_point last_{};
};

}  // namespace tn::daemon
