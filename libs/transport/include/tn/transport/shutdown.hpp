#pragma once
// SIGINT/SIGTERM → an orderly shutdown. A daemon installs one ShutdownFlag at start, runs its loop
// while `!flag->requested()` (or sleeps in `wait_for`), then returns from main so destructors
// delete the DDS entities (which releases /dev/shm/fastrtps_* — a killed process leaves them).
// A second signal while shutting down ends the process at once (default action).
//
//   auto flag = tn::transport::ShutdownFlag::install();
//   if (!flag) return fail(flag.status());
//   while (!(*flag)->wait_for(0.1)) { ... }

#include <memory>

#include "tn/core/status.hpp"

namespace tn::transport {

class ShutdownFlag {
 public:
  /// Installs the handlers; one ShutdownFlag per process at a time (a second is an error).
  static Expected<std::unique_ptr<ShutdownFlag>> install();
  ~ShutdownFlag();  ///< Restores the previous handlers.
  ShutdownFlag(const ShutdownFlag&) = delete;
  ShutdownFlag& operator=(const ShutdownFlag&) = delete;

  bool requested() const;
  /// The signal that requested shutdown (SIGINT/SIGTERM), -1 for request(), 0 if none.
  int signal() const;
  /// Sleeps until shutdown is requested or `timeout_s` passed; true if requested.
  bool wait_for(double timeout_s) const;
  /// Requests shutdown from code (async-signal-safe).
  void request();

 private:
  ShutdownFlag() = default;
};

}  // namespace tn::transport
