#include "tn/control/tracker_core.hpp"

#include <algorithm>
#include <cmath>

namespace tn::control {

Status TrackerOptions::load(const ConfigNode& root) {
  TN_RETURN_IF_ERROR(root.get("rate", rate_hz, Range::Closed(10, 1000), "Hz"));
  TN_RETURN_IF_ERROR(root.get("odometry_timeout", odometry_timeout_s, Range::OpenClosed(0, 1), "s"));
  TN_RETURN_IF_ERROR(root.get("imu_timeout", imu_timeout_s, Range::OpenClosed(0, 1), "s"));
  TN_RETURN_IF_ERROR(root.get("predict_odometry", predict_odometry));
  TN_RETURN_IF_ERROR(root.get("planner_node", planner_node));
  TN_RETURN_IF_ERROR(root.get("heartbeat_period", heartbeat_period_s, Range::OpenClosed(0, 10), "s"));
  auto m = root.child("mpc");
  if (!m) return m.status();
  TN_RETURN_IF_ERROR(mpc.load(*m));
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
  TN_RETURN_IF_ERROR(supervisor.validate());
  return Status::Ok();
}

TrackerCore::TrackerCore(const VehicleConfig& vehicle, const TrackerOptions& options, Mpc mpc, Supervisor sup)
    : vehicle_(vehicle), opt_(options), mpc_(std::move(mpc)), sup_(std::move(sup)) {
  period_ns_ = std::max<TimeNs>(1, s_to_ns(1.0 / options.rate_hz));
}

Expected<TrackerCore> TrackerCore::create(const VehicleConfig& vehicle, const TrackerOptions& options) {
  TN_RETURN_IF_ERROR(vehicle.validate());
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
  has_odom_ = false;
  has_imu_ = false;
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

void TrackerCore::set_imu(TimeNs stamp, const Eigen::Vector3d& gyro_radps) {
  imu_stamp_ = stamp;
  gyro_ = gyro_radps;
  has_imu_ = true;
}

const TrackerOutput& TrackerCore::step(TimeNs now) {
  ++stats_.steps;
  out_.stamp = now;
  out_.imu_fresh = has_imu_ && ns_to_s(now - imu_stamp_) <= opt_.imu_timeout_s;
  if (!out_.imu_fresh) ++stats_.imu_stale;
  const double odom_age_s = ns_to_s(now - odom_.stamp);
  if (!has_odom_ || odom_age_s > opt_.odometry_timeout_s) {
    out_.valid = false;
    out_.reason = Transition::kNone;
    ++stats_.no_odometry;
    return out_;
  }
  VehicleState s;
  s.p = odom_.p;
  s.v = odom_.v;
  s.q = odom_.q;
  if (opt_.predict_odometry && odom_age_s > 0) s.p += odom_.v * odom_age_s;
  out_.measured_rate_radps = out_.imu_fresh ? gyro_ : odom_.w;

  Eigen::Vector3d a_ref = Eigen::Vector3d::Zero();
  if (mpc_.has_reference()) {
    const ReferencePoint r = mpc_.reference_at(now);
    a_ref = r.R.col(2) * r.thrust - Eigen::Vector3d(0, 0, kGravity) - vehicle_.drag_coeff_per_s * r.v;
  }
  const SupervisorOutput& so = sup_.update(now, s.p, s.v, a_ref);
  if (so.reference_changed && so.reference) {
    const Eigen::Vector3d x = s.q * Eigen::Vector3d::UnitX();
    mpc_.set_reference(*so.reference, so.reference_start, std::atan2(x.y(), x.x()));
  }
  if (stepped_ && so.mode != last_mode_) ++stats_.mode_changes;
  last_mode_ = so.mode;
  stepped_ = true;

  const MpcCommand c = mpc_.compute(s, now);
  out_.valid = c.valid;
  out_.thrust_mps2 = c.thrust_mps2;
  out_.body_rate_radps = c.body_rate_radps;
  out_.mode = so.mode;
  out_.reason = so.reason;
  out_.plan_id = so.plan_id;
  out_.position_error_m = c.position_error_m;
  out_.qp_status = c.qp.status;
  out_.qp_iterations = c.qp.iterations;
  if (c.valid) {
    ++stats_.commands;
    stats_.odometry_age_sum_s += odom_age_s;
    stats_.max_odometry_age_s = std::max(stats_.max_odometry_age_s, odom_age_s);
  }
  if (c.qp.status != QpStatus::kSolved) ++stats_.qp_not_solved;
  if (so.mode == Mode::kTracking)
    stats_.max_position_error_m = std::max(stats_.max_position_error_m, c.position_error_m.norm());
  return out_;
}

}  // namespace tn::control
