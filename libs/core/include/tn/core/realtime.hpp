#pragma once
// Real-time helpers: SCHED_FIFO priority, CPU affinity and mlockall for the calling thread.
// Where the OS refuses (no CAP_SYS_NICE, RLIMIT_RTPRIO = 0, a container), they fall back to the
// normal scheduler with one log line and report what was applied; they never fail the process.
//
// Priority order across daemons (SCHED_FIFO 1..99): tracker 80 > driver 70 > planner 60 > mapper 50.
// Raise only your own threads, after the DDS participant exists, so DDS threads keep SCHED_OTHER.

#include <string>

#include "tn/core/status.hpp"

namespace tn {

class ConfigNode;

struct RealtimeOptions {
  bool enabled = false;    ///< Master switch; false leaves scheduling untouched.
  int priority = 50;       ///< SCHED_FIFO priority, [1, 99].
  int cpu = -1;            ///< Pin to this CPU, or −1 for no pinning.
  bool lock_memory = false;  ///< mlockall(MCL_CURRENT | MCL_FUTURE) once per process.

  /// Reads `enabled`, `priority`, `cpu`, `lock_memory` from a config map.
  Status load(const ConfigNode& node);
};

struct RealtimeResult {
  bool fifo = false;    ///< SCHED_FIFO was applied.
  bool pinned = false;  ///< Affinity was applied.
  bool locked = false;  ///< Memory is locked.
};

/// Applies `opts` to the calling thread; `what` names the thread in the fallback log line.
RealtimeResult apply_realtime(const RealtimeOptions& opts, const std::string& what);

}  // namespace tn
