#pragma once
// The planner's DualMap, kept up to date from a stream of occupancy snapshots (tn/map) at the cost
// of what changed between them rather than of the whole window.
//
// Each update gives exactly the map dual_map_from_snapshot() builds from the snapshot alone (which
// is itself a fresh builder's first update): the same four grids bit for bit and the same obstacle
// points (the same doubles: occupied cells at their surface points, frontier cells at their centres,
// per axis (g + 0.5)·h + q·h/254 for world cell g and surface offset q, so independent of where the
// window was when a point was computed).
// What is incremental is the point index, the expensive part: its points are kept sorted by
// bucket, and an update merges the old array with the points that changed (cells that turned
// occupied, free or unknown, the frontier that moved, surface points that moved, and on a slide the
// cells that left or entered the window), instead of regenerating and re-bucketing every point. The
// grids (raw = occupied or unknown, inflated) and the frontier are recomputed word-parallel from
// the snapshot bits each time (a few hundred microseconds). Keeping per-update work proportional
// to the change follows the incremental updates of ROG-Map (Ren et al. 2023) and UFOMap (Duberg &
// Jensfelt 2020); the data layout here is our own.
//
// Point index layout: buckets are blocks of k × k × k HRM cells (k = round(point_bucket / h), ≥ 1)
// on the world lattice, and a point is filed under the block of its cell (a surface point lies in
// its cell's closed box; PointIndex's queries allow for points on a face). Within the index the
// points are in bucket order, and within a bucket in cell order (z, y, x): a deterministic order
// that does not depend on how the map was reached.

#include <cstdint>
#include <vector>

#include "tn/core/status.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/map/occupancy.hpp"

namespace tn::map {

namespace detail {
/// Bit masks of the cells on a window's faces x = 0, x = nx − 1, y = 0, y = ny − 1 for each 64-bit
/// word of a window-sized bit array (x fastest), as periodic tables (built once per window size).
struct FaceTables {
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();
  std::size_t px = 0, py = 0;      ///< Periods [words] of the x- and y-face patterns.
  std::vector<std::uint64_t> tab;  ///< x0, x1 (px words each), then y0, y1 (py words each).
  void build(const Eigen::Vector3i& dims);
};
}  // namespace detail

class PlanningMapBuilder {
 public:
  /// What the last update did.
  struct UpdateStats {
    bool full = false;         ///< A full build (first snapshot, or the window's dims or resolutions changed).
    bool slid = false;         ///< The window moved since the previous snapshot.
    std::size_t points = 0;    ///< Obstacle points in the map.
    std::size_t removed = 0;   ///< Points dropped (cells no longer occupied or frontier, or left the window).
    std::size_t inserted = 0;  ///< Points added (includes the new position of a moved point).
    double seconds = 0.0;      ///< Wall time of the update [s] (steady clock); also the map's build_time_s.
  };

  /// Fails on options dual_map_from_snapshot would refuse (inflation_cells outside [0, 10], a
  /// point_bucket ≤ 0).
  static Expected<PlanningMapBuilder> create(const OccupancyPlanningOptions& options = {});

  /// Brings the map up to date with `snapshot` (validated first; on error the map is unchanged).
  /// Incremental when the snapshot has the previous one's dims and resolutions (the window may have
  /// slid); otherwise a full build. Allocates only when the map grows past its earlier sizes.
  Status update(const OccupancySnapshot& snapshot);

  /// The planning map of the last snapshot (empty before the first). Copy it to hand it on.
  const DualMap& map() const { return map_; }
  const UpdateStats& last_update() const { return stats_; }
  const OccupancyPlanningOptions& options() const { return opt_; }
  /// Forgets the map: the next update is a full build.
  void reset() { have_ = false; }
  /// Moves the map out (and resets).
  DualMap release();

 private:
  PlanningMapBuilder() = default;
  Status check(const OccupancySnapshot& s) const;
  void set_frame(const OccupancySnapshot& s);
  void grids(const OccupancySnapshot& s);
  void frontier(const OccupancySnapshot& s);
  std::int64_t key_new(int x, int y, int z) const { return kx_[x] + ky_[y] + kz_[z]; }
  std::int64_t key_old(int x, int y, int z) const { return okx_[x] + oky_[y] + okz_[z]; }
  static constexpr std::size_t kNoRank = ~std::size_t{0};
  /// The point of cell (x, y, z): its surface point if occupied (`occ_rank`: its index among the
  /// occupied cells) and surface points are in use, else its centre.
  Eigen::Vector3d point(const OccupancySnapshot& s, int x, int y, int z, std::size_t occ_rank) const;
  void changes(const OccupancySnapshot& s, bool incremental);
  bool merge();
  void finish_index();

  OccupancyPlanningOptions opt_;
  DualMap map_;
  UpdateStats stats_;
  bool have_ = false;
  // Frame of the current map: window geometry, block size k, key layout.
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero(), lrm_dims_ = Eigen::Vector3i::Zero();
  Eigen::Vector3i origin_cell_ = Eigen::Vector3i::Zero(), block0_ = Eigen::Vector3i::Zero();
  Eigen::Vector3i prev_origin_ = Eigen::Vector3i::Zero();
  double h_ = 0.0, r_ = 0.0;
  int k_ = 1;
  bool use_surface_ = false, grids_ok_ = false;
  std::int64_t frame_shift_ = 0;  // key in the previous frame − key in this one (same layout)
  std::vector<std::uint64_t> inflate_a_, inflate_scratch_;  // zero-padded ping-pong buffers
  detail::FaceTables face_hrm_, face_lrm_;
  Eigen::Vector3i blocks_ = Eigen::Vector3i::Zero();  // bucket grid (covers the window at any alignment)
  int ib_bits_ = 0, bx_bits_ = 0, by_bits_ = 0;
  // Point key of window cell (x, y, z) = kx_[x] + ky_[y] + kz_[z]: bucket fields (z, y, x) above
  // the cell's index within its block, so that key order is bucket order, then cell order.
  std::vector<std::int64_t> kx_, ky_, kz_, okx_, oky_, okz_;  // o*: the previous frame's
  // The previous snapshot's bits (occupied, frontier) and surface, and (after a slide) its
  // occupied-rank table.
  std::vector<std::uint64_t> occ_, front_;
  std::vector<std::int8_t> surf_;
  std::vector<std::uint32_t> occ_rank_;
  // The current snapshot's frontier, the previous bits moved into the current frame, scratch.
  std::vector<std::uint64_t> new_front_, free_, old_occ_, old_pts_, tmp_;
  // Points, sorted by key (the index's own array holds the points in the same order).
  std::vector<std::int64_t> keys_, next_keys_;
  PointCloud next_points_;
  struct Insert {
    std::int64_t key;
    Eigen::Vector3d p;
  };
  std::vector<std::int64_t> removals_, rem_tmp_;
  std::vector<Insert> inserts_, ins_tmp_;
  std::vector<std::uint32_t> radix_count_;
};

}  // namespace tn::map
