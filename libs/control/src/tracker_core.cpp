#include "tn/control/tracker_core.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace tn::control {

Status TrackerOptions::load(const ConfigNode& root) {
  TN_RETURN_IF_ERROR(root.get("rate", rate_hz, Range::Closed(10, 1000), "Hz"));
  TN_RETURN_IF_ERROR(root.get("odometry_timeout", odometry_timeout_s, Range::OpenClosed(0, 1), "s"));
  TN_RETURN_IF_ERROR(root.get("imu_timeout", imu_timeout_s, Range::OpenClosed(0, 1), "s"));
  TN_RETURN_IF_ERROR(root.get("predict_odometry", predict_odometry));
  TN_RETURN_IF_ERROR(root.get("late_threshold", late_threshold_s, Range::OpenClosed(0, 1), "s"));
  TN_RETURN_IF_ERROR(root.get("max_prediction", max_prediction_s, Range::OpenClosed(0, 1), "s"));
  TN_RETURN_IF_ERROR(root.get("planner_node", planner_node));
  TN_RETURN_IF_ERROR(root.get("heartbeat_period", heartbeat_period_s, Range::OpenClosed(0, 10), "s"));
  auto m = root.child("mpc");
  if (!m) return m.status();
  TN_RETURN_IF_ERROR(mpc.load(*m));
  auto j = root.child("join");
  if (!j) return j.status();
  TN_RETURN_IF_ERROR(join.load(*j));
  auto g = root.child("guard");
  if (!g) return g.status();
  TN_RETURN_IF_ERROR(guard.load(*g));
  auto d = root.child("delay");
  if (!d) return d.status();
  TN_RETURN_IF_ERROR(delay.load(*d));
  auto s = root.child("supervisor");
  if (!s) return s.status();
  // The coverage the supervisor demands is the MPC's horizon unless configured explicitly.
  if (!s->has("horizon")) supervisor.horizon_s = mpc.horizon * mpc.dt_s;
  TN_RETURN_IF_ERROR(supervisor.load(*s));
  auto rt = root.child("realtime");
  if (!rt) return rt.status();
  TN_RETURN_IF_ERROR(realtime.load(*rt));
  return validate().with_context(root.where());
}

Status TrackerOptions::validate() const {
  if (!(rate_hz >= 10 && rate_hz <= 1000))
    return InvalidArgument("tracker.rate = ", rate_hz, " is outside [10, 1000] Hz");
  if (!(odometry_timeout_s > 0 && odometry_timeout_s <= 1))
    return InvalidArgument("tracker.odometry_timeout = ", odometry_timeout_s, " is outside (0, 1] s");
  if (!(imu_timeout_s > 0 && imu_timeout_s <= 1))
    return InvalidArgument("tracker.imu_timeout = ", imu_timeout_s, " is outside (0, 1] s");
  TN_RETURN_IF_ERROR(mpc.validate());
  if (!(late_threshold_s > 0 && late_threshold_s <= 1))
    return InvalidArgument("tracker.late_threshold = ", late_threshold_s, " s is outside (0, 1]");
  if (!(max_prediction_s > 0 && max_prediction_s <= 1))
    return InvalidArgument("tracker.max_prediction = ", max_prediction_s, " s is outside (0, 1]");
  TN_RETURN_IF_ERROR(join.validate());
  TN_RETURN_IF_ERROR(guard.validate());
  TN_RETURN_IF_ERROR(delay.validate());
  TN_RETURN_IF_ERROR(supervisor.validate());
  return Status::Ok();
}

TrackerCore::TrackerCore(const VehicleConfig& vehicle, const TrackerOptions& options, Mpc mpc, Supervisor sup)
    : vehicle_(vehicle),
      opt_(options),
      mpc_(std::move(mpc)),
      sup_(std::move(sup)),
      guard_(options.guard),
      predictor_(vehicle, options.mpc.rate_time_constant_s) {
  period_ns_ = std::max<TimeNs>(1, s_to_ns(1.0 / options.rate_hz));
}

