#pragma once
// The tracker's failsafe logic: which reference the MPC follows. A pure state machine (no clocks,
// no threads, no I/O): the caller feeds trajectories, planner heartbeats, the time and the state.
//
// Modes
//   kTracking      a verified trajectory is active and covers [now, now + horizon], heartbeat fresh.
//   kFollowToStop  the active trajectory is followed to its end (which the planner guarantees is a
//                  stop) because no fresh trajectory covers the next horizon or the planner is silent.
//   kBrakeHover    no trajectory at all, the last one ended, or the tracking diverged: a braking
//                  reference (7th-order, from the measured position and velocity to rest with peak
//                  deceleration ≤ brake_decel_mps2, the shortest such stop; a braking acceleration
//                  at its start is kept however hard, and the stop may then be as hard as it, any
//                  other acceleration beyond brake_decel is first ramped out at brake_ramp_jerk)
//                  is generated once, then its end point is held (hover).
//
// Transitions (checked in this order at every update(now, p, v); `reason` names the one taken):
//   P  promote   a pending verified trajectory whose start time has come becomes active
//                (any mode) → kTracking if it covers [now, now + horizon] and the heartbeat is fresh,
//                otherwise → kFollowToStop (a short final plan, or a silent planner).
//   H  heartbeat kTracking → kFollowToStop when now − last heartbeat > heartbeat_timeout_s.
//   C  coverage  kTracking → kFollowToStop when the active trajectory ends before now + horizon.
//   E  ended     kTracking or kFollowToStop → kBrakeHover when now ≥ the active trajectory's end.
//   I  initial   the first update without any active trajectory → kBrakeHover (from the state).
//   D  diverged  diverged() (the tracker's divergence guard, guard.hpp): any mode → kBrakeHover
//                from the state; the active and any pending trajectory are dropped, and until a
//                trajectory is promoted again P only promotes one whose state at that time is
//                within the given distances of the vehicle (p, v); a farther one is dropped
//                (counted in far_rejections()) and the brake / hover goes on.
// kFollowToStop is left only by P (a *new* trajectory) or E: a heartbeat coming back does not
// resume tracking of the old plan. kBrakeHover is left only by P.
// A submitted trajectory counts as a heartbeat (the planner is evidently alive).
//
// Acceptance (submit): only `verified` trajectories with a plan id greater than every one accepted
// before, at least one piece, positive finite durations and finite coefficients, that do not end
// before `now`. A newer accepted trajectory replaces an older pending one.

#include <Eigen/Core>
#include <cstdint>
#include <optional>

#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::control {

enum class Mode { kTracking, kFollowToStop, kBrakeHover };
const char* to_string(Mode m);

enum class Transition {
  kNone,       ///< No change this update.
  kPromote,    ///< P: a new trajectory became active.
  kHeartbeat,  ///< H: planner heartbeat timed out.
  kCoverage,   ///< C: the active trajectory no longer covers the horizon.
  kEnded,      ///< E: the active trajectory ended.
  kInitial,    ///< I: no trajectory at all.
  kDiverged,   ///< D: the tracking error diverged (the tracker's guard).
};
const char* to_string(Transition t);

enum class SubmitResult {
  kAccepted,
  kRejectedUnverified,  ///< verified == false.
  kRejectedMalformed,   ///< No pieces, a non-positive/non-finite duration or non-finite coefficients.
  kRejectedStale,       ///< plan_id not newer than the newest accepted one.
  kRejectedExpired,     ///< Ends before now.
};
const char* to_string(SubmitResult r);

struct PlannedTrajectory {
  std::uint64_t plan_id = 0;  ///< Strictly increasing per planner.
  TimeNs start_time = 0;      ///< Global time of the trajectory's t = 0 [ns].
  bool verified = false;      ///< Passed the independent verifier.
  traj::Trajectory traj;
};

