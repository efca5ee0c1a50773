#include "tn/sim/odometry.hpp"

#include <cmath>

namespace tn::sim {

Status OdometryOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("rate", rate_hz, Range::OpenClosed(0, 1000), "Hz"));
  TN_RETURN_IF_ERROR(node.get("position_sigma", position_sigma_m, Range::Closed(0, 10), "m"));
  TN_RETURN_IF_ERROR(node.get("velocity_sigma", velocity_sigma_mps, Range::Closed(0, 10), "m/s"));
  TN_RETURN_IF_ERROR(node.get("attitude_sigma", attitude_sigma_deg, Range::Closed(0, 45), "deg"));
  TN_RETURN_IF_ERROR(node.get("angular_velocity_sigma", angular_velocity_sigma_radps, Range::Closed(0, 10), "rad/s"));
  TN_RETURN_IF_ERROR(node.get("position_drift", position_drift_m_per_sqrt_s, Range::Closed(0, 1), "m/sqrt(s)"));
  int s = static_cast<int>(seed & 0x7fffffff);
  TN_RETURN_IF_ERROR(node.get("seed", s, Range::Closed(0, 2147483647)));
  seed = static_cast<std::uint64_t>(s);
  return validate().with_context(node.where());
}

Status OdometryOptions::validate() const {
  if (!(rate_hz > 0 && rate_hz <= 1000))
    return InvalidArgument("odometry.rate = ", rate_hz, " is outside (0, 1000] Hz");
  for (double x : {position_sigma_m, velocity_sigma_mps, attitude_sigma_deg, angular_velocity_sigma_radps,
                   position_drift_m_per_sqrt_s})
    if (!(x >= 0 && std::isfinite(x))) return InvalidArgument("odometry: noise parameters must be finite and >= 0");
  return Status::Ok();
}

TimeNs OdometryOptions::period_ns() const { return s_to_ns(1.0 / rate_hz); }

Odometry::Odometry(const OdometryOptions& options) : opt_(options), rng_(options.seed) {}

Expected<Odometry> Odometry::create(const OdometryOptions& options) {
  TN_RETURN_IF_ERROR(options.validate());
  return Odometry(options);
}

OdometrySample Odometry::sample(const QuadState& state, TimeNs stamp) {
  double dt = has_last_ ? ns_to_s(stamp - last_) : 0.0;
  if (!(dt > 0)) dt = 0.0;
  last_ = stamp;
  has_last_ = true;
  if (opt_.position_drift_m_per_sqrt_s > 0) drift_ += opt_.position_drift_m_per_sqrt_s * std::sqrt(dt) * rng_.normal3();
  const double sth = opt_.attitude_sigma_deg * M_PI / 180.0;
  OdometrySample s;
  s.stamp = stamp;
  s.position = state.p + drift_ + opt_.position_sigma_m * rng_.normal3();
  const Eigen::Vector3d dth = sth * rng_.normal3();
  const double a = dth.norm();
  const Eigen::Quaterniond dq =
      a > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(a, dth / a)) : Eigen::Quaterniond::Identity();
  s.orientation = (dq * state.q).normalized();
  s.linear_velocity = state.v + opt_.velocity_sigma_mps * rng_.normal3();
  s.angular_velocity = state.w + opt_.angular_velocity_sigma_radps * rng_.normal3();
  const double vp = opt_.position_sigma_m * opt_.position_sigma_m, va = sth * sth;
  const double vv = opt_.velocity_sigma_mps * opt_.velocity_sigma_mps;
  const double vw = opt_.angular_velocity_sigma_radps * opt_.angular_velocity_sigma_radps;
  s.pose_variance = {vp, vp, vp, va, va, va};
  s.twist_variance = {vv, vv, vv, vw, vw, vw};
  return s;
}

}  // namespace tn::sim
