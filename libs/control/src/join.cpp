#include "tn/control/join.hpp"

#include <algorithm>
#include <cmath>

#include "tn/core/vehicle.hpp"
#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/poly.hpp"

namespace tn::control {

Status JoinOptions::validate() const {
  if (!(position_m > 0 && position_m <= 10))
    return InvalidArgument("join.position = ", position_m, " m is outside (0, 10]");
  if (!(velocity_mps > 0 && velocity_mps <= 10))
    return InvalidArgument("join.velocity = ", velocity_mps, " m/s is outside (0, 10]");
  if (!(accel_mps2 > 0 && accel_mps2 <= 30))
    return InvalidArgument("join.accel = ", accel_mps2, " m/s^2 is outside (0, 30]");
  if (!(jerk_mps3 > 0 && jerk_mps3 <= 1000))
    return InvalidArgument("join.jerk = ", jerk_mps3, " m/s^3 is outside (0, 1000]");
  if (!(max_tilt_deg > 0 && max_tilt_deg < 90))
    return InvalidArgument("join.max_tilt = ", max_tilt_deg, " deg is outside (0, 90)");
  if (!(overshoot_m >= 0 && overshoot_m <= 1))
    return InvalidArgument("join.overshoot = ", overshoot_m, " m is outside [0, 1]");
  if (!(accel_stray_m > 0 && accel_stray_m <= 10))
    return InvalidArgument("join.accel_stray = ", accel_stray_m, " m is outside (0, 10]");
  if (!(min_time_s > 0 && min_time_s <= 10))
    return InvalidArgument("join.min_time = ", min_time_s, " s is outside (0, 10]");
  if (!(max_time_s >= min_time_s && max_time_s <= 30))
    return InvalidArgument("join.max_time = ", max_time_s, " s is outside [join.min_time = ", min_time_s, ", 30]");
  if (!(after_gap_s > 0 && after_gap_s <= 10))
    return InvalidArgument("join.after_gap = ", after_gap_s, " s is outside (0, 10]");
  return Status::Ok();
}

Status JoinOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("enabled", enabled));
  TN_RETURN_IF_ERROR(node.get("position", position_m, Range::OpenClosed(0, 10), "m"));
  TN_RETURN_IF_ERROR(node.get("velocity", velocity_mps, Range::OpenClosed(0, 10), "m/s"));
  TN_RETURN_IF_ERROR(node.get("accel", accel_mps2, Range::OpenClosed(0, 30), "m/s^2"));
  TN_RETURN_IF_ERROR(node.get("jerk", jerk_mps3, Range::OpenClosed(0, 1000), "m/s^3"));
  TN_RETURN_IF_ERROR(node.get("max_tilt", max_tilt_deg, Range::Open(0, 90), "deg"));
  TN_RETURN_IF_ERROR(node.get("overshoot", overshoot_m, Range::Closed(0, 1), "m"));
  TN_RETURN_IF_ERROR(node.get("accel_stray", accel_stray_m, Range::OpenClosed(0, 10), "m"));
  TN_RETURN_IF_ERROR(node.get("min_time", min_time_s, Range::OpenClosed(0, 10), "s"));
  TN_RETURN_IF_ERROR(node.get("max_time", max_time_s, Range::OpenClosed(0, 30), "s"));
  TN_RETURN_IF_ERROR(node.get("after_gap", after_gap_s, Range::OpenClosed(0, 10), "s"));
  return validate().with_context(node.where());
}