Expected<TrackerCore> TrackerCore::create(const VehicleConfig& vehicle, const TrackerOptions& options) {
  TN_RETURN_IF_ERROR(vehicle.validate());
  if (options.guard.enabled && options.guard.max_tilt_deg <= vehicle.tilt_max_deg)
    return InvalidArgument("guard.max_tilt = ", options.guard.max_tilt_deg,
                           " deg must lie above the vehicle's limits.tilt_max = ", vehicle.tilt_max_deg,
                           " deg (plans tilt that far)");
  if (options.mpc.max_reference_tilt_rad * 180.0 / M_PI < vehicle.tilt_max_deg)
    return InvalidArgument("mpc.limits.reference_tilt = ", options.mpc.max_reference_tilt_rad * 180.0 / M_PI,
                           " deg must not lie below the vehicle's limits.tilt_max = ", vehicle.tilt_max_deg, " deg");
  TN_RETURN_IF_ERROR(options.validate());
  auto mpc = Mpc::create(vehicle, options.mpc);
  if (!mpc) return mpc.status();
  auto sup = Supervisor::create(options.supervisor);
  if (!sup) return sup.status();
  return TrackerCore(vehicle, options, std::move(*mpc), std::move(*sup));
}

SubmitResult TrackerCore::submit(PlannedTrajectory trajectory, TimeNs now) {
  const SubmitResult r = sup_.submit(std::move(trajectory), now);
  if (r == SubmitResult::kAccepted)
    ++stats_.trajectories_accepted;
  else
    ++stats_.trajectories_rejected;
  return r;
}

void TrackerCore::reset() {
  if (auto sup = Supervisor::create(opt_.supervisor)) sup_ = std::move(*sup);  // validated in create()
  mpc_.clear_reference();
  mpc_.reset();
  guard_.reset();
  predictor_.clear();
  last_apply_ = 0;
  last_command_ = 0;
  has_command_ = false;
  guard_reason_[0] = '\0';
  has_odom_ = false;
  has_imu_ = false;
  has_force_ = false;
  force_.setZero();
  stepped_ = false;
  out_ = TrackerOutput{};
}

void TrackerCore::planner_heartbeat(TimeNs now) {
  sup_.heartbeat(now);
  ++stats_.planner_heartbeats;
}

void TrackerCore::set_odometry(const OdometryInput& odom) {
  odom_ = odom;
  has_odom_ = true;
}

void TrackerCore::set_imu(TimeNs stamp, const Eigen::Vector3d& gyro_radps, const Eigen::Vector3d& force) {
  const double dt = has_imu_ ? ns_to_s(stamp - imu_stamp_) : 0.0;
  if (force.allFinite()) {
    const double alpha = has_force_ && dt > 0 ? 1.0 - std::exp(-dt / 0.02) : 1.0;
    force_ += alpha * (force - force_);
    has_force_ = true;
  }
  imu_stamp_ = stamp;
  gyro_ = gyro_radps;
  has_imu_ = true;
}

void TrackerCore::join_if_off(const VehicleState& s, TimeNs t) {
  const traj::State r = mpc_.trajectory_state(t);
  const Eigen::Vector3d e_p = s.p - r.p, e_v = s.v - r.v;
  if (e_p.norm() <= opt_.join.position_m && e_v.norm() <= opt_.join.velocity_mps) return;
  Eigen::Vector3d e_a = vehicle_acceleration(s) - r.a;
  if (e_a.norm() > opt_.join.accel_mps2) e_a *= opt_.join.accel_mps2 / e_a.norm();
  const traj::Piece e =
      join_error_piece(e_p, e_v, e_a, mpc_.trajectory(), ns_to_s(t - mpc_.trajectory_start()), opt_.join);
  mpc_.set_join(e, t);
  ++stats_.joins;
  stats_.last_join_position_m = e_p.norm();
  stats_.last_join_velocity_mps = e_v.norm();
  stats_.last_join_time_s = e.duration;
}

