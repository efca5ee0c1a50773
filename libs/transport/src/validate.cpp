#include "tn/transport/validate.hpp"

#include <bit>
#include <cmath>
#include <string>

namespace tn::transport {

namespace {

Status check_finite(std::string_view topic, const std::string& field, double v) {
  if (!std::isfinite(v)) return InvalidArgument(topic, ": ", field, " = ", v, " (must be finite)");
  return Status::Ok();
}

Status check_vec(std::string_view topic, const std::string& field, const tn_msgs::Vector3& v) {
  TN_RETURN_IF_ERROR(check_finite(topic, field + ".x", v.x()));
  TN_RETURN_IF_ERROR(check_finite(topic, field + ".y", v.y()));
  return check_finite(topic, field + ".z", v.z());
}

Status check_quat(std::string_view topic, const std::string& field, const tn_msgs::Quaternion& q) {
  TN_RETURN_IF_ERROR(check_finite(topic, field + ".w", q.w()));
  TN_RETURN_IF_ERROR(check_finite(topic, field + ".x", q.x()));
  TN_RETURN_IF_ERROR(check_finite(topic, field + ".y", q.y()));
  TN_RETURN_IF_ERROR(check_finite(topic, field + ".z", q.z()));
  const double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
  if (std::abs(n - 1.0) > kQuaternionNormTolerance)
    return InvalidArgument(topic, ": ", field, " has norm ", n, " (must be a unit quaternion, tolerance ",
                           kQuaternionNormTolerance, ")");
  return Status::Ok();
}

Status check_frame(std::string_view topic, const tn_msgs::Header& h, std::string_view want) {
  if (h.frame_id() != want)
    return InvalidArgument(topic, ": header.frame_id = '", h.frame_id(), "' (must be '", want, "')");
  return Status::Ok();
}

Status check_layer(std::string_view topic, const std::string& name, const tn_msgs::OccupancyLayer& l) {
  if (!(std::isfinite(l.resolution()) && l.resolution() > 0))
    return InvalidArgument(topic, ": ", name, ".resolution = ", l.resolution(), " (must be finite and > 0 m)");
  TN_RETURN_IF_ERROR(check_vec(topic, name + ".origin", l.origin()));
  if (l.size_x() == 0 || l.size_y() == 0 || l.size_z() == 0)
    return InvalidArgument(topic, ": ", name, " has dims ", l.size_x(), "x", l.size_y(), "x", l.size_z(),
                           " (every dim must be > 0)");
  const std::uint64_t cells = static_cast<std::uint64_t>(l.size_x()) * l.size_y() * l.size_z();
  if (cells > kMaxMapCells)
    return InvalidArgument(topic, ": ", name, " has ", cells, " cells (at most ", kMaxMapCells, ")");
  const std::uint64_t words = (cells + 63) / 64;
  if (l.occupied().size() != words)
    return InvalidArgument(topic, ": ", name, ".occupied has ", l.occupied().size(), " words (dims ", l.size_x(), "x",
                           l.size_y(), "x", l.size_z(), " need ", words, ")");
  if (l.known().size() != words)
    return InvalidArgument(topic, ": ", name, ".known has ", l.known().size(), " words (dims ", l.size_x(), "x",
                           l.size_y(), "x", l.size_z(), " need ", words, ")");
  return Status::Ok();
}

}  // namespace

Status validate(const tn_msgs::Odometry& msg, std::string_view topic) {
  if (msg.header().frame_id().empty()) return InvalidArgument(topic, ": header.frame_id is empty");
  if (msg.child_frame_id().empty()) return InvalidArgument(topic, ": child_frame_id is empty");
  TN_RETURN_IF_ERROR(check_vec(topic, "position", msg.position()));
  TN_RETURN_IF_ERROR(check_quat(topic, "orientation", msg.orientation()));
  TN_RETURN_IF_ERROR(check_vec(topic, "linear_velocity", msg.linear_velocity()));
  TN_RETURN_IF_ERROR(check_vec(topic, "angular_velocity", msg.angular_velocity()));
  for (std::size_t i = 0; i < msg.pose_covariance().size(); ++i)
    TN_RETURN_IF_ERROR(check_finite(topic, str("pose_covariance[", i, "]"), msg.pose_covariance()[i]));
  for (std::size_t i = 0; i < msg.twist_covariance().size(); ++i)
    TN_RETURN_IF_ERROR(check_finite(topic, str("twist_covariance[", i, "]"), msg.twist_covariance()[i]));
  return Status::Ok();
}

Status validate(const tn_msgs::Imu& msg, std::string_view topic) {
  TN_RETURN_IF_ERROR(check_vec(topic, "angular_velocity", msg.angular_velocity()));
  TN_RETURN_IF_ERROR(check_vec(topic, "linear_acceleration", msg.linear_acceleration()));
  if (msg.has_orientation()) TN_RETURN_IF_ERROR(check_quat(topic, "orientation", msg.orientation()));
  return Status::Ok();
}

Status validate(const tn_msgs::PointCloud& msg, std::string_view topic) {
  if (msg.header().frame_id().empty()) return InvalidArgument(topic, ": header.frame_id is empty");
  if (msg.point_stride() < 3 || msg.point_stride() > 64)
    return InvalidArgument(topic, ": point_stride = ", msg.point_stride(),
                           " (must be in [3, 64]: x y z [intensity ...])");
  if (msg.point_count() > kMaxCloudPoints)
    return InvalidArgument(topic, ": point_count = ", msg.point_count(), " (oversized: at most ", kMaxCloudPoints,
                           " points per cloud)");
  const std::uint64_t want = static_cast<std::uint64_t>(msg.point_count()) * msg.point_stride();
  if (msg.data().size() != want)
    return InvalidArgument(topic, ": data has ", msg.data().size(), " floats (point_count ", msg.point_count(),
                           " x point_stride ", msg.point_stride(), " = ", want, ")");
  return Status::Ok();
}

Status validate(const tn_msgs::OccupancyMap& msg, std::string_view topic) {
  TN_RETURN_IF_ERROR(check_frame(topic, msg.header(), "world"));
  TN_RETURN_IF_ERROR(check_vec(topic, "window_center", msg.window_center()));
  TN_RETURN_IF_ERROR(check_layer(topic, "high_res", msg.high_res()));
  TN_RETURN_IF_ERROR(check_layer(topic, "low_res", msg.low_res()));
  const auto& surf = msg.high_res_surface();
  if (!surf.empty()) {
    std::size_t occ = 0;
    for (std::uint64_t w : msg.high_res().occupied()) occ += static_cast<std::size_t>(std::popcount(w));
    if (surf.size() != 3 * occ)
      return InvalidArgument(topic, ": high_res_surface has ", surf.size(),
                             " octets; 3 per occupied high_res cell = ", 3 * occ, " expected (or none)");
    for (std::size_t i = 0; i < surf.size(); ++i)
      if (surf[i] == 255) return InvalidArgument(topic, ": high_res_surface[", i, "] = 255 is outside [0, 254]");
  }
  return Status::Ok();
}

Status validate(const tn_msgs::Mission& msg, std::string_view topic) {
  TN_RETURN_IF_ERROR(check_frame(topic, msg.header(), "world"));
  if (msg.waypoints().empty()) return InvalidArgument(topic, ": waypoints is empty (a mission needs a goal)");
  if (msg.waypoints().size() > kMaxMissionWaypoints)
    return InvalidArgument(topic, ": waypoints has ", msg.waypoints().size(), " entries (oversized: at most ",
                           kMaxMissionWaypoints, ")");
  for (std::size_t i = 0; i < msg.waypoints().size(); ++i)
    TN_RETURN_IF_ERROR(check_vec(topic, str("waypoints[", i, "]"), msg.waypoints()[i]));
  if (msg.has_speed_limit() && !(std::isfinite(msg.speed_limit_mps()) && msg.speed_limit_mps() > 0))
    return InvalidArgument(topic, ": speed_limit_mps = ", msg.speed_limit_mps(), " (must be finite and > 0 m/s)");
  return Status::Ok();
}

Status validate(const tn_msgs::ControlCommand& msg, std::string_view topic) {
  if (!(std::isfinite(msg.thrust_mps2()) && msg.thrust_mps2() >= 0))
    return InvalidArgument(topic, ": thrust_mps2 = ", msg.thrust_mps2(), " (must be finite and >= 0 m/s^2)");
  TN_RETURN_IF_ERROR(check_vec(topic, "body_rates", msg.body_rates()));
  switch (msg.mode()) {
    case tn_msgs::CONTROL_MODE_DISARMED:
    case tn_msgs::CONTROL_MODE_IDLE:
    case tn_msgs::CONTROL_MODE_RATES:
    case tn_msgs::CONTROL_MODE_EMERGENCY:
      return Status::Ok();
  }
  return InvalidArgument(topic, ": mode = ", static_cast<std::uint32_t>(msg.mode()), " (unknown ControlMode)");
}

Status validate(const tn_msgs::SimClock& msg, std::string_view topic) {
  if (!(std::isfinite(msg.rate_factor()) && msg.rate_factor() >= 0))
    return InvalidArgument(topic, ": rate_factor = ", msg.rate_factor(), " (must be finite and >= 0)");
  return Status::Ok();
}

Status OdometryGate::check(const tn_msgs::Odometry& msg, std::string_view topic) {
  TN_RETURN_IF_ERROR(validate(msg, topic));
  const std::int64_t t = msg.header().stamp_ns();
  const double x = msg.position().x(), y = msg.position().y(), z = msg.position().z();
  const double vx = msg.linear_velocity().x(), vy = msg.linear_velocity().y(), vz = msg.linear_velocity().z();
  std::lock_guard<std::mutex> lock(mu_);
  Status verdict = Status::Ok();
  const double speed = std::sqrt(vx * vx + vy * vy + vz * vz);
  if (speed > opt_.max_speed_mps) {
    ++jumps_;
    verdict =
        InvalidArgument(topic, ": linear_velocity has speed ", speed, " m/s (more than ", opt_.max_speed_mps, " m/s)");
  } else if (have_) {
    if (t == stamp_ && x == x_ && y == y_ && z == z_) {
      return Status::Ok();  // an identical repeat (a paused clock, a re-sent sample): harmless
    } else if (t <= stamp_) {
      ++stale_;
      verdict = InvalidArgument(topic, ": header.stamp_ns = ", t, " is not newer than the last accepted ", stamp_,
                                " (a different sample with an old stamp: replayed or reordered)");
    } else {
      const double dt = static_cast<double>(t - stamp_) * 1e-9;
      const double d = std::sqrt((x - x_) * (x - x_) + (y - y_) * (y - y_) + (z - z_) * (z - z_));
      const double allowed = opt_.max_speed_mps * dt + opt_.slack_m;
      if (d > allowed) {
        ++jumps_;
        verdict = InvalidArgument(topic, ": position jumped ", d, " m in ", dt, " s (at most ", allowed,
                                  " m: max speed ", opt_.max_speed_mps, " m/s + ", opt_.slack_m, " m)");
      }
    }
  }
  if (!verdict.ok()) {
    if (++streak_ < opt_.reanchor_after) return verdict;
    ++reanchors_;  // the source really moved on (a reset): take this sample as the new reference
  }
  streak_ = 0;
  have_ = true;
  stamp_ = t;
  x_ = x;
  y_ = y;
  z_ = z;
  return Status::Ok();
}

void OdometryGate::reset() {
  std::lock_guard<std::mutex> lock(mu_);
  have_ = false;
  streak_ = 0;
}

std::uint64_t OdometryGate::jumps() const {
  std::lock_guard<std::mutex> lock(mu_);
  return jumps_;
}
std::uint64_t OdometryGate::stale() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stale_;
}
std::uint64_t OdometryGate::reanchors() const {
  std::lock_guard<std::mutex> lock(mu_);
  return reanchors_;
}

}  // namespace tn::transport
