#pragma once
// Validators for incoming messages, for SubscriberOptions::validator. Each checks what a consumer
// relies on (finite numbers, unit quaternions, sizes that match the declared dimensions) and
// names the topic and field on failure: "tn/map: high_res.occupied has 10 words (dims 64x64x16
// need 1024)". The trajectory validator lives in trajectory_msg.hpp.
//
//   SubscriberOptions<tn_msgs::OccupancyMap> o;
//   o.validator = [](const tn_msgs::OccupancyMap& m) { return validate(m); };

#include <string_view>

#include "tn/core/status.hpp"
#include "tn/transport/msgs.hpp"
#include "tn/transport/topics.hpp"

namespace tn::transport {

inline constexpr double kQuaternionNormTolerance = 1e-3;   ///< | |q| − 1 | allowed.
inline constexpr std::uint64_t kMaxMapCells = 1ull << 31;  ///< Per layer; more is malformed.

/// Finite pose/twist/covariances, unit quaternion, frame ids set.
Status validate(const tn_msgs::Odometry& msg, std::string_view topic = topics::kOdometry);
/// Finite rates and specific force; unit quaternion when has_orientation.
Status validate(const tn_msgs::Imu& msg, std::string_view topic = topics::kImu);
/// point_stride >= 3, data.size() == point_count · point_stride (values may be any float).
Status validate(const tn_msgs::PointCloud& msg, std::string_view topic = topics::kLidarPoints);
/// Both layers: resolution > 0, finite origin, dims > 0 and <= kMaxMapCells cells, occupied and
/// known hold exactly ceil(cells / 64) words; frame "world".
Status validate(const tn_msgs::OccupancyMap& msg, std::string_view topic = topics::kMap);
/// At least one waypoint, all finite; speed limit > 0 when set; frame "world".
Status validate(const tn_msgs::Mission& msg, std::string_view topic = topics::kMission);
/// Finite thrust >= 0 and rates; a known mode.
Status validate(const tn_msgs::ControlCommand& msg, std::string_view topic = topics::kControl);
/// rate_factor finite and >= 0.
Status validate(const tn_msgs::SimClock& msg, std::string_view topic = topics::kClock);

}  // namespace tn::transport
