#include "tn/map/point_index.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tn::map {

PointIndex::PointIndex(PointCloud points, double bucket_m)
    : points_(std::move(points)), bucket_(bucket_m), inv_bucket_(1.0 / bucket_m) {
  if (points_.empty()) return;
  if (!(bucket_ > 0) || !std::isfinite(bucket_)) bucket_ = 0.25;
  // Non-finite points (a caller bug) are kept so that indices stay valid, but never match a query.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const auto& p : points_) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (!(lo.array() <= hi.array()).all()) lo = hi = Eigen::Vector3d::Zero();
  origin_ = lo;
  // Memory guard: widely spread points would need too many buckets; coarsen the buckets instead.
  const double max_buckets = std::max(8.0 * static_cast<double>(points_.size()), 2097152.0);
  while (true) {
    inv_bucket_ = 1.0 / bucket_;
    double nbd = 1;
    for (int a = 0; a < 3; ++a) nbd *= std::floor((hi[a] - lo[a]) * inv_bucket_) + 1;
    if (nbd <= max_buckets) break;
    bucket_ *= 2;
  }
  for (int a = 0; a < 3; ++a) dims_[a] = static_cast<int>(std::floor((hi[a] - lo[a]) * inv_bucket_)) + 1;
  const std::size_t nb = static_cast<std::size_t>(dims_.x()) * dims_.y() * dims_.z();
  start_.assign(nb + 1, 0);
  std::vector<std::uint32_t> bucket_of(points_.size());
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const Eigen::Vector3i c = cell_of(points_[i]);
    const std::size_t b = (static_cast<std::size_t>(c.z()) * dims_.y() + c.y()) * dims_.x() + c.x();
    bucket_of[i] = static_cast<std::uint32_t>(b);
    ++start_[b + 1];
  }
  for (std::size_t b = 0; b < nb; ++b) start_[b + 1] += start_[b];
  order_.resize(points_.size());
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < points_.size(); ++i) order_[fill[bucket_of[i]]++] = static_cast<std::uint32_t>(i);
}

Eigen::Vector3i PointIndex::cell_of(const Eigen::Vector3d& p) const {
  Eigen::Vector3i c;
  for (int a = 0; a < 3; ++a) {
    const double f = std::floor((p[a] - origin_[a]) * inv_bucket_);
    c[a] = f >= 0 ? (f < dims_[a] ? static_cast<int>(f) : dims_[a] - 1) : 0;  // NaN → 0
  }
  return c;
}

template <typename F>
void PointIndex::for_each_in_box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, F&& f) const {
  if (points_.empty()) return;
  const Eigen::Vector3d slack = Eigen::Vector3d::Constant(kBucketSlack);
  const Eigen::Vector3d wlo = lo - slack, whi = hi + slack;
  for (int a = 0; a < 3; ++a) {
    if (whi[a] < origin_[a] || wlo[a] > origin_[a] + dims_[a] * bucket_) return;
  }
  const Eigen::Vector3i c0 = cell_of(wlo), c1 = cell_of(whi);
  const bool direct = order_.empty();
  for (int z = c0.z(); z <= c1.z(); ++z)
    for (int y = c0.y(); y <= c1.y(); ++y) {
      const std::size_t row = (static_cast<std::size_t>(z) * dims_.y() + y) * dims_.x();
      for (std::uint32_t k = start_[row + c0.x()]; k < start_[row + c1.x() + 1]; ++k) {
        if (!f(direct ? k : order_[k])) return;
      }
    }
}

void PointIndex::box_query(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                           std::vector<std::uint32_t>& out) const {
  out.clear();
  for_each_in_box(lo, hi, [&](std::uint32_t i) {
    const auto& p = points_[i];
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) out.push_back(i);
    return true;
  });
}

void PointIndex::radius_query(const Eigen::Vector3d& p, double radius, std::vector<std::uint32_t>& out) const {
  out.clear();
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(radius);
  const double r2 = radius * radius;
  for_each_in_box(p - r, p + r, [&](std::uint32_t i) {
    if ((points_[i] - p).squaredNorm() <= r2) out.push_back(i);
    return true;
  });
}

bool PointIndex::any_within(const Eigen::Vector3d& p, double radius) const {
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(radius);
  const double r2 = radius * radius;
  bool found = false;
  for_each_in_box(p - r, p + r, [&](std::uint32_t i) {
    found = (points_[i] - p).squaredNorm() <= r2;
    return !found;
  });
  return found;
}

bool PointIndex::nearest(const Eigen::Vector3d& p, double max_radius, std::uint32_t& index, double& dist) const {
  // Grow the search box shell by shell until the best candidate is provably nearest.
  double best2 = std::numeric_limits<double>::infinity();
  bool found = false;
  for (double r = std::min(bucket_, max_radius);; r = std::min(2 * r, max_radius)) {
    const Eigen::Vector3d e = Eigen::Vector3d::Constant(r);
    for_each_in_box(p - e, p + e, [&](std::uint32_t i) {
      const double d2 = (points_[i] - p).squaredNorm();
      if (d2 < best2) {
        best2 = d2;
        index = i;
        found = true;
      }
      return true;
    });
    if ((found && best2 <= r * r) || r >= max_radius) break;
  }
  if (!found || best2 > max_radius * max_radius) return false;
  dist = std::sqrt(best2);
  return true;
}

}  // namespace tn::map