namespace {
/// Angle of the thrust direction a + g e3 from the vertical [rad] (π/2 and more: pointing down).
double tilt_of(const Eigen::Vector3d& a) {
  const Eigen::Vector3d f = a + Eigen::Vector3d(0, 0, kGravity);
  return std::atan2(f.head<2>().norm(), f.z());
}

/// An error piece and how far the joined reference strays from the plan: crossing + excursion.
struct Candidate {
  traj::Piece piece;
  double strays = 0.0;
};

/// The error piece from (e_p, e_v, e_a, 0) to rest at 0 (join_error_piece without the limit on
/// the acceleration error it carries).
Candidate select_piece(const Eigen::Vector3d& e_p, const Eigen::Vector3d& e_v, const Eigen::Vector3d& e_a,
                       const traj::Trajectory& plan, double t0, const JoinOptions& o) {
  traj::State from, to;
  from.p = e_p;
  from.v = e_v;
  from.a = e_a;
  const double bound = std::max(o.accel_mps2, e_a.norm()) * 1.0001;
  const double max_tilt = o.max_tilt_deg * M_PI / 180.0;
  const double T_plan = plan.duration();
  auto plan_accel = [&](double t) {
    return t < T_plan && !plan.empty() ? plan.acceleration(std::max(t, 0.0)) : Eigen::Vector3d(Eigen::Vector3d::Zero());
  };
  // Accelerations and jerks within the bounds ...
  auto flyable = [&](const traj::Piece& e) {
    return traj::poly::max_derivative_norm(e, 2) <= bound &&
           traj::poly::max_derivative_norm(e, 3) <= o.jerk_mps3 * 1.0001;
  };
  // ... and the joined reference's tilt.
  auto tilt_ok = [&](const traj::Piece& e) {
    constexpr int kSamples = 25;
    for (int i = 0; i < kSamples; ++i) {
      const double tau = e.duration * i / (kSamples - 1);
      const Eigen::Vector3d ap = plan_accel(t0 + tau);
      // Where the plan itself (or the vehicle's own start) tilts more, ask for no more than that.
      const double allowed = std::max({max_tilt, tilt_of(ap), i == 0 ? tilt_of(ap + e_a) : 0.0}) + 1e-6;
      if (tilt_of(ap + e.acceleration(tau)) > allowed) return false;
    }
    return true;
  };
  // How far the joined reference would pass the plan: −e·ê₀ at its worst (ê₀ the start error's
  // direction; the error must shrink toward the plan, not swing through it) ...
  const double e0 = e_p.norm();
  auto crossing = [&](const traj::Piece& e) {
    if (e0 < 1e-3) return 0.0;
    double worst = 0.0;
    for (int i = 0; i < 25; ++i) worst = std::max(worst, -e.position(e.duration * i / 24.0).dot(e_p) / e0);
    return worst;
  };
  // ... and how much farther from it than at the start it strays (a velocity or acceleration error
  // carries the reference away before it comes back: over a long join by metres).
  auto excursion = [&](const traj::Piece& e) {
    double peak = 0.0;
    for (int i = 0; i < 25; ++i) peak = std::max(peak, e.position(e.duration * i / 24.0).norm());
    return std::max(0.0, peak - e0);
  };
  // The shortest duration (from the constant-acceleration catch-up guess up, ×1.1) within the
  // bounds that does not pass the plan by more than `overshoot_m`; else the bounded one whose
  // crossing + excursion is least; else (no duration keeps the tilt) the one within the
  // acceleration and jerk bounds whose crossing + excursion is least; else the longest. (Not the
  // longest while one of those exists: short pieces exceed the jerk and long ones the tilt when the
  // acceleration error is large, and the longest strays farthest: see join_error_piece.)
  double T = std::clamp(std::max(2.0 * e_v.norm() / o.accel_mps2, 2.0 * std::sqrt(e0 / o.accel_mps2)), o.min_time_s,
                        o.max_time_s);
  Candidate bounded{traj::min_snap_fixed_time(from, to, o.max_time_s), 1e300}, tilted = bounded;
  for (;; T = std::min(T * 1.1, o.max_time_s)) {
    const traj::Piece e = traj::min_snap_fixed_time(from, to, T);
    if (flyable(e)) {
      const double c = crossing(e), strays = c + excursion(e);
      if (tilt_ok(e)) {
        if (c <= o.overshoot_m) return {e, strays};
        if (strays < bounded.strays) bounded = {e, strays};
      } else if (strays < tilted.strays) {
        tilted = {e, strays};
      }
    }
    if (T >= o.max_time_s) break;
  }
  if (bounded.strays < 1e300) return bounded;
  if (tilted.strays < 1e300) return tilted;
  return {bounded.piece, crossing(bounded.piece) + excursion(bounded.piece)};
}
}  // namespace

traj::Piece join_error_piece(const Eigen::Vector3d& e_p, const Eigen::Vector3d& e_v, const Eigen::Vector3d& e_a,
                             const traj::Trajectory& plan, double t0, const JoinOptions& o) {
  // The acceleration error keeps the reference's thrust direction continuous with the vehicle's,
  // but a 7th-order piece carries it far. In the tracker-kill fault flight the restarted tracker's
  // vehicle still accelerated at ~12 m/s^2 along the plan it had joined when a replan starting at
  // a = 0 came: no duration kept the tilt bound and the 4 s piece took the reference 6 m / 5.8 m/s
  // past the plan, into the ceiling at 7.8 m/s. So e_a is carried whole only while the join strays
  // no more than accel_stray farther than without it, else halved (twice), else left out (the MPC
  // takes that step of the reference's acceleration, as at any new plan it is on).
  Candidate c = select_piece(e_p, e_v, e_a, plan, t0, o);
  if (c.strays <= o.accel_stray_m) return c.piece;
  const Candidate without = select_piece(e_p, e_v, Eigen::Vector3d::Zero(), plan, t0, o);
  for (double k = 0.5; c.strays > without.strays + o.accel_stray_m; k *= 0.5) {
    if (k < 0.2) return without.piece;
    c = select_piece(e_p, e_v, k * e_a, plan, t0, o);
  }
  return c.piece;
}

}  // namespace tn::control
