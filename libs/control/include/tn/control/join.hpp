#pragma once
// Joining a reference from where the vehicle is (issue 14: the restarted-tracker divergence).
//
// A tracker that takes over mid-flight — restarted while the driver's failsafe braked the vehicle,
// or handed a plan the vehicle is not on — finds the vehicle off the reference, typically by tenths
// of a metre and by the plan's whole speed (the vehicle stopped, the plan went on). Fed that error,
// the MPC (linearised about the reference, body rates as instantaneous inputs) asks for a tilt far
// beyond where its model holds: from 2 m/s behind a 2 m/s plan it pitched past 90° and dived into
// the floor (tests/integration/test_tracker_restart.cpp). So the reference is joined instead: the MPC
// follows  r(t) = plan(t) + e(t − t0),  where e is the minimum-snap 7th-order piece from the
// vehicle's error (position, velocity, acceleration, jerk 0) at t0 to zero at t0 + T: the
// reference starts on the vehicle, is C3 with the plan at t0 + T, and needs no more than
// `accel_mps2` of acceleration (and `jerk_mps3` of jerk, `max_tilt_deg` of tilt) beyond the plan's
// and does not swing through the plan (T is chosen so; see join_error_piece()). A large
// acceleration error is carried only in part (or not: the reference's acceleration then steps).

#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::control {

struct JoinOptions {
  bool enabled = true;        ///< YAML `enabled`.
  double position_m = 0.05;   ///< YAML `position`: join when |p − p_ref| exceeds this [m], (0, 10].
  double velocity_mps = 0.2;  ///< YAML `velocity`: or |v − v_ref| exceeds this [m/s], (0, 10].
  double accel_mps2 = 12.0;   ///< YAML `accel`: peak |ë| of the error piece [m/s²], (0, 30].
  /// YAML `jerk`: peak |e⃛| [m/s³], (0, 1000]: bounds the body rates the join adds (≈ jerk / thrust).
  double jerk_mps3 = 60.0;
  /// YAML `max_tilt`: the joined reference's thrust direction (plan acceleration + ë + g) stays
  /// within this angle of the vertical [deg], (0, 90) (checked at 25 points of the join).
  double max_tilt_deg = 55.0;
  /// YAML `overshoot`: the joined reference may pass the plan by this much against the start
  /// error's direction [m], [0, 1] (the shortest join within the bounds that does is taken).
  double overshoot_m = 0.01;
  /// YAML `accel_stray`: the vehicle's acceleration error is carried into the join whole only
  /// while that makes it stray from the plan (crossing + excursion) no more than this farther than
  /// without it; else halved, twice, else left out [m], (0, 10].
  double accel_stray_m = 0.25;
  double min_time_s = 0.3;  ///< YAML `min_time`: shortest join [s], (0, 10].
  double max_time_s = 4.0;  ///< YAML `max_time`: longest join [s], [min_time, 30].
  /// YAML `after_gap`: after this long without a command (a starved or stalled tracker: the flight
  /// controller held the last one or braked), the current plan is joined again from the vehicle
  /// if it is off it [s], (0, 10].
  double after_gap_s = 0.05;

  /// Keys (all optional): enabled, position [m], velocity [m/s], accel [m/s^2], jerk [m/s^3],
  /// max_tilt [deg], overshoot [m], accel_stray [m], min_time [s], max_time [s], after_gap [s].
  Status load(const ConfigNode& node);
  Status validate() const;
};

/// The error piece e from (e_p, e_v, e_a, 0) to rest at 0 for joining `plan` at its local time `t0`:
/// duration the shortest T ≥ min_time (growing by 1.1, at most max_time) with max |ë| ≤
/// max(accel, |e_a|), max |e⃛| ≤ jerk, the joined reference's tilt within max_tilt (where the
/// plan's own tilt is larger, within that) and passing the plan by at most `overshoot` (if no
/// duration does, the one passing it least; if none keeps the tilt, the one within the other
/// bounds that strays least), carrying e_a as `accel_stray` allows. No heap allocation.
traj::Piece join_error_piece(const Eigen::Vector3d& e_p, const Eigen::Vector3d& e_v, const Eigen::Vector3d& e_a,
                             const traj::Trajectory& plan, double t0, const JoinOptions& options);

}  // namespace tn::control
