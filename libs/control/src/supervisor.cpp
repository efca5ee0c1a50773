#include "tn/control/supervisor.hpp"

#include <algorithm>
#include <cmath>

#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/poly.hpp"

namespace tn::control {

const char* to_string(Mode m) {
  switch (m) {
    case Mode::kTracking:
      return "TRACKING";
    case Mode::kFollowToStop:
      return "FOLLOW_TO_STOP";
    case Mode::kBrakeHover:
      return "BRAKE_HOVER";
  }
  return "?";
}

const char* to_string(Transition t) {
  switch (t) {
    case Transition::kNone:
      return "none";
    case Transition::kPromote:
      return "new trajectory";
    case Transition::kHeartbeat:
      return "planner heartbeat timed out";
    case Transition::kCoverage:
      return "trajectory does not cover the horizon";
    case Transition::kEnded:
      return "trajectory ended";
    case Transition::kInitial:
      return "no trajectory";
    case Transition::kDiverged:
      return "tracking error diverged";
  }
  return "?";
}

const char* to_string(SubmitResult r) {
  switch (r) {
    case SubmitResult::kAccepted:
      return "accepted";
    case SubmitResult::kRejectedUnverified:
      return "rejected: not verified";
    case SubmitResult::kRejectedMalformed:
      return "rejected: malformed";
    case SubmitResult::kRejectedStale:
      return "rejected: plan id not newer";
    case SubmitResult::kRejectedExpired:
      return "rejected: already ended";
  }
  return "?";
}

Status SupervisorOptions::validate() const {
  if (!(horizon_s >= 0 && horizon_s <= 10))
    return InvalidArgument("supervisor.horizon = ", horizon_s, " s is outside [0, 10]");
  if (!(heartbeat_timeout_s > 0 && heartbeat_timeout_s <= 60))
    return InvalidArgument("supervisor.heartbeat_timeout = ", heartbeat_timeout_s, " s is outside (0, 60]");
  if (!(brake_decel_mps2 > 0 && brake_decel_mps2 <= 50))
    return InvalidArgument("supervisor.brake.decel = ", brake_decel_mps2, " m/s^2 is outside (0, 50]");
  if (!(brake_min_time_s > 0 && brake_min_time_s <= 10))
    return InvalidArgument("supervisor.brake.min_time = ", brake_min_time_s, " s is outside (0, 10]");
  if (!(diverged_decel_mps2 > 0 && diverged_decel_mps2 <= 50))
    return InvalidArgument("supervisor.brake.diverged_decel = ", diverged_decel_mps2, " m/s^2 is outside (0, 50]");
  if (!(brake_ramp_jerk_mps3 > 0 && brake_ramp_jerk_mps3 <= 1000))
    return InvalidArgument("supervisor.brake.ramp_jerk = ", brake_ramp_jerk_mps3, " m/s^3 is outside (0, 1000]");
  return Status::Ok();
}

Status SupervisorOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("horizon", horizon_s, Range::Closed(0, 10), "s"));
  TN_RETURN_IF_ERROR(node.get("heartbeat_timeout", heartbeat_timeout_s, Range::OpenClosed(0, 60), "s"));
  TN_RETURN_IF_ERROR(node.get("brake.decel", brake_decel_mps2, Range::OpenClosed(0, 50), "m/s^2"));
  TN_RETURN_IF_ERROR(node.get("brake.min_time", brake_min_time_s, Range::OpenClosed(0, 10), "s"));
  TN_RETURN_IF_ERROR(node.get("brake.ramp_jerk", brake_ramp_jerk_mps3, Range::OpenClosed(0, 1000), "m/s^3"));
  TN_RETURN_IF_ERROR(node.get("brake.diverged_decel", diverged_decel_mps2, Range::OpenClosed(0, 50), "m/s^2"));
  return validate();
}

Expected<Supervisor> Supervisor::create(const SupervisorOptions& options) {
  TN_RETURN_IF_ERROR(options.validate());
  return Supervisor(options);
}

