#pragma once
// The dual-resolution map of MR-search (Ren, Liang et al., ICRA 2023, Sec. IV-B):
//  * LRM, low-resolution map: voxel size r (the body's largest half-axis); inflated by one cell it
//    is a configuration space for a sphere of radius r, so a free LRM path is collision-free at any
//    attitude (R3 planning, LRS).
//  * HRM, high-resolution map: voxel size h (the smallest half-axis); inflated by one cell a free
//    path there requires a suitable attitude (SE(3) planning, HRS). The raw (uninflated) HRM is
//    what line seeds and RILS corridors are built on.
// Plus a PointIndex over the obstacle points, for corridors and the verifier.

#include <Eigen/Core>
#include <optional>

#include "tn/core/config.hpp"
#include "tn/core/fields.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/aabb.hpp"
#include "tn/map/point_index.hpp"
#include "tn/map/voxel_grid.hpp"

namespace tn::map {

struct DualMapOptions {
  double lrm_resolution_m = 0.0;          ///< LRM voxel edge [m], [0, 5]; 0 → the body radius r.
  double hrm_resolution_m = 0.0;          ///< HRM voxel edge [m], [0, 5]; 0 → the body half-height h.
  int inflation_cells = 1;                ///< Chebyshev inflation of both maps [cells], [0, 10].
  double point_bucket_m = 0.25;           ///< Bucket edge of the PointIndex [m], [0.01, 10].
  std::size_t max_cells = 1'000'000'000;  ///< Refuse grids larger than this (memory guard), per map.

  /// The one list of keys, bounds and units (tn/core/fields.hpp); max_cells is not a key.
  template <typename Fields>
  void fields(Fields& f) {
    f("lrm_resolution", lrm_resolution_m, Range::Closed(0, 5), "m", "LRM voxel edge; 0: the body radius r");
    f("hrm_resolution", hrm_resolution_m, Range::Closed(0, 5), "m", "HRM voxel edge; 0: the body half-height h");
    f("inflation_cells", inflation_cells, Range::Closed(0, 10), "cells", "Chebyshev inflation of both maps");
    f("point_bucket", point_bucket_m, Range::Closed(0.01, 10), "m", "bucket edge of the obstacle point index");
  }
  /// Reads the keys of `fields` present in `node`.
  Status load(const ConfigNode& node);
  /// Checks every bound of `fields`.
  Status validate() const;
};

struct DualMap {
  Aabb bounds;        ///< The mapped box [m]; both grids start at bounds.min.
  VoxelGrid hrm_raw;  ///< HRM, cells containing an obstacle point.
  VoxelGrid hrm;      ///< hrm_raw.inflated(inflation_cells).
  VoxelGrid lrm_raw;  ///< LRM, cells containing an obstacle point.
  VoxelGrid lrm;      ///< lrm_raw.inflated(inflation_cells).
  PointIndex points;  ///< The obstacle points inside `bounds` (closed box), all of them.
  /// Built from an occupancy snapshot with frontier points: the points at HRM cell centres
  /// (world (g + 0.5)·h on every axis) are (but for rare surface points at a centre) the frontier's.
  bool frontier_at_centres = false;
  double build_time_s = 0.0;  ///< Wall time of build_dual_map [s] (steady clock).
};

/// Builds both maps from obstacle points (non-finite points are ignored). Fails on a non-finite or
/// empty `bounds`, a non-positive resolution, or grids exceeding `max_cells`.
Expected<DualMap> build_dual_map(const PointCloud& cloud, const Aabb& bounds, const VehicleConfig& vehicle,
                                 const DualMapOptions& options = {});
/// Same, consuming `cloud` (no copy of the points: they are filtered in place and moved into
/// `points`). On error `cloud` is left unchanged.
Expected<DualMap> build_dual_map(PointCloud&& cloud, const Aabb& bounds, const VehicleConfig& vehicle,
                                 const DualMapOptions& options = {});

/// The occupied cell whose centre is nearest (Euclidean, in cells) to `from`'s centre, among
/// in-bounds occupied cells within `max_radius_cells` (Euclidean) of it. Cells outside the grid do
/// not count (they are not obstacles, only unknown). Exact: shells of growing Chebyshev radius d are
/// scanned, stopping once the best squared distance ≤ d² (every cell of shell d is ≥ d away). Ties
/// go to the first cell in scan order (deterministic). `from` may lie outside the grid.
std::optional<Index3> nearest_occupied(const VoxelGrid& grid, const Index3& from, int max_radius_cells);

/// The first in-bounds occupied cell met by the ray from + t·dir, 0 ≤ t ≤ max_dist [m] (dir need
/// not be unit; it is normalised), by Amanatides–Woo traversal ("A fast voxel traversal algorithm
/// for ray tracing", 1987). The cell containing `from` is tested first. The ray is clipped to the
/// grid box first (a start outside the grid is fine); leaving the grid ends the search (outside
/// cells do not count). Returns nullopt for a zero or non-finite direction.
std::optional<Index3> first_occupied_on_ray(const VoxelGrid& grid, Eigen::Vector3d from, Eigen::Vector3d dir,
                                            double max_dist);

}  // namespace tn::map
