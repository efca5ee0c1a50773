#pragma once
// What the four daemons (tn-driver, tn-mapper, tn-planner, tn-tracker) share around their cores:
// systemd notification, the watchdog, the debug stall hook, the one fatal error line, and finding
// a config file. The daemon's `main` wires its topics to its library core; this is the rest.
//
//   tn::node::notify("READY=1");          // sd_notify when built with libsystemd, else a no-op
//   tn::node::install_stall_hook();       // SIGUSR2 -> the next maybe_stall() blocks once
//   tn::node::Watchdog wd;
//   while (running) { tn::node::maybe_stall("tn-x"); wd.feed(); ... }   // the main loop
//   if (!cfg) return tn::node::fail(2, cfg.status());   // "<3>tn-x: file:line: key ..." under journald
//
// The stall lasts $TN_DEBUG_STALL_S seconds (default 3, [0, 600]): a test sends SIGUSR2 and sees
// WATCHDOG=1 stop for that long, because the watchdog is fed only from the daemon's main loop.
#include <chrono>
#include <string>

#include "tn/core/status.hpp"

namespace tn::node {

/// sd_notify(0, state) when the library was built with libsystemd; a no-op otherwise.
void notify(const char* state);
/// True when notify() reaches systemd (built with libsystemd).
bool has_systemd();

/// SIGUSR2 makes the next maybe_stall() block once.
void install_stall_hook();
/// Blocks once for $TN_DEBUG_STALL_S s (default 3) after each SIGUSR2; returns true if it did.
bool maybe_stall(const char* who);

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

/// Logs "<daemon>: <message>" as the daemon's one fatal line (error priority, `<3>` under journald)
/// and returns `code` (1 failure, 2 bad input), for `return fail(2, st);` in main.
int fail(const char* daemon, int code, const Status& s);

/// `path` when it exists (or is empty), else the repository's file at that relative path
/// (tn::find_repo_file), else `path` unchanged (the loader then names it in its error).
std::string resolve_path(const std::string& path);

}  // namespace tn::node
