#include "tn/map/dual_map.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <limits>

#include "tn/core/clock.hpp"

namespace tn::map {

Status DualMapOptions::load(const ConfigNode& node) { return fields::load(*this, node); }

Status DualMapOptions::validate() const { return fields::check(*this, "DualMapOptions"); }

namespace {
Status check_grid(const char* name, const Aabb& b, double res, std::size_t max_cells) {
  if (!(res > 0) || !std::isfinite(res))
    return InvalidArgument("dual map: ", name, " resolution ", res, " m must be > 0");
  double cells = 1;
  for (int a = 0; a < 3; ++a) cells *= std::max(1.0, std::ceil((b.max[a] - b.min[a]) / res - 1e-9));
  if (cells > static_cast<double>(max_cells))
    return InvalidArgument("dual map: ", name, " would have ", cells, " cells at ", res, " m (limit ", max_cells,
                           "); shrink the bounds or coarsen the resolution");
  return Status::Ok();
}
}  // namespace

namespace {

// Sets the cell of p in `g` (p inside the grid box or on its max faces); no saturation needed.
inline void mark(VoxelGrid& g, const Eigen::Vector3d& p, double inv_res) {
  const Eigen::Vector3d q = (p - g.origin()) * inv_res;
  const Index3& n = g.size();
  const int x = static_cast<int>(q.x()), y = static_cast<int>(q.y()), z = static_cast<int>(q.z());
  if (x >= n.x() || y >= n.y() || z >= n.z()) return;  // exactly on a max face: outside, occupied anyway
  const std::size_t l = (static_cast<std::size_t>(z) * n.y() + y) * n.x() + x;
  g.words()[l >> 6] |= std::uint64_t{1} << (l & 63);
}

Status check_inputs(const Aabb& bounds, const VehicleConfig& vehicle, const DualMapOptions& options, double& lrm_res,
                    double& hrm_res) {
  if (!bounds.valid() || !((bounds.max - bounds.min).array() > 0).all())
    return InvalidArgument("dual map: bounds min (", bounds.min.transpose(), ") max (", bounds.max.transpose(),
                           ") must be finite with min < max on every axis");
  if (options.inflation_cells < 0 || options.inflation_cells > 10)
    return InvalidArgument("dual map: inflation_cells = ", options.inflation_cells, " is outside [0, 10]");
  if (!(options.point_bucket_m > 0)) return InvalidArgument("dual map: point_bucket must be > 0 m");
  lrm_res = options.lrm_resolution_m > 0 ? options.lrm_resolution_m : vehicle.radius_m;
  hrm_res = options.hrm_resolution_m > 0 ? options.hrm_resolution_m : vehicle.half_height_m;
  TN_RETURN_IF_ERROR(check_grid("LRM", bounds, lrm_res, options.max_cells));
  TN_RETURN_IF_ERROR(check_grid("HRM", bounds, hrm_res, options.max_cells));
  return Status::Ok();
}

// Marks both raw grids and writes the kept points to `out` (which may alias `in`: compaction).
void voxelize(const PointCloud& in, PointCloud& out, DualMap& m) {
  const double ih = 1.0 / m.hrm_raw.resolution(), il = 1.0 / m.lrm_raw.resolution();
  std::size_t w = 0;
  const bool same = &in == &out;
  for (const auto& p : in) {
    if (!p.allFinite() || !m.bounds.contains(p)) continue;
    mark(m.hrm_raw, p, ih);
    mark(m.lrm_raw, p, il);
    if (same) {
      out[w++] = p;
    } else {
      out.push_back(p);
    }
  }
  if (same) out.resize(w);
}

Expected<DualMap> build(const PointCloud* src, PointCloud* owned, const Aabb& bounds, const VehicleConfig& vehicle,
                        const DualMapOptions& options) {
  const Stopwatch sw;
  double lrm_res = 0, hrm_res = 0;
  TN_RETURN_IF_ERROR(check_inputs(bounds, vehicle, options, lrm_res, hrm_res));
  DualMap m;
  m.bounds = bounds;
  m.hrm_raw = VoxelGrid(bounds.min, bounds.max, hrm_res);
  m.lrm_raw = VoxelGrid(bounds.min, bounds.max, lrm_res);
  PointCloud inside;
  if (owned) {
    voxelize(*owned, *owned, m);
    inside = std::move(*owned);
  } else {
    inside.reserve(src->size());
    voxelize(*src, inside, m);
  }
  m.hrm = m.hrm_raw.inflated(options.inflation_cells);
  m.lrm = m.lrm_raw.inflated(options.inflation_cells);
  m.points = PointIndex(std::move(inside), options.point_bucket_m);
  m.build_time_s = sw.elapsed_s();
  return m;
}

}  // namespace

Expected<DualMap> build_dual_map(const PointCloud& cloud, const Aabb& bounds, const VehicleConfig& vehicle,
                                 const DualMapOptions& options) {
  return build(&cloud, nullptr, bounds, vehicle, options);
}

Expected<DualMap> build_dual_map(PointCloud&& cloud, const Aabb& bounds, const VehicleConfig& vehicle,
                                 const DualMapOptions& options) {
  return build(nullptr, &cloud, bounds, vehicle, options);
}

std::optional<Index3> nearest_occupied(const VoxelGrid& grid, const Index3& from, int max_radius_cells) {
  constexpr int kLimit = 1 << 28;
  if (max_radius_cells < 0 || grid.empty() || max_radius_cells > kLimit) return std::nullopt;
  if ((from.array().abs() > kLimit).any()) return std::nullopt;
  const Index3& size = grid.size();
  const long long r2max = static_cast<long long>(max_radius_cells) * max_radius_cells;
  long long best = std::numeric_limits<long long>::max();
  Index3 best_i = Index3::Zero();

  auto check = [&](int x, int y, int z, long long dyz2) {
    const long long dx = x - from.x();
    const long long d2 = dx * dx + dyz2;
    if (d2 >= best || d2 > r2max) return;
    const Index3 i(x, y, z);
    if (grid.test(grid.linear(i))) {
      best = d2;
      best_i = i;
    }
  };

  for (int d = 0; d <= max_radius_cells; ++d) {
    if (best <= static_cast<long long>(d) * d) break;  // every cell of shell d is at least d away
    // The cube of Chebyshev radius d, clipped to the grid; only its surface (the shell) is new.
    const int z0 = std::max(from.z() - d, 0), z1 = std::min(from.z() + d, size.z() - 1);
    const int y0 = std::max(from.y() - d, 0), y1 = std::min(from.y() + d, size.y() - 1);
    const int x0 = std::max(from.x() - d, 0), x1 = std::min(from.x() + d, size.x() - 1);
    if (z0 > z1 || y0 > y1 || x0 > x1) {
      // The cube misses the grid; it may reach it later if `from` is outside.
      continue;
    }
    for (int z = z0; z <= z1; ++z) {
      const long long dz = z - from.z();
      const bool z_face = dz == -d || dz == d;
      for (int y = y0; y <= y1; ++y) {
        const long long dy = y - from.y();
        const long long dyz2 = dy * dy + dz * dz;
        if (dyz2 >= best || dyz2 > r2max) continue;
        if (z_face || dy == -d || dy == d) {
          for (int x = x0; x <= x1; ++x) check(x, y, z, dyz2);
        } else {
          const int xa = from.x() - d, xb = from.x() + d;
          if (xa >= 0 && xa < size.x()) check(xa, y, z, dyz2);
          if (d > 0 && xb >= 0 && xb < size.x()) check(xb, y, z, dyz2);
        }
      }
    }
  }
  if (best == std::numeric_limits<long long>::max()) return std::nullopt;
  return best_i;
}

std::optional<Index3> first_occupied_on_ray(const VoxelGrid& grid, Eigen::Vector3d from, Eigen::Vector3d dir,
                                            double max_dist) {
  if (grid.empty() || !from.allFinite() || !dir.allFinite() || !(max_dist >= 0)) return std::nullopt;
  const double len = dir.norm();
  if (!(len > 0) || !std::isfinite(len)) return std::nullopt;
  dir /= len;
  if (!std::isfinite(max_dist)) max_dist = std::numeric_limits<double>::max();

  // Clip [0, max_dist] to the grid box (slab method).
  const Eigen::Vector3d lo = grid.origin(), hi = grid.max_corner();
  double t0 = 0.0, t1 = max_dist;
  for (int a = 0; a < 3; ++a) {
    if (dir[a] == 0.0) {
      if (from[a] < lo[a] || from[a] >= hi[a]) return std::nullopt;
      continue;
    }
    double ta = (lo[a] - from[a]) / dir[a], tb = (hi[a] - from[a]) / dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1) return std::nullopt;

  const double res = grid.resolution();
  const Index3& size = grid.size();
  Index3 idx = grid.to_index(from + t0 * dir);
  for (int a = 0; a < 3; ++a) idx[a] = std::clamp(idx[a], 0, size[a] - 1);

  int step[3];
  double t_max[3], t_delta[3];
  for (int a = 0; a < 3; ++a) {
    if (dir[a] > 0) {
      step[a] = 1;
      t_max[a] = (lo[a] + (idx[a] + 1) * res - from[a]) / dir[a];
      t_delta[a] = res / dir[a];
    } else if (dir[a] < 0) {
      step[a] = -1;
      t_max[a] = (lo[a] + idx[a] * res - from[a]) / dir[a];
      t_delta[a] = -res / dir[a];
    } else {
      step[a] = 0;
      t_max[a] = std::numeric_limits<double>::infinity();
      t_delta[a] = std::numeric_limits<double>::infinity();
    }
  }
  while (true) {
    if (grid.test(grid.linear(idx))) return idx;
    int a = 0;
    if (t_max[1] < t_max[a]) a = 1;
    if (t_max[2] < t_max[a]) a = 2;
    if (t_max[a] > t1) return std::nullopt;  // the next cell starts beyond max_dist or the grid
    idx[a] += step[a];
    if (idx[a] < 0 || idx[a] >= size[a]) return std::nullopt;
    t_max[a] += t_delta[a];
  }
}

}  // namespace tn::map
