#pragma once
// tn-tracker's loop around TrackerCore, without transport: the inbox the subscriber callbacks fill
// (fixed-size slots; only the trajectory slot allocates, on its caller's thread), one iteration of
// the control loop (wait for a clock sample, feed the core, step on the grid of the period), the
// heartbeat's health and detail, the exit summary.
//
// Time: each cycle's "now" is the newest clock sample extrapolated by the time since it was sent
// (DelayEstimator), and its command is computed for when it is expected to take effect. A clock
// that goes back by more than 0.1 s is a new simulation: the node resets itself. While the clock is
// paused (rate_factor 0) the last command is offered again at every clock sample.
#include <Eigen/Core>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "tn/control/delay.hpp"
#include "tn/control/tracker_core.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/health.hpp"

namespace tn::control {

/// One tn/clock sample: sim time, rate, and its DDS source / receive times (system clock).
struct ClockSample {
  TimeNs stamp_ns = 0;
  double rate_factor = 0;
  TimeNs sent_ns = 0, received_ns = 0;
};

/// Fixed-capacity store of loop durations for the exit summary (no allocation in the loop).
class LoopTimes {
 public:
  explicit LoopTimes(std::size_t capacity) : v_(capacity) {}
  void add(double us);
  /// p-quantile over the stored window (off the loop: copies and sorts).
  double quantile(double p) const;
  double max() const { return max_; }
  std::size_t count() const { return n_; }

 private:
  std::vector<float> v_;
  std::size_t n_ = 0;
  double max_ = 0;
};

/// What the subscribers dropped as invalid (heartbeat and summary).
struct TrackerDropped {
  std::uint64_t trajectories = 0, odometry = 0;
};

class TrackerNode {
 public:
  enum class Clock { kTaken, kOld, kRestarted };
  enum class Action { kNone, kCommand, kResend };  ///< What the iteration asks to publish.

  static Expected<std::unique_ptr<TrackerNode>> create(const VehicleConfig& vehicle, const TrackerOptions& options);
  ~TrackerNode();

  // --- inbox (any thread)
  /// kOld: older than the newest (best effort may reorder; dropped); kRestarted: went back by more
  /// than 0.1 s (a new simulation: the caller resets its odometry checks too).
  Clock push_clock(const ClockSample& sample);
  void push_odometry(const OdometryInput& odom);
  void push_imu(TimeNs stamp, const Eigen::Vector3d& gyro, const Eigen::Vector3d& specific_force);
  void push_trajectory(PlannedTrajectory trajectory);
  void push_planner_heartbeat();

  // --- the control loop
  /// Waits up to 50 ms for a clock sample, then one cycle. `planner_matched`: a tn/trajectory
  /// writer has matched (the first command of a paused clock waits for one, at most 5 s wall).
  Action iterate(bool planner_matched);
  /// The command to publish after kCommand (its stamp: the cycle's time).
  const TrackerOutput& output() const { return core_.output(); }
  TimeNs command_time() const { return command_time_; }
  /// Wall-clock heartbeat period passed.
  bool heartbeat_due() { return heartbeat_.due(); }
  Health health() const;
  /// The detail (a buffer reused: no allocation in the loop).
  const std::string& heartbeat_detail(const TrackerDropped& dropped);
  TimeNs now() const { return clock_.now(); }

  /// The exit log line and the TRACKER {...} JSON (without the prefix).
  void log_summary(int signal, const TrackerDropped& dropped) const;
  std::string summary_json(const TrackerDropped& dropped) const;
  const TrackerCore& core() const { return core_; }

 private:
  struct Inbox;
  struct Taken;
  TrackerNode(TrackerCore core, const TrackerOptions& options);
  Taken take();
  void feed(Taken& in, TimeNs now);
  Action control(const Taken& in, TimeNs tick_now, TimeNs now, bool planner_matched);
  void cycle(TimeNs now);

  TrackerCore core_;
  std::string planner_node_;
  std::unique_ptr<Inbox> in_;
  ManualClock clock_;  // the tn clock of this process: the sim clock in SITL
  SystemClock sys_clock_;
  DelayEstimator delay_;
  LoopTimes times_{1 << 16};
  std::uint64_t seen_clock_ = 0, seen_odom_ = 0, seen_imu_ = 0, seen_hb_ = 0, traj_received_ = 0;
  bool have_command_ = false, first_tick_ = true, logged_mode_ = false;
  TimeNs next_tick_ = 0, command_time_ = 0;
  Mode last_mode_ = Mode::kBrakeHover;
  std::string detail_;
  WallGate heartbeat_;
  std::chrono::steady_clock::time_point started_;
};

}  // namespace tn::control