namespace {
bool well_formed(const traj::Trajectory& t) {
  if (t.empty()) return false;
  for (const traj::Piece& p : t.pieces())
    if (!(p.duration > 0.0) || !std::isfinite(p.duration) || !p.coeffs.allFinite()) return false;
  return true;
}
TimeNs end_time(const PlannedTrajectory& p) { return p.start_time + s_to_ns(p.traj.duration()); }
}  // namespace

SubmitResult Supervisor::submit(PlannedTrajectory traj, TimeNs now) {
  if (!traj.verified) return SubmitResult::kRejectedUnverified;
  if (!well_formed(traj.traj)) return SubmitResult::kRejectedMalformed;
  if (any_accepted_ && traj.plan_id <= newest_id_) return SubmitResult::kRejectedStale;
  if (end_time(traj) < now) return SubmitResult::kRejectedExpired;
  newest_id_ = traj.plan_id;
  any_accepted_ = true;
  heartbeat(now);
  pending_ = std::move(traj);
  return SubmitResult::kAccepted;
}

void Supervisor::heartbeat(TimeNs t) {
  if (!last_heartbeat_ || t > *last_heartbeat_) last_heartbeat_ = t;
}

const SupervisorOutput& Supervisor::diverged(TimeNs now, const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                             const Eigen::Vector3d& a0, double resume_position_m,
                                             double resume_velocity_mps) {
  out_.reason = Transition::kNone;
  out_.reference_changed = false;
  if (active_) out_.plan_id = active_->plan_id;
  active_.reset();
  pending_.reset();
  hold_near_ = true;
  near_p_ = resume_position_m;
  near_v_ = resume_velocity_mps;
  started_ = true;
  enter_brake(now, p, v, a0, Transition::kDiverged);
  return out_;
}

traj::Piece Supervisor::brake_piece(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a0,
                                    const SupervisorOptions& o) {
  // The shortest stop whose exact peak acceleration stays within the limit (or within |a0| when
  // the vehicle already decelerates harder): durations from the constant-deceleration time |v|/decel
  // up, stop point p + v·T/2 (the constant-deceleration distance for this T). A vehicle already
  // braking hard keeps braking (a fresh tracker mid-flight used to start from twice the distance).
  const double limit = std::max(o.brake_decel_mps2, a0.norm()) * 1.0001;
  double T = std::max(o.brake_min_time_s, v.norm() / limit);
  traj::Piece piece;
  for (int it = 0; it < 60; ++it) {
    traj::State from, to;
    from.p = p;
    from.v = v;
    from.a = a0;
    to.p = p + 0.5 * T * v;
    piece = traj::min_snap_fixed_time(from, to, T);
    if (traj::poly::max_derivative_norm(piece, 2) <= limit) break;
    T *= 1.1;
  }
  return piece;
}

traj::Piece Supervisor::ramp_piece(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a0,
                                   double T) {
  // Minimum snap with p(T), v(T) free: the natural boundary conditions p⁽⁶⁾(T) = p⁽⁷⁾(T) = 0 leave a
  // 5th-order polynomial; c4, c5 from a(T) = j(T) = 0 (jerk 0 at the start as well).
  traj::Piece piece;
  piece.duration = T;
  piece.coeffs.setZero();
  piece.coeffs.col(0) = p;
  piece.coeffs.col(1) = v;
  piece.coeffs.col(2) = 0.5 * a0;
  // a(T) = a0 + 12 c4 T² + 20 c5 T³ = 0,  j(T) = 24 c4 T + 60 c5 T² = 0  →  c5 = −(2/5) c4 / T.
  const Eigen::Vector3d c4 = -a0 / (12.0 * T * T - 8.0 * T * T);
  piece.coeffs.col(4) = c4;
  piece.coeffs.col(5) = -0.4 * c4 / T;
  return piece;
}