Eigen::Vector3d TrackerCore::vehicle_acceleration(const VehicleState& s) const {
  const Eigen::Vector3d g(0, 0, kGravity);
  if (has_force_ && out_.imu_fresh) return s.q.normalized() * force_ - g;
  return (s.q * Eigen::Vector3d::UnitZ()) * mpc_.thrust_estimate() - g - vehicle_.drag_coeff_per_s * s.v;
}

const TrackerOutput& TrackerCore::step(TimeNs now, TimeNs apply_at) {
  ++stats_.steps;
  out_.stamp = now;
  out_.guard_tripped = false;
  out_.imu_fresh = has_imu_ && ns_to_s(now - imu_stamp_) <= opt_.imu_timeout_s;
  if (!out_.imu_fresh) ++stats_.imu_stale;
  const double odom_age_s = ns_to_s(now - odom_.stamp);
  if (!has_odom_ || odom_age_s > opt_.odometry_timeout_s) {
    out_.valid = false;
    out_.reason = Transition::kNone;
    ++stats_.no_odometry;
    return out_;
  }
  // The MPC's time: when the command takes effect (monotonic, never before the cycle).
  TimeNs t_a = std::max({apply_at, now, last_apply_});
  last_apply_ = t_a;
  out_.apply_at = t_a;
  out_.measured_rate_radps = out_.imu_fresh ? gyro_ : odom_.w;
  // 1. The state at t_a: the odometry predicted from its stamp under the commands sent since.
  const double prediction_s = std::max(0.0, ns_to_s(t_a - odom_.stamp));
  VehicleState s;
  if (opt_.predict_odometry) {
    const TimeNs to = odom_.stamp + s_to_ns(std::min(prediction_s, opt_.max_prediction_s));
    const PredictedState ps = predictor_.predict(odom_.p, odom_.v, odom_.q, out_.measured_rate_radps, odom_.stamp, to);
    s.p = ps.p;
    s.v = ps.v;
    s.q = ps.q;
    s.w = ps.w;
    if (ps.thrust_known) s.thrust_mps2 = ps.thrust_mps2;
  } else {
    s.p = odom_.p;
    s.v = odom_.v;
    s.q = odom_.q;
    s.w = out_.measured_rate_radps;
  }
  out_.prediction_s = prediction_s;
  out_.late = prediction_s > opt_.late_threshold_s;

  // 2. Which reference.
  Eigen::Vector3d a_ref = Eigen::Vector3d::Zero();
  if (mpc_.has_reference()) {
    const ReferencePoint r = mpc_.reference_at(t_a);
    a_ref = r.R.col(2) * r.thrust - Eigen::Vector3d(0, 0, kGravity) - vehicle_.drag_coeff_per_s * r.v;
  }
  const SupervisorOutput* so = &sup_.update(t_a, s.p, s.v, a_ref);
  // After a gap in the commands the vehicle flew on without us: join the plan again if it is off.
  if (opt_.join.enabled && has_command_ && !so->reference_changed && so->mode != Mode::kBrakeHover &&
      mpc_.has_reference() && ns_to_s(t_a - last_command_) > opt_.join.after_gap_s) {
    const std::uint64_t before = stats_.joins;
    join_if_off(s, t_a);
    if (stats_.joins != before) {
      ++stats_.joins_after_gap;
      guard_.reset();
    }
  }
  // 3. The divergence guard, against the reference the MPC is following.
  const bool following = so->mode != Mode::kBrakeHover && mpc_.has_reference() && !so->reference_changed;
  double ep = 0, ev = 0, ea = 0;
  const double tilt = std::acos(std::clamp((s.q.normalized() * Eigen::Vector3d::UnitZ()).z(), -1.0, 1.0));
  if (following) {
    const ReferencePoint r = mpc_.reference_at(t_a);
    ep = (s.p - r.p).norm();
    ev = (s.v - r.v).norm();
    // The thrust axis's error: the body is symmetric about it, so a yaw error is harmless.
    const Eigen::Vector3d zb = s.q.normalized() * Eigen::Vector3d::UnitZ();
    ea = std::acos(std::clamp(zb.dot(r.R.col(2)), -1.0, 1.0));
  }
  const GuardTrip& trip = guard_.update(t_a, following, ep, ev, ea, tilt);
  if (trip.tripped) {
    // The brake starts on the vehicle: its position, velocity and acceleration now (a reference
    // attitude far from the vehicle's is what the linear MPC handles worst); the supervisor ramps
    // an acceleration beyond the brake's limit out first.
    const Eigen::Vector3d a_vehicle = vehicle_acceleration(s);
    so = &sup_.diverged(t_a, s.p, s.v, a_vehicle, opt_.guard.resume_position_m, opt_.guard.resume_velocity_mps);
    ++stats_.guard_trips;
    out_.guard_tripped = true;
    const bool deg = trip.quantity == GuardQuantity::kAttitude || trip.quantity == GuardQuantity::kTilt;
    std::snprintf(guard_reason_, sizeof(guard_reason_),
                  "%s error %.2f %s > %.2f %s for %.2f s at t = %.2f s (v %.1f %.1f %.1f m/s, a %.1f %.1f %.1f m/s^2)",
                  to_string(trip.quantity), trip.value,
                  deg ? "deg" : (trip.quantity == GuardQuantity::kPosition ? "m" : "m/s"), trip.bound,
                  deg ? "deg" : (trip.quantity == GuardQuantity::kPosition ? "m" : "m/s"), trip.duration_s,
                  ns_to_s(t_a), s.v.x(), s.v.y(), s.v.z(), a_vehicle.x(), a_vehicle.y(), a_vehicle.z());
  }
  if (so->reference_changed) guard_.reset();
  // 4. A new reference, joined from the vehicle when it is not on it.
  if (so->reference_changed && so->reference) {
    const Eigen::Vector3d x = s.q * Eigen::Vector3d::UnitX();
    mpc_.set_reference(*so->reference, so->reference_start, std::atan2(x.y(), x.x()));
    // A plan the vehicle is not on (a restart mid-flight, a plan from elsewhere): join it from the
    // vehicle's state (join.hpp) instead of handing the MPC the whole error.
    if (opt_.join.enabled && so->mode != Mode::kBrakeHover) join_if_off(s, t_a);
  }
  if (stepped_ && so->mode != last_mode_) ++stats_.mode_changes;
  last_mode_ = so->mode;
  stepped_ = true;

  // 5. The command, for t_a.
  const MpcCommand c = mpc_.compute(s, t_a);
  out_.valid = c.valid;
  out_.thrust_mps2 = c.thrust_mps2;
  out_.body_rate_radps = c.body_rate_radps;
  out_.mode = so->mode;
  out_.reason = trip.tripped ? Transition::kDiverged : so->reason;
  out_.plan_id = so->plan_id;
  out_.position_error_m = c.position_error_m;
  out_.joining = mpc_.joining(t_a);
  out_.qp_status = c.qp.status;
  out_.qp_iterations = c.qp.iterations;
  if (c.valid) {
    predictor_.record(t_a, c.thrust_mps2, c.body_rate_radps);
    last_command_ = t_a;
    has_command_ = true;
    ++stats_.commands;
    stats_.odometry_age_sum_s += odom_age_s;
    stats_.max_odometry_age_s = std::max(stats_.max_odometry_age_s, odom_age_s);
    stats_.prediction_sum_s += prediction_s;
    stats_.prediction_max_s = std::max(stats_.prediction_max_s, prediction_s);
    if (out_.late) {
      ++stats_.late_cycles;
      stats_.late_sum_s += prediction_s;
    }
  }
  stats_.far_rejections = sup_.far_rejections();
  if (c.qp.status != QpStatus::kSolved) ++stats_.qp_not_solved;
  if (so->mode == Mode::kTracking)
    stats_.max_position_error_m = std::max(stats_.max_position_error_m, c.position_error_m.norm());
  return out_;
}

}  // namespace tn::control
