#pragma once
// tn::traj::Trajectory <-> tn_msgs::Trajectory (topic tn/trajectory), with validation.
// Coefficient layout: msg.pieces()[i].coeffs()[axis * 8 + k] == piece.coeffs(axis, k).

#include <cstdint>
#include <string>
#include <string_view>

#include "tn/core/clock.hpp"
#include "tn/core/status.hpp"
#include "tn/trajectory/trajectory.hpp"
#include "tn/transport/msgs.hpp"
#include "tn/transport/topics.hpp"

namespace tn::transport {

inline constexpr std::size_t kMaxTrajectoryPieces = 4096;  ///< More is rejected as malformed.

/// The message fields that tn::traj::Trajectory does not hold.
struct TrajectoryMeta {
  TimeNs stamp_ns = 0;               ///< Publication time [ns].
  std::uint64_t plan_id = 0;         ///< Plan counter of the planner.
  TimeNs start_time_ns = 0;          ///< tn clock time of t = 0 of the first piece [ns].
  double body_radius_m = 0.25;       ///< r [m], (0, 5].
  double body_half_height_m = 0.08;  ///< h [m], (0, r].
  double v_max_mps = 6.0;            ///< [m/s] > 0.
  double a_max_mps2 = 20.0;          ///< [m/s²] > 0.
  double j_max_mps3 = 100.0;         ///< [m/s³] > 0.
};

/// Checks a trajectory message: frame "world", finite positive body and limits, 1..4096 pieces,
/// each with a finite duration > 0, a known kind and 24 finite coefficients. The error names
/// `topic` and the field: "tn/trajectory: pieces[2].duration_s = -1 (must be finite and > 0 s)".
Status validate_trajectory(const tn_msgs::Trajectory& msg, std::string_view topic = topics::kTrajectory);

/// Builds and validates the message.
Expected<tn_msgs::Trajectory> to_msg(const traj::Trajectory& trajectory, const TrajectoryMeta& meta);
/// Validates and converts; `meta` (optional) receives the other fields.
Expected<traj::Trajectory> from_msg(const tn_msgs::Trajectory& msg, TrajectoryMeta* meta = nullptr,
                                    std::string_view topic = topics::kTrajectory);

/// A canonical text dump, one `field value` line per field, doubles with 17 significant digits
/// (round-trips exactly): for logs, tests and comparing what was sent with what arrived.
std::string canonical_dump(const tn_msgs::Trajectory& msg);

}  // namespace tn::transport
