#pragma once
// Validators for incoming messages, for SubscriberOptions::validator. Each checks what a consumer
// relies on (finite numbers, unit quaternions, sizes that match the declared dimensions) and
// names the topic and field on failure: "tn/map: high_res.occupied has 10 words (dims 64x64x16
// need 1024)". The trajectory validator lives in trajectory_msg.hpp.
//
//   SubscriberOptions<tn_msgs::OccupancyMap> o;
//   o.validator = [](const tn_msgs::OccupancyMap& m) { return validate(m); };

#include <cstdint>
#include <mutex>
#include <string_view>

#include "tn/core/status.hpp"
#include "tn/transport/msgs.hpp"
#include "tn/transport/topics.hpp"

namespace tn::transport {

inline constexpr double kQuaternionNormTolerance = 1e-3;    ///< | |q| − 1 | allowed.
inline constexpr std::uint64_t kMaxMapCells = 1ull << 31;   ///< Per layer; more is malformed.
inline constexpr std::uint32_t kMaxCloudPoints = 1u << 19;  ///< 524288 points per cloud; more is oversized.
inline constexpr std::size_t kMaxMissionWaypoints = 10000;  ///< More waypoints is an oversized mission.

/// Finite pose/twist/covariances, unit quaternion, frame ids set.
Status validate(const tn_msgs::Odometry& msg, std::string_view topic = topics::kOdometry);
/// Finite rates and specific force; unit quaternion when has_orientation.
Status validate(const tn_msgs::Imu& msg, std::string_view topic = topics::kImu);
/// point_stride in [3, 64], point_count <= kMaxCloudPoints, data.size() == point_count · point_stride
/// (values may be any float).
Status validate(const tn_msgs::PointCloud& msg, std::string_view topic = topics::kLidarPoints);
/// Both layers: resolution > 0, finite origin, dims > 0 and <= kMaxMapCells cells, occupied and
/// known hold exactly ceil(cells / 64) words; frame "world".
Status validate(const tn_msgs::OccupancyMap& msg, std::string_view topic = topics::kMap);
/// At least one and at most kMaxMissionWaypoints waypoints, all finite; speed limit > 0 when set;
/// frame "world".
Status validate(const tn_msgs::Mission& msg, std::string_view topic = topics::kMission);
/// Finite thrust >= 0 and rates; a known mode.
Status validate(const tn_msgs::ControlCommand& msg, std::string_view topic = topics::kControl);
/// rate_factor finite and >= 0.
Status validate(const tn_msgs::SimClock& msg, std::string_view topic = topics::kClock);

/// A stream check for odometry on top of validate(): rejects a sample whose stamp is not newer
/// than the last accepted one (replays, reordering; an identical repeat of the last accepted
/// sample is let through, it carries nothing new) or whose position is farther from the
/// last accepted one than max_speed · dt + slack (a jump), or whose speed exceeds max_speed. After
/// `reanchor_after` rejections in a row it accepts the next valid sample as the new reference (the
/// source really restarted or was reset). Thread-safe (a DDS callback calls it).
///
///   OdometryGate gate;   // shared by the subscriber's validator
///   o.validator = [&gate](const tn_msgs::Odometry& m) { return gate.check(m); };
class OdometryGate {
 public:
  struct Options {
    double max_speed_mps = 30.0;  ///< [m/s]
    double slack_m = 0.5;         ///< [m] noise and latency allowance on top of max_speed · dt
    int reanchor_after = 50;      ///< rejections in a row before re-anchoring
  };
  OdometryGate() = default;
  explicit OdometryGate(const Options& o) : opt_(o) {}
  Status check(const tn_msgs::Odometry& msg, std::string_view topic = topics::kOdometry);
  /// Forgets the reference (a new simulation): the next valid sample is accepted.
  void reset();
  std::uint64_t jumps() const;      ///< Samples rejected for a position jump or speed.
  std::uint64_t stale() const;      ///< Samples rejected for a stamp that is not newer.
  std::uint64_t reanchors() const;  ///< Times the reference was replaced after a rejection streak.

 private:
  Options opt_;
  mutable std::mutex mu_;
  bool have_ = false;
  std::int64_t stamp_ = 0;
  double x_ = 0, y_ = 0, z_ = 0;
  int streak_ = 0;
  std::uint64_t jumps_ = 0, stale_ = 0, reanchors_ = 0;
};

}  // namespace tn::transport