void Supervisor::enter_brake(TimeNs now, const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a0,
                             Transition why) {
  brake_.pieces().clear();
  SupervisorOptions o = opts_;
  if (why == Transition::kDiverged) o.brake_decel_mps2 = std::max(o.brake_decel_mps2, o.diverged_decel_mps2);
  // A braking acceleration (against v) is kept, however hard: the brake starts from it. (Ramping a
  // hard brake out first threw the stop away: a diverged vehicle the MPC was already braking at
  // 12 m/s^2 sped on from 3.5 to 3.9 m/s and needed 2.9 m.)
  const bool braking = a0.dot(v) < -0.7 * a0.norm() * v.norm();
  if (a0.norm() > o.brake_decel_mps2 && !braking) {
    // An acceleration beyond the brake's limit (a diverged vehicle's): ramp it out first, at the
    // ramp jerk, then the brake from where that leaves the vehicle (continuous in p, v, a, j).
    const traj::Piece r = ramp_piece(p, v, a0, std::max(0.05, a0.norm() / o.brake_ramp_jerk_mps3));
    brake_.pieces().push_back(r);
    brake_.pieces().push_back(brake_piece(r.position(r.duration), r.velocity(r.duration), Eigen::Vector3d::Zero(), o));
  } else {
    brake_.pieces().push_back(brake_piece(p, v, a0, o));
  }
  brake_start_ = now;
  out_.mode = Mode::kBrakeHover;
  out_.reason = why;
  out_.reference = &brake_;
  out_.reference_start = now;
  out_.reference_changed = true;
}

const SupervisorOutput& Supervisor::update(TimeNs now, const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                           const Eigen::Vector3d& a_ref) {
  out_.reason = Transition::kNone;
  out_.reference_changed = false;
  const TimeNs horizon = s_to_ns(opts_.horizon_s);
  const bool heartbeat_fresh =
      last_heartbeat_ && static_cast<double>(now - *last_heartbeat_) <= opts_.heartbeat_timeout_s * 1e9;

  // After a divergence only a trajectory that starts near the vehicle is promoted.
  if (hold_near_ && pending_ && pending_->start_time <= now) {
    const double tl = std::clamp(ns_to_s(now - pending_->start_time), 0.0, pending_->traj.duration());
    const traj::State st = pending_->traj.state(tl);
    if ((st.p - p).norm() > near_p_ || (st.v - v).norm() > near_v_) {
      pending_.reset();
      ++far_rejections_;
    }
  }
  // P: promote a pending trajectory whose start has come.
  if (pending_ && pending_->start_time <= now) {
    hold_near_ = false;
    active_ = std::move(pending_);
    pending_.reset();
    if (end_time(*active_) <= now) {
      // It ended while pending (update was not called for a long time): nothing to follow.
      out_.plan_id = active_->plan_id;
      active_.reset();
      enter_brake(now, p, v, a_ref, Transition::kEnded);
      started_ = true;
      return out_;
    }
    const bool covers = end_time(*active_) >= now + horizon;
    out_.mode = covers && heartbeat_fresh ? Mode::kTracking : Mode::kFollowToStop;
    out_.reason = Transition::kPromote;
    out_.reference = &active_->traj;
    out_.reference_start = active_->start_time;
    out_.plan_id = active_->plan_id;
    out_.reference_changed = true;
    started_ = true;
    return out_;
  }
  if (!started_) {  // I: no trajectory at all yet.
    started_ = true;
    enter_brake(now, p, v, a_ref, Transition::kInitial);
    return out_;
  }
  if (out_.mode == Mode::kTracking || out_.mode == Mode::kFollowToStop) {
    // E: ended → brake (from the state; the plan ended at rest, so this is a hold in practice).
    if (now >= end_time(*active_)) {
      enter_brake(now, p, v, a_ref, Transition::kEnded);
      return out_;
    }
    if (out_.mode == Mode::kTracking) {
      if (!heartbeat_fresh) {  // H
        out_.mode = Mode::kFollowToStop;
        out_.reason = Transition::kHeartbeat;
      } else if (end_time(*active_) < now + horizon) {  // C
        out_.mode = Mode::kFollowToStop;
        out_.reason = Transition::kCoverage;
      }
    }
  }
  return out_;
}

}  // namespace tn::control
