#include "tn/core/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <atomic>
#include <cstring>

#include "tn/core/config.hpp"
#include "tn/core/log.hpp"

namespace tn {

Status RealtimeOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("enabled", enabled));
  TN_RETURN_IF_ERROR(node.get("priority", priority, Range::Closed(1, 99)));
  TN_RETURN_IF_ERROR(node.get("cpu", cpu, Range::Closed(-1, 1023)));
  TN_RETURN_IF_ERROR(node.get("lock_memory", lock_memory));
  return Status::Ok();
}

RealtimeResult apply_realtime(const RealtimeOptions& opts, const std::string& what) {
  RealtimeResult r;
  if (!opts.enabled) return r;
  std::string refused;
  sched_param sp{};
  sp.sched_priority = opts.priority;
  if (int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); e == 0) {
    r.fifo = true;
  } else {
    refused += str(" SCHED_FIFO ", opts.priority, " (", std::strerror(e), ")");
  }
  if (opts.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(opts.cpu, &set);
    if (int e = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); e == 0) {
      r.pinned = true;
    } else {
      refused += str(" cpu ", opts.cpu, " (", std::strerror(e), ")");
    }
  }
  if (opts.lock_memory) {
    static std::atomic<bool> locked{false};
    if (locked.load() || mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      locked = true;
      r.locked = true;
    } else {
      refused += str(" mlockall (", std::strerror(errno), ")");
    }
  }
  if (!refused.empty()) log::warn(what, ": real-time settings refused by the OS, running without:", refused);
  return r;
}

}  // namespace tn
