#pragma once
// A spatial index over obstacle points (a uniform bucket grid): box and radius queries and
// nearest-point look-ups, for corridor generation and trajectory verification.
// Build once per map (O(n)); queries allocate nothing when given a reused output vector.
// Queries widen their bucket range by kBucketSlack, so a point may be filed in the bucket on either
// side of a face it lies on (within that distance); PlanningMapBuilder files points by their cell.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace tn::map {

using PointCloud = std::vector<Eigen::Vector3d>;  ///< Obstacle points, ENU world frame [m].

class PlanningMapBuilder;

class PointIndex {
 public:
  /// Queries look this far [m] beyond their box for buckets (see the file comment).
  static constexpr double kBucketSlack = 1e-6;

  PointIndex() = default;
  /// `bucket_m` is the bucket edge [m]; about the typical query radius works well.
  PointIndex(PointCloud points, double bucket_m = 0.25);
  /// Bucket edge [m] (the constructor may have coarsened it), origin of bucket (0, 0, 0) and the
  /// buckets per axis.
  double bucket_size() const { return bucket_; }
  const Eigen::Vector3d& bucket_origin() const { return origin_; }
  const Eigen::Vector3i& bucket_dims() const { return dims_; }

  const PointCloud& points() const { return points_; }
  bool empty() const { return points_.empty(); }

  /// Appends to `out` the indices of points inside the axis-aligned box [lo, hi] (clears `out` first).
  void box_query(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, std::vector<std::uint32_t>& out) const;
  /// Indices of points within `radius` of `p` (clears `out` first).
  void radius_query(const Eigen::Vector3d& p, double radius, std::vector<std::uint32_t>& out) const;
  /// Nearest point within `max_radius`; returns false if none. `dist` is the Euclidean distance.
  bool nearest(const Eigen::Vector3d& p, double max_radius, std::uint32_t& index, double& dist) const;
  /// True if any point lies within `radius` of `p` (early exit).
  bool any_within(const Eigen::Vector3d& p, double radius) const;

 private:
  Eigen::Vector3i cell_of(const Eigen::Vector3d& p) const;
  template <typename F>
  void for_each_in_box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, F&& f) const;

  friend class PlanningMapBuilder;  // keeps its points in bucket order (order_ empty) and updates them

  PointCloud points_;
  double bucket_ = 0.25, inv_bucket_ = 4.0;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  std::vector<std::uint32_t> start_;  // CSR: bucket b holds order_[start_[b] .. start_[b+1])
  std::vector<std::uint32_t> order_;  // empty: the points themselves are in bucket order
};

}  // namespace tn::map
