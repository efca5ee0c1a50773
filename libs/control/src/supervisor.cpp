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
  return Status::Ok();
}

Status SupervisorOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("horizon", horizon_s, Range::Closed(0, 10), "s"));
  TN_RETURN_IF_ERROR(node.get("heartbeat_timeout", heartbeat_timeout_s, Range::OpenClosed(0, 60), "s"));
  TN_RETURN_IF_ERROR(node.get("brake.decel", brake_decel_mps2, Range::OpenClosed(0, 50), "m/s^2"));
  TN_RETURN_IF_ERROR(node.get("brake.min_time", brake_min_time_s, Range::OpenClosed(0, 10), "s"));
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

traj::Piece Supervisor::brake_piece(const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a0,
                                    const SupervisorOptions& o) {
  // Duration from a constant-deceleration stop (|v|/decel), then lengthened until the exact peak
  // acceleration of the 7th-order piece is within the limit. Stop point: p + v·T/2 (the
  // constant-deceleration distance for this T).
  double T = std::max(o.brake_min_time_s, 2.0 * v.norm() / o.brake_decel_mps2);
  traj::Piece piece;
  for (int it = 0; it < 40; ++it) {
    traj::State from, to;
    from.p = p;
    from.v = v;
    from.a = a0;
    to.p = p + 0.5 * T * v;
    piece = traj::min_snap_fixed_time(from, to, T);
    // With |a0| above the limit the limit cannot hold at t = 0: then ask for no more than |a0|.
    const double amax = traj::poly::max_derivative_norm(piece, 2);
    if (amax <= std::max(o.brake_decel_mps2, a0.norm()) * 1.0001) break;
    T *= 1.2;
  }
  return piece;
}

void Supervisor::enter_brake(TimeNs now, const Eigen::Vector3d& p, const Eigen::Vector3d& v, const Eigen::Vector3d& a0,
                             Transition why) {
  brake_.pieces().clear();
  brake_.pieces().push_back(brake_piece(p, v, a0, opts_));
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

  // P: promote a pending trajectory whose start has come.
  if (pending_ && pending_->start_time <= now) {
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
