#pragma once
// The tn-tracker's control cycle without any transport: Supervisor (which reference) + Mpc (the
// command), fed with odometry, IMU, trajectories and planner heartbeats; stepped at the tracker
// rate on the tn clock (the sim clock in SITL). apps/tn-tracker only moves data between this and DDS.
//
// Each step(now):
//   1. state: the newest odometry, propagated to `now` with its velocity when `predict_odometry`
//      (the sample is at most odometry_timeout_s old, else the step produces no command);
//   2. supervisor.update(now, p, v, a_ref) — Tracking / FollowToStop / BrakeHover (supervisor.hpp);
//   3. on a reference change, mpc.set_reference(reference, start, current yaw);
//   4. mpc.compute(state, now) → collective thrust and body rates.
// Without a fresh odometry sample no command is produced (`valid = false`): the daemon then sends
// nothing and the flight controller's own command-timeout failsafe takes over (see tn-driver).
// The IMU is used for freshness (a stale IMU marks the output degraded) and its gyro is kept as
// the measured body rate (reported with the command; the MPC's model has rates as inputs).
//
// Memory: create() allocates everything; step() does not allocate (submit() copies a trajectory,
// which allocates when it has more pieces than any before).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>

#include "tn/control/mpc.hpp"
#include "tn/control/supervisor.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/realtime.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"

namespace tn::control {

struct TrackerOptions {
  double rate_hz = 100.0;            ///< YAML `rate`: control cycles per second of the tn clock [Hz], [10, 1000].
  double odometry_timeout_s = 0.05;  ///< YAML `odometry_timeout`: older odometry gives no command [s], (0, 1].
  double imu_timeout_s = 0.05;       ///< YAML `imu_timeout`: older IMU marks the output degraded [s], (0, 1].
  bool predict_odometry = true;      ///< YAML `predict_odometry`: propagate p by v·(now − stamp).
  std::string planner_node = "tn-planner";  ///< YAML `planner_node`: heartbeats counted from this node name.
  double heartbeat_period_s = 0.2;          ///< YAML `heartbeat_period`: own heartbeat period [s wall], (0, 10].
  MpcOptions mpc;                           ///< YAML `mpc:` (mpc.hpp)
  SupervisorOptions supervisor;             ///< YAML `supervisor:` (supervisor.hpp); horizon defaults to mpc N·dt.
  RealtimeOptions realtime{false, 80, -1, false};  ///< YAML `realtime:` (tracker priority 80, off by default).

  /// Every key optional; the caller's ConfigNode::finish() rejects unknown ones.
  Status load(const ConfigNode& root);
  Status validate() const;
};

/// One odometry sample (world ENU pose and velocity, body FLU rates).
struct OdometryInput {
  TimeNs stamp = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
};

struct TrackerOutput {
  bool valid = false;      ///< A command was computed (fresh odometry).
  bool imu_fresh = false;  ///< The IMU is within imu_timeout_s.
  TimeNs stamp = 0;        ///< The step's time [ns].
  double thrust_mps2 = kGravity;
  Eigen::Vector3d body_rate_radps = Eigen::Vector3d::Zero();
  Mode mode = Mode::kBrakeHover;
  Transition reason = Transition::kNone;
  std::uint64_t plan_id = 0;
  Eigen::Vector3d position_error_m = Eigen::Vector3d::Zero();     ///< p − p_ref.
  Eigen::Vector3d measured_rate_radps = Eigen::Vector3d::Zero();  ///< IMU gyro (else odometry rates).
  QpStatus qp_status = QpStatus::kInvalidInput;
  int qp_iterations = 0;
};

struct TrackerStats {
  std::uint64_t steps = 0;
  std::uint64_t commands = 0;     ///< Steps with a command.
  std::uint64_t no_odometry = 0;  ///< Steps without fresh odometry.
  std::uint64_t imu_stale = 0;    ///< Steps with a stale IMU.
  std::uint64_t trajectories_accepted = 0;
  std::uint64_t trajectories_rejected = 0;  ///< By the supervisor (unverified, stale id, expired, ...).
  std::uint64_t planner_heartbeats = 0;
  std::uint64_t qp_not_solved = 0;  ///< QP ended without kSolved (the command is still the best iterate).
  std::uint64_t mode_changes = 0;
  double max_position_error_m = 0;  ///< Largest |p − p_ref| while tracking [m].
  double odometry_age_sum_s = 0;    ///< Σ over commands of (now − odometry stamp) [s] (mean = sum / commands).
  double max_odometry_age_s = 0;    ///< Largest odometry age used for a command [s].
};

class TrackerCore {
 public:
  static Expected<TrackerCore> create(const VehicleConfig& vehicle, const TrackerOptions& options);

  /// A (verified, validated) trajectory arrived at time `now`.
  SubmitResult submit(PlannedTrajectory trajectory, TimeNs now);
  /// A heartbeat of the planner arrived at time `now`.
  void planner_heartbeat(TimeNs now);
  void set_odometry(const OdometryInput& odom);
  void set_imu(TimeNs stamp, const Eigen::Vector3d& gyro_radps);

  /// One control cycle at `now` (non-decreasing). No heap allocation.
  const TrackerOutput& step(TimeNs now);
  /// Forgets everything (trajectories, state, warm start): for a clock that restarted (a new
  /// simulation). Allocates.
  void reset();

  TimeNs period_ns() const { return period_ns_; }
  bool has_odometry() const { return has_odom_; }
  const TrackerOutput& output() const { return out_; }
  const TrackerStats& stats() const { return stats_; }
  const Supervisor& supervisor() const { return sup_; }
  const Mpc& mpc() const { return mpc_; }
  const TrackerOptions& options() const { return opt_; }

 private:
  TrackerCore(const VehicleConfig& vehicle, const TrackerOptions& options, Mpc mpc, Supervisor sup);

  VehicleConfig vehicle_;
  TrackerOptions opt_;
  Mpc mpc_;
  Supervisor sup_;
  TimeNs period_ns_ = 10'000'000;
  OdometryInput odom_;
  bool has_odom_ = false;
  TimeNs imu_stamp_ = 0;
  bool has_imu_ = false;
  Eigen::Vector3d gyro_ = Eigen::Vector3d::Zero();
  TrackerOutput out_;
  TrackerStats stats_;
  Mode last_mode_ = Mode::kBrakeHover;
  bool stepped_ = false;
};

}  // namespace tn::control
