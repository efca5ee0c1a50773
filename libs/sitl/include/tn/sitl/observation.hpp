#pragma once
// What `tn fly` saw of a flight on the bus, as plain data: ground truth, plans, planner status,
// heartbeats, maps and what the plans crossed. Filled by tn::sitl::BusObserver (one DDS thread at a
// time, under its lock); the update functions take converted messages, so they run without DDS.
#include <Eigen/Geometry>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tn/core/clock.hpp"
#include "tn/map/aabb.hpp"
#include "tn/map/occupancy.hpp"
#include "tn/map/world.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::sitl {

/// A published plan.
struct Plan {
  std::uint64_t id = 0;
  TimeNs recv_ns = 0;   ///< Sim time it was received.
  TimeNs start_ns = 0;  ///< Sim time its t = 0 is flown.
  traj::Trajectory traj;
};

/// One ground-truth sample.
struct TruthSample {
  TimeNs t = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< [m] world ENU.
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  ///< [m/s].
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
};

/// One tn/planner/status: an attempt's outcome and stage times [s].
struct StatusRow {
  std::uint64_t plan_id = 0;
  int state = 0;  ///< tn_msgs::PLANNER_STATE_*.
  double lqmt = 0, search = 0, corridor = 0, se3 = 0, r3 = 0, verify = 0, refine = 0, total = 0;
  int se3_segments = 0, segments = 0;
  TimeNs stamp = 0;
  std::string reason, recovery;  ///< recovery: non-empty while the planner recovers.
};

/// Cells any map has seen so far (known: free or occupied) over a fixed box, on the maps' lattice:
/// a restarted mapper starts empty, but space seen before stays seen.
class SeenGrid {
 public:
  bool empty() const { return cells_.empty(); }
  double resolution() const { return res_; }
  /// Covers `bounds` with cells of `resolution_m`, aligned to the lattice (origin a multiple of it).
  void init(const map::Aabb& bounds, double resolution_m);
  /// Marks the known cells of `snap` (same resolution) where its window overlaps the grid.
  void mark(const map::OccupancySnapshot& snap);
  /// Whether p lies in the grid's box; `seen` then says whether a map saw its cell.
  bool contains(const Eigen::Vector3d& p, bool& seen) const;

 private:
  std::size_t index(const Eigen::Vector3i& c) const {
    return (static_cast<std::size_t>(c.z()) * dims_.y() + c.y()) * dims_.x() + c.x();
  }
  std::vector<std::uint8_t> cells_;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double res_ = 0;
};

/// The gap whose centre is nearest the world's start (the first wall a maze flight meets), if any.
std::optional<map::Gap> first_wall(const std::optional<map::WorldInfo>& world);

/// Everything observed. Times are sim time [ns].
struct Observation {
  TimeNs now = 0;        ///< Newest tn/clock stamp.
  bool running = false;  ///< The sim clock has started (the tracker's first command).
  std::vector<TruthSample> truth;
  std::vector<Plan> plans;  ///< In arrival order.
  std::vector<StatusRow> status;
  std::map<std::string, std::string> hb_detail;  ///< Each daemon's last detail before "stopping".
  std::map<std::string, int> hb_state;
  std::map<std::string, std::uint64_t> hb_count;
  bool goal_reached = false;
  TimeNs goal_ns = 0;
  /// First scan with returns on the first wall (maze worlds) and its count of such points.
  std::optional<TimeNs> first_wall_scan_ns;
  std::size_t first_wall_points = 0;
  std::deque<std::shared_ptr<const map::OccupancySnapshot>> maps;  ///< Newest last, at most 5.
  SeenGrid seen;                                                   ///< Empty without world bounds.
  std::uint64_t maps_received = 0, plan_samples = 0, plan_samples_unseen = 0, plan_samples_occupied = 0,
                plan_samples_outside = 0, plans_unseen = 0;
  TimeNs last_map_ns = 0, map_gap_max_ns = 0;  ///< Longest sim time without a map on tn/map.

  void on_clock(TimeNs stamp_ns, double rate_factor);
  /// Ground truth is kept once the sim clock runs.
  bool on_truth(const TruthSample& s);  ///< Whether it was kept.
  /// Counts the plan's samples (every 0.05 s) against the maps, then keeps it.
  void on_plan(std::uint64_t id, TimeNs start_ns, traj::Trajectory traj);
  /// `bounds` (world box, may be invalid): the extent of the seen grid.
  void on_map(std::shared_ptr<const map::OccupancySnapshot> snap, const map::Aabb& bounds);
  void on_status(StatusRow row, bool goal_reached_now);
  void on_heartbeat(const std::string& node, int state, bool stopping, const std::string& detail);

 private:
  /// One plan sample against the maps; returns whether it lies in space no map has seen.
  bool count_plan_sample(const Eigen::Vector3d& q);
};

}  // namespace tn::sitl
