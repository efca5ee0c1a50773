#pragma once
// What a daemon's core says about itself in its heartbeat, without knowing the message type
// (tn::node maps it to tn_msgs::NodeState), and when the next heartbeat is due: on the tn clock
// (PeriodGate) or on the steady clock (WallGate).
#include <algorithm>
#include <chrono>

#include "tn/core/clock.hpp"

namespace tn {

enum class Health { kStarting, kRunning, kDegraded, kStopping };

/// Due at the first call, then whenever `period` passed on the tn clock, or the clock went back
/// (a new simulation).
class PeriodGate {
 public:
  explicit PeriodGate(TimeNs period) : period_(period) {}
  bool due(TimeNs now) {
    if (once_ && now - last_ < period_ && now >= last_) return false;
    once_ = true;
    last_ = now;
    return true;
  }

 private:
  TimeNs period_;
  TimeNs last_ = 0;
  bool once_ = false;
};

/// Due at the first call, then every `period_s` of the steady clock (wall time); a late call does
/// not make up for the periods it missed.
class WallGate {
 public:
  explicit WallGate(double period_s)
      : period_(
            std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(period_s))),
        next_(std::chrono::steady_clock::now()) {}
  bool due() {
    const auto now = std::chrono::steady_clock::now();
    if (now < next_) return false;
    next_ = std::max(next_ + period_, now);
    return true;
  }

 private:
  std::chrono::steady_clock::duration period_;
  std::chrono::steady_clock::time_point next_;
};

}  // namespace tn
