#pragma once
// An axis-aligned box in the ENU world frame [m]. The default box is empty (min > max) so that
// `extend` can grow it from nothing.

#include <Eigen/Core>
#include <limits>

namespace tn::map {

struct Aabb {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());   ///< [m]
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());  ///< [m]

  /// True when some min > max (no point is inside).
  bool empty() const { return (min.array() > max.array()).any(); }
  /// Finite corners and min <= max on every axis.
  bool valid() const { return min.allFinite() && max.allFinite() && (min.array() <= max.array()).all(); }
  /// Closed-box membership.
  bool contains(const Eigen::Vector3d& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
  Eigen::Vector3d size() const { return max - min; }
  Eigen::Vector3d center() const { return 0.5 * (min + max); }

  void extend(const Eigen::Vector3d& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  void extend(const Aabb& b) {
    min = min.cwiseMin(b.min);
    max = max.cwiseMax(b.max);
  }
  /// Grown by `margin` [m] on every side (shrunk if negative).
  Aabb expanded(double margin) const {
    return Aabb{min - Eigen::Vector3d::Constant(margin), max + Eigen::Vector3d::Constant(margin)};
  }
  /// True if the two closed boxes share a point.
  bool intersects(const Aabb& b) const {
    return (min.array() <= b.max.array()).all() && (b.min.array() <= max.array()).all();
  }
};

}  // namespace tn::map
