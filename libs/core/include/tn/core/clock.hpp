#pragma once
// The one clock abstraction. Time stamps are signed 64-bit nanoseconds. Control and planning
// code take a `const Clock&` and never read the wall clock themselves: on the drone it is the
// system clock, in SITL it is the simulator's clock (a `ManualClock` fed from the clock topic).

#include <atomic>
#include <cstdint>

namespace tn {

using TimeNs = std::int64_t;  ///< Nanoseconds since the clock's epoch.
inline constexpr TimeNs kNsPerSec = 1'000'000'000;
inline constexpr double ns_to_s(TimeNs t) { return static_cast<double>(t) * 1e-9; }
inline constexpr TimeNs s_to_ns(double s) { return static_cast<TimeNs>(s * 1e9 + (s >= 0 ? 0.5 : -0.5)); }

class Clock {
 public:
  virtual ~Clock() = default;
  virtual TimeNs now() const = 0;
};

/// CLOCK_REALTIME (UNIX epoch); the drone's clock, shared across processes and hosts.
class SystemClock final : public Clock {
 public:
  TimeNs now() const override;
};

/// CLOCK_MONOTONIC; for measuring durations (planning times, benchmarks) only.
class SteadyClock final : public Clock {
 public:
  TimeNs now() const override;
};

/// A clock set from outside (the simulator's clock topic in SITL, or a test). Thread-safe.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(TimeNs start = 0) : t_(start) {}
  TimeNs now() const override { return t_.load(std::memory_order_acquire); }
  void set(TimeNs t) { t_.store(t, std::memory_order_release); }
  void advance(TimeNs dt) { t_.fetch_add(dt, std::memory_order_acq_rel); }

 private:
  std::atomic<TimeNs> t_;
};

/// Seconds elapsed on the steady clock since construction; for stage timings.
class Stopwatch {
 public:
  Stopwatch();
  double elapsed_s() const;
  void reset();

 private:
  TimeNs start_;
};

}  // namespace tn
