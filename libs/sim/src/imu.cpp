#include "tn/sim/imu.hpp"

#include <cmath>

namespace tn::sim {

namespace {
Status get_seed(const ConfigNode& node, std::uint64_t& seed) {
  int s = static_cast<int>(seed & 0x7fffffff);
  TN_RETURN_IF_ERROR(node.get("seed", s, Range::Closed(0, 2147483647)));
  seed = static_cast<std::uint64_t>(s);
  return Status::Ok();
}
}  // namespace

Status ImuOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("rate", rate_hz, Range::OpenClosed(0, 2000), "Hz"));
  TN_RETURN_IF_ERROR(node.get("gyro_noise_density", gyro_noise_density, Range::Closed(0, 1), "rad/s/sqrt(Hz)"));
  TN_RETURN_IF_ERROR(node.get("gyro_bias_random_walk", gyro_bias_random_walk, Range::Closed(0, 1), "rad/s^2/sqrt(Hz)"));
  TN_RETURN_IF_ERROR(node.get("gyro_bias_initial", gyro_bias_initial_sigma, Range::Closed(0, 1), "rad/s"));
  TN_RETURN_IF_ERROR(node.get("accel_noise_density", accel_noise_density, Range::Closed(0, 10), "m/s^2/sqrt(Hz)"));
  TN_RETURN_IF_ERROR(
      node.get("accel_bias_random_walk", accel_bias_random_walk, Range::Closed(0, 10), "m/s^3/sqrt(Hz)"));
  TN_RETURN_IF_ERROR(node.get("accel_bias_initial", accel_bias_initial_sigma, Range::Closed(0, 10), "m/s^2"));
  TN_RETURN_IF_ERROR(get_seed(node, seed));
  return validate().with_context(node.where());
}

Status ImuOptions::validate() const {
  if (!(rate_hz > 0 && rate_hz <= 2000)) return InvalidArgument("imu.rate = ", rate_hz, " is outside (0, 2000] Hz");
  for (double x : {gyro_noise_density, gyro_bias_random_walk, gyro_bias_initial_sigma, accel_noise_density,
                   accel_bias_random_walk, accel_bias_initial_sigma})
    if (!(x >= 0 && std::isfinite(x))) return InvalidArgument("imu: noise parameters must be finite and >= 0");
  return Status::Ok();
}

TimeNs ImuOptions::period_ns() const { return s_to_ns(1.0 / rate_hz); }

Imu::Imu(const ImuOptions& options) : opt_(options), rng_(options.seed) {
  bg_ = opt_.gyro_bias_initial_sigma * rng_.normal3();
  ba_ = opt_.accel_bias_initial_sigma * rng_.normal3();
}

Expected<Imu> Imu::create(const ImuOptions& options) {
  TN_RETURN_IF_ERROR(options.validate());
  return Imu(options);
}

ImuSample Imu::sample(const QuadState& state, const Eigen::Vector3d& a_world, TimeNs stamp) {
  const double dt_nominal = 1.0 / opt_.rate_hz;
  double dt = has_last_ ? ns_to_s(stamp - last_) : dt_nominal;
  if (!(dt > 0)) dt = dt_nominal;
  last_ = stamp;
  has_last_ = true;
  bg_ += opt_.gyro_bias_random_walk * std::sqrt(dt) * rng_.normal3();
  ba_ += opt_.accel_bias_random_walk * std::sqrt(dt) * rng_.normal3();
  const double sg = opt_.gyro_noise_density / std::sqrt(dt), sa = opt_.accel_noise_density / std::sqrt(dt);
  ImuSample s;
  s.stamp = stamp;
  s.orientation = state.q;
  s.angular_velocity = state.w + bg_ + sg * rng_.normal3();
  const Eigen::Vector3d f_world = a_world - Eigen::Vector3d(0, 0, -kGravity);
  s.linear_acceleration = state.q.conjugate() * f_world + ba_ + sa * rng_.normal3();
  return s;
}

}  // namespace tn::sim