struct SupervisorOptions {
  double horizon_s = 0.4;            ///< Coverage required for kTracking [s], [0, 10]; = MPC N·dt.
  double heartbeat_timeout_s = 0.5;  ///< Planner silence tolerated in kTracking [s], (0, 60].
  double brake_decel_mps2 = 4.0;     ///< Peak deceleration of the braking reference [m/s²], (0, 50].
  double brake_min_time_s = 0.5;     ///< Shortest braking manoeuvre [s], (0, 10].
  /// Jerk at which an acceleration beyond brake_decel at the brake's start (a diverged vehicle's)
  /// is ramped out before the brake proper [m/s³], (0, 1000].
  double brake_ramp_jerk_mps3 = 60.0;
  /// Peak deceleration of the brake after a divergence (the guard tripped: the vehicle is off its
  /// plan, maybe heading for what the plan avoided), instead of brake_decel [m/s²], (0, 50]. The
  /// 7th-order stop averages about half its peak: at 4 m/s² a vehicle at 4.4 m/s needed ~4.6 m.
  double diverged_decel_mps2 = 8.0;

  /// Keys (optional): horizon [s], heartbeat_timeout [s], brake.decel [m/s²], brake.min_time [s],
  /// brake.ramp_jerk [m/s³], brake.diverged_decel [m/s²].
  Status load(const ConfigNode& node);
  Status validate() const;
};

struct SupervisorOutput {
  Mode mode = Mode::kBrakeHover;
  Transition reason = Transition::kNone;        ///< The transition taken by this update (kNone: none).
  const traj::Trajectory* reference = nullptr;  ///< What to track; null only before the first update.
  TimeNs reference_start = 0;                   ///< Global time of reference's t = 0.
  std::uint64_t plan_id = 0;                    ///< Active plan (also in kBrakeHover: the last one, 0 if none).
  bool reference_changed = false;               ///< The tracker must hand `reference` to the MPC now.
};

class Supervisor {
 public:
  static Expected<Supervisor> create(const SupervisorOptions& options = {});

  /// Offers a trajectory received at time `now`; accepted ones become active at their start time.
  SubmitResult submit(PlannedTrajectory traj, TimeNs now);
  /// A planner heartbeat at time t.
  void heartbeat(TimeNs t);
  /// Advances the state machine. `p`, `v`: measured position [m] and velocity [m/s] (for braking);
  /// `a_ref`: the current reference acceleration (continuity of the brake), zero if unknown.
  const SupervisorOutput& update(TimeNs now, const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                 const Eigen::Vector3d& a_ref = Eigen::Vector3d::Zero());

  Mode mode() const { return out_.mode; }
  const SupervisorOutput& output() const { return out_; }
  const SupervisorOptions& options() const { return opts_; }
  bool has_pending() const { return pending_.has_value(); }

  /// D: the tracking error diverged at `now` (p, v, a0: the vehicle's state): brake to a hover
  /// from it and resume only on a trajectory whose state at promotion is within
  /// `resume_position_m` / `resume_velocity_mps` of the vehicle's.
  const SupervisorOutput& diverged(TimeNs now, const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                   const Eigen::Vector3d& a0, double resume_position_m, double resume_velocity_mps);
  /// Since diverged(): waiting for a trajectory that starts near the vehicle.
  bool holding_for_near() const { return hold_near_; }
  /// Trajectories dropped at promotion because they did not start near the vehicle.
  std::uint64_t far_rejections() const { return far_rejections_; }

  /// The braking reference from (p, v, a0) to rest (exposed for tests and tools).
  static traj::Piece brake_piece(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a0,
                                 const SupervisorOptions& options);
  /// The minimum-snap piece from (p, v, a0) ramping the acceleration (and jerk) to 0 in T, its end
  /// position and velocity free (the brake's first piece when |a0| > brake_decel).
  static traj::Piece ramp_piece(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a0,
                                double T);

 private:
  explicit Supervisor(const SupervisorOptions& o) : opts_(o) { brake_.pieces().reserve(2); }
  void enter_brake(TimeNs now, const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a0,
                   Transition why);

  SupervisorOptions opts_;
  std::optional<PlannedTrajectory> pending_;
  std::optional<PlannedTrajectory> active_;
  traj::Trajectory brake_;
  TimeNs brake_start_ = 0;
  std::optional<TimeNs> last_heartbeat_;
  std::uint64_t newest_id_ = 0;
  bool any_accepted_ = false;
  SupervisorOutput out_;
  bool started_ = false;
  bool hold_near_ = false;
  double near_p_ = 0, near_v_ = 0;
  std::uint64_t far_rejections_ = 0;
};

}  // namespace tn::control
