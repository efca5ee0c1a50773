#pragma once
// A spatial index over obstacle points (a uniform bucket grid): box and radius queries and
// nearest-point look-ups, for corridor generation and trajectory verification.
// Build once per map (O(n)); queries allocate nothing when given a reused output vector.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace tn::map {

using PointCloud = std::vector<Eigen::Vector3d>;  ///< Obstacle points, ENU world frame [m].

class PointIndex {
 public:
  PointIndex() = default;
  /// `bucket_m` is the bucket edge [m]; about the typical query radius works well.
  PointIndex(PointCloud points, double bucket_m = 0.25);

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

  PointCloud points_;
  double bucket_ = 0.25, inv_bucket_ = 4.0;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  std::vector<std::uint32_t> start_;  // CSR: bucket b holds order_[start_[b] .. start_[b+1])
  std::vector<std::uint32_t> order_;
};

}  // namespace tn::map
