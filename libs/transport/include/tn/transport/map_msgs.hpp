#pragma once
// tn::map::OccupancySnapshot <-> tn_msgs::OccupancyMap (topic tn/map), and the small conversions the
// mapper and planner daemons share (odometry → planning state, LiDAR points → tn::map::PointCloud).
// Layout: the snapshot's bit arrays are the message's word sequences unchanged (x fastest, bit
// (l & 63) of word l >> 6); both layers are raw (inflation_cells = 0): unknown is a separate bit.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string_view>

#include "tn/core/clock.hpp"
#include "tn/core/status.hpp"
#include "tn/map/occupancy.hpp"
#include "tn/map/point_index.hpp"
#include "tn/trajectory/trajectory.hpp"
#include "tn/transport/msgs.hpp"
#include "tn/transport/topics.hpp"

namespace tn::transport {

/// Fills `out` from a snapshot (reusing its word buffers): header stamp = snapshot.stamp, frame
/// "world", map_seq, window_center [m]. Fails on an invalid snapshot.
Status to_msg(const map::OccupancySnapshot& snapshot, std::uint64_t map_seq, const Eigen::Vector3d& window_center,
              tn_msgs::OccupancyMap& out);
/// Validates (tn::transport::validate, then that the HRM origin lies on its lattice, that both layers
/// share the origin, are raw, and that the LRM dims match ceil(dims·h / r)) and converts. Errors
/// name `topic` and the field.
Expected<map::OccupancySnapshot> from_msg(const tn_msgs::OccupancyMap& msg, std::string_view topic = topics::kMap);
/// The same into `out`, reusing its buffers (no allocation once they have grown; for a map thread
/// that keeps one snapshot). On error `out` holds a partial conversion.
Status from_msg(const tn_msgs::OccupancyMap& msg, map::OccupancySnapshot& out, std::string_view topic = topics::kMap);

/// Body pose of an odometry message (position ENU [m], body → world attitude, normalised).
void to_pose(const tn_msgs::Odometry& msg, Eigen::Vector3d& p, Eigen::Quaterniond& q);
/// A Heartbeat of `node` (frame_id empty).
void fill_node_heartbeat(TimeNs stamp, std::string_view node, tn_msgs::NodeState state, std::uint64_t seq,
                         std::string_view detail, tn_msgs::Heartbeat& msg);

/// p and v from odometry (a and j zero: odometry does not estimate them).
traj::State to_state(const tn_msgs::Odometry& msg);

/// The x, y, z of every point (stride from the message) into `out` (cleared first); NaN/inf points
/// are kept (the map counts them as ignored). Fails (out empty) on inconsistent sizes.
Status to_points(const tn_msgs::PointCloud& msg, map::PointCloud& out, std::string_view topic = topics::kLidarPoints);

}  // namespace tn::transport
