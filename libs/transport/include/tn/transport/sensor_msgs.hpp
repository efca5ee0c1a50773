#pragma once
// Converters between Eigen / plain values and the sensor, control, clock and heartbeat messages
// (topics tn/odometry, tn/ground_truth, tn/imu, tn/lidar/points, tn/control, tn/clock, tn/heartbeat).
//
// The `fill_*` functions write into an existing message so a daemon can reuse one message object
// per topic: once the message's strings and sequences have grown, filling it does not allocate
// (frame ids are short enough for the small-string buffer). The `*_from_msg` functions do not
// validate; use the validators of validate.hpp in the subscriber first.
//
//   tn_msgs::Odometry msg;                          // one per publisher, reused
//   tt::fill_odometry(fields, "world", "body", msg);
//   pub->publish(msg);

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string_view>

#include "tn/core/clock.hpp"
#include "tn/transport/msgs.hpp"

namespace tn::transport {

inline tn_msgs::Vector3 to_msg(const Eigen::Vector3d& v) {
  tn_msgs::Vector3 m;
  m.x(v.x());
  m.y(v.y());
  m.z(v.z());
  return m;
}
inline Eigen::Vector3d from_msg(const tn_msgs::Vector3& m) { return {m.x(), m.y(), m.z()}; }
/// (w, x, y, z), Hamilton.
inline tn_msgs::Quaternion to_msg(const Eigen::Quaterniond& q) {
  tn_msgs::Quaternion m;
  m.w(q.w());
  m.x(q.x());
  m.y(q.y());
  m.z(q.z());
  return m;
}
inline Eigen::Quaterniond from_msg(const tn_msgs::Quaternion& m) { return {m.w(), m.x(), m.y(), m.z()}; }

/// The content of an Odometry message (pose world ENU, linear velocity world ENU, body rates FLU).
struct OdometryFields {
  TimeNs stamp_ns = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();               ///< [m] world ENU.
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  ///< body FLU → world ENU.
  Eigen::Vector3d linear_velocity = Eigen::Vector3d::Zero();        ///< [m/s] world ENU.
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();       ///< [rad/s] body FLU.
  /// Diagonals of the 6×6 covariances (order of Odometry.idl); all zero = unknown.
  std::array<double, 6> pose_variance{};
  std::array<double, 6> twist_variance{};
};

/// Writes every field (covariances: the diagonals, zero elsewhere).
void fill_odometry(const OdometryFields& f, std::string_view frame_id, std::string_view child_frame_id,
                   tn_msgs::Odometry& msg);
OdometryFields odometry_from_msg(const tn_msgs::Odometry& msg);

/// An IMU sample: body rates and specific force (FLU); orientation when `orientation` is non-null.
void fill_imu(TimeNs stamp_ns, const Eigen::Vector3d& angular_velocity, const Eigen::Vector3d& specific_force,
              const Eigen::Quaterniond* orientation, tn_msgs::Imu& msg);

/// Points packed as `stride` float32 values each (x, y, z [m] in `frame_id`, then intensity):
/// `data` holds count·stride floats. msg.data() keeps its capacity across calls.
void fill_point_cloud(TimeNs stamp_ns, std::string_view frame_id, const float* data, std::uint32_t count,
                      std::uint32_t stride, tn_msgs::PointCloud& msg);

/// A ControlCommand (frame "body").
void fill_control(TimeNs stamp_ns, double thrust_mps2, const Eigen::Vector3d& body_rates_radps,
                  tn_msgs::ControlMode mode, std::uint64_t plan_id, tn_msgs::ControlCommand& msg);

void fill_clock(TimeNs stamp_ns, double rate_factor, tn_msgs::SimClock& msg);

/// A Heartbeat (frame_id empty). `detail` is copied (may allocate when it outgrows the buffer).
void fill_heartbeat(TimeNs stamp_ns, std::string_view node_name, tn_msgs::NodeState state, std::uint64_t seq,
                    std::string_view detail, tn_msgs::Heartbeat& msg);

const char* to_string(tn_msgs::ControlMode mode);  ///< "rates", "disarmed", ...
const char* to_string(tn_msgs::NodeState state);   ///< "running", "degraded", ...

}  // namespace tn::transport
