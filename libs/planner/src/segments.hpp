#pragma once
// Step 1 of the MR-search pipeline (paper Sec. IV-A): sample the obstacle-free global trajectory,
// find the runs that collide in the inflated low-resolution map, pad them into free space, merge.

#include <Eigen/Core>
#include <vector>

#include "tn/map/voxel_grid.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::planner::internal {

struct Segment {
  double t_begin = 0, t_end = 0;  ///< Times on the global trajectory [s].
  Eigen::Vector3d s = Eigen::Vector3d::Zero();  ///< Segment start [m].
  Eigen::Vector3d e = Eigen::Vector3d::Zero();  ///< Segment end [m].
  bool from_start = false;        ///< s is the global start (which lies in inflated-LRM space).
  bool to_goal = false;           ///< e is the global goal.
};

struct SegmentOptions {
  double step_m = 0.04;  ///< Sampling distance along the trajectory [m] (≤ half an HRM voxel).
  double pad_m = 0.5;    ///< Extra padding beyond the first free sample on each side [m].
};

/// Colliding segments of `global` in `lrm_inflated`, in time order, padded and merged.
std::vector<Segment> colliding_segments(const traj::Trajectory& global, const map::VoxelGrid& lrm_inflated,
                                        const SegmentOptions& opts);

/// True when the straight segment a→b stays in free cells of `grid` (sampled every `step_m`).
bool segment_free(const map::VoxelGrid& grid, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double step_m);

/// Greedy forward shortcut of a polyline: each leg runs from a kept vertex to the farthest next
/// vertex reachable by a straight leg free in `grid` and no longer than `max_leg_m`.
/// The first and last points are kept.
std::vector<Eigen::Vector3d> simplify_path(const std::vector<Eigen::Vector3d>& path, const map::VoxelGrid& grid,
                                           double step_m, double max_leg_m);

}  // namespace tn::planner::internal
