#include "tn/transport/sensor_msgs.hpp"

#include <algorithm>

namespace tn::transport {

namespace {
void assign(std::string& dst, std::string_view src) {
  if (dst != src) dst.assign(src.data(), src.size());
}
void set_vec(tn_msgs::Vector3& m, const Eigen::Vector3d& v) {
  m.x(v.x());
  m.y(v.y());
  m.z(v.z());
}
void set_quat(tn_msgs::Quaternion& m, const Eigen::Quaterniond& q) {
  m.w(q.w());
  m.x(q.x());
  m.y(q.y());
  m.z(q.z());
}
}  // namespace

void fill_odometry(const OdometryFields& f, std::string_view frame_id, std::string_view child_frame_id,
                   tn_msgs::Odometry& msg) {
  msg.header().stamp_ns(f.stamp_ns);
  assign(msg.header().frame_id(), frame_id);
  assign(msg.child_frame_id(), child_frame_id);
  set_vec(msg.position(), f.position);
  set_quat(msg.orientation(), f.orientation);
  set_vec(msg.linear_velocity(), f.linear_velocity);
  set_vec(msg.angular_velocity(), f.angular_velocity);
  msg.pose_covariance().fill(0.0);
  msg.twist_covariance().fill(0.0);
  for (int i = 0; i < 6; ++i) {
    msg.pose_covariance()[i * 7] = f.pose_variance[i];
    msg.twist_covariance()[i * 7] = f.twist_variance[i];
  }
}

OdometryFields odometry_from_msg(const tn_msgs::Odometry& msg) {
  OdometryFields f;
  f.stamp_ns = msg.header().stamp_ns();
  f.position = from_msg(msg.position());
  f.orientation = from_msg(msg.orientation());
  f.linear_velocity = from_msg(msg.linear_velocity());
  f.angular_velocity = from_msg(msg.angular_velocity());
  for (int i = 0; i < 6; ++i) {
    f.pose_variance[i] = msg.pose_covariance()[i * 7];
    f.twist_variance[i] = msg.twist_covariance()[i * 7];
  }
  return f;
}

void fill_imu(TimeNs stamp_ns, const Eigen::Vector3d& angular_velocity, const Eigen::Vector3d& specific_force,
              const Eigen::Quaterniond* orientation, tn_msgs::Imu& msg) {
  msg.header().stamp_ns(stamp_ns);
  assign(msg.header().frame_id(), "body");
  set_vec(msg.angular_velocity(), angular_velocity);
  set_vec(msg.linear_acceleration(), specific_force);
  msg.has_orientation(orientation != nullptr);
  set_quat(msg.orientation(), orientation ? *orientation : Eigen::Quaterniond::Identity());
}

void fill_point_cloud(TimeNs stamp_ns, std::string_view frame_id, const float* data, std::uint32_t count,
                      std::uint32_t stride, tn_msgs::PointCloud& msg) {
  msg.header().stamp_ns(stamp_ns);
  assign(msg.header().frame_id(), frame_id);
  msg.point_count(count);
  msg.point_stride(stride);
  const std::size_t n = static_cast<std::size_t>(count) * stride;
  msg.data().resize(n);  // keeps the capacity of earlier, larger scans
  if (n > 0) std::copy(data, data + n, msg.data().begin());
}

void fill_control(TimeNs stamp_ns, double thrust_mps2, const Eigen::Vector3d& body_rates_radps,
                  tn_msgs::ControlMode mode, std::uint64_t plan_id, tn_msgs::ControlCommand& msg) {
  msg.header().stamp_ns(stamp_ns);
  assign(msg.header().frame_id(), "body");
  msg.thrust_mps2(thrust_mps2);
  set_vec(msg.body_rates(), body_rates_radps);
  msg.mode(mode);
  msg.plan_id(plan_id);
}

void fill_clock(TimeNs stamp_ns, double rate_factor, tn_msgs::SimClock& msg) {
  msg.stamp_ns(stamp_ns);
  msg.rate_factor(rate_factor);
}

void fill_heartbeat(TimeNs stamp_ns, std::string_view node_name, tn_msgs::NodeState state, std::uint64_t seq,
                    std::string_view detail, tn_msgs::Heartbeat& msg) {
  msg.header().stamp_ns(stamp_ns);
  assign(msg.header().frame_id(), "");
  assign(msg.node_name(), node_name);
  msg.state(state);
  msg.seq(seq);
  assign(msg.detail(), detail);
}

const char* to_string(tn_msgs::ControlMode mode) {
  switch (mode) {
    case tn_msgs::CONTROL_MODE_DISARMED:
      return "disarmed";
    case tn_msgs::CONTROL_MODE_IDLE:
      return "idle";
    case tn_msgs::CONTROL_MODE_RATES:
      return "rates";
    case tn_msgs::CONTROL_MODE_EMERGENCY:
      return "emergency";
  }
  return "unknown";
}

const char* to_string(tn_msgs::NodeState state) {
  switch (state) {
    case tn_msgs::NODE_STATE_STARTING:
      return "starting";
    case tn_msgs::NODE_STATE_RUNNING:
      return "running";
    case tn_msgs::NODE_STATE_DEGRADED:
      return "degraded";
    case tn_msgs::NODE_STATE_ERROR:
      return "error";
    case tn_msgs::NODE_STATE_STOPPING:
      return "stopping";
  }
  return "unknown";
}

}  // namespace tn::transport
