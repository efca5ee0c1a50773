#pragma once
// CPU load for SITL tests (`tn fly --load N`, `tn latency --load N`): N child processes that spin
// on the CPU until this object is destroyed. They are forked from the caller, so they run at its
// nice level and scheduling policy (the daemons' too: tn fly starts them the same way), and die
// with it (PR_SET_PDEATHSIG) should it be killed itself.

#include <signal.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <vector>

namespace tn::sitl {

class BusyLoad {
 public:
  BusyLoad() = default;
  /// Starts `n` busy processes (n ≤ 0: none).
  explicit BusyLoad(int n) {
    const pid_t parent = ::getpid();
    for (int i = 0; i < n; ++i) {
      const pid_t pid = ::fork();
      if (pid == 0) {
        // The child of a multi-threaded process: only async-signal-safe calls from here on.
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (::getppid() != parent) ::_exit(0);
        volatile unsigned long spin = 0;
        for (;;) spin = spin + 1;
      }
      if (pid > 0) pids_.push_back(pid);
    }
  }
  BusyLoad(const BusyLoad&) = delete;
  BusyLoad& operator=(const BusyLoad&) = delete;
  ~BusyLoad() { stop(); }

  /// Kills and reaps every busy process.
  void stop() {
    for (const pid_t p : pids_) ::kill(p, SIGKILL);
    for (const pid_t p : pids_) ::waitpid(p, nullptr, 0);
    pids_.clear();
  }
  int count() const { return static_cast<int>(pids_.size()); }
  const std::vector<pid_t>& pids() const { return pids_; }

 private:
  std::vector<pid_t> pids_;
};

}  // namespace tn::sitl
