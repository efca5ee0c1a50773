#pragma once
// main's dual_map_from_snapshot (libs/map/src/occupancy.cpp at 3674dd2, identical since 7318688),
// copied verbatim as the from-scratch baseline of bench_occupancy's ingestion benchmark: every map
// built from nothing (grids, frontier, all points re-generated and re-bucketed by PointIndex).
#include <Eigen/Core>
#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include "tn/core/clock.hpp"
#include "tn/map/occupancy.hpp"

namespace tn::legacy {

using namespace tn::map;

inline void set_bit(std::vector<std::uint64_t>& v, std::size_t l) { v[l >> 6] |= std::uint64_t{1} << (l & 63); }

namespace {

// Bit l of the result = bit (l - k) of v (k may be negative), zero where l - k is outside [0, n).
std::vector<std::uint64_t> shifted(const std::vector<std::uint64_t>& v, long long k, std::size_t n) {
  std::vector<std::uint64_t> r(v.size(), 0);
  auto load = [&](long long pos) -> std::uint64_t {  // 64 bits of v from bit pos (may be negative)
    if (pos <= -64 || pos >= static_cast<long long>(v.size()) * 64) return 0;
    if (pos < 0) return v[0] << static_cast<unsigned>(-pos);
    const std::size_t w = static_cast<std::size_t>(pos) >> 6;
    const unsigned o = static_cast<unsigned>(pos & 63);
    std::uint64_t x = v[w] >> o;
    if (o != 0 && w + 1 < v.size()) x |= v[w + 1] << (64 - o);
    return x;
  };
  for (std::size_t w = 0; w < r.size(); ++w) r[w] = load(static_cast<long long>(w) * 64 - k);
  const unsigned tail = n & 63;
  if (tail) r.back() &= (std::uint64_t{1} << tail) - 1;
  return r;
}

void set_run(std::vector<std::uint64_t>& v, std::size_t start, std::size_t len) {
  for (std::size_t i = start; i < start + len; ++i) set_bit(v, i);
}

void push_centers(const std::vector<std::uint64_t>& bits, const Eigen::Vector3i& dims, const Eigen::Vector3d& origin,
                  double h, PointCloud& out) {
  const std::size_t sx = dims.x(), sxy = sx * dims.y();
  for (std::size_t w = 0; w < bits.size(); ++w) {
    std::uint64_t b = bits[w];
    while (b) {
      const std::size_t l = w * 64 + static_cast<unsigned>(std::countr_zero(b));
      b &= b - 1;
      const Eigen::Vector3d c(static_cast<double>(l % sx), static_cast<double>((l / sx) % dims.y()),
                              static_cast<double>(l / sxy));
      out.push_back(origin + (c.array() + 0.5).matrix() * h);
    }
  }
}

Status fill_blocked(VoxelGrid& g, const Eigen::Vector3i& dims, const std::vector<std::uint64_t>& occ,
                    const std::vector<std::uint64_t>& known, const char* name) {
  if (g.size() != dims)
    return Error(ErrorCode::kInternal, "occupancy snapshot: ", name, " grid size (", g.size().transpose(),
                 ") != snapshot dims (", dims.transpose(), ")");
  auto& w = g.words();
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = occ[i] | ~known[i];
  const unsigned tail = g.num_cells() & 63;
  if (tail) w.back() &= (std::uint64_t{1} << tail) - 1;
  return Status::Ok();
}

}  // namespace

inline Expected<DualMap> legacy_dual_map_from_snapshot(const OccupancySnapshot& s, const VehicleConfig& vehicle,
                                                       const OccupancyPlanningOptions& options) {
  (void)vehicle;  // the resolutions come from the snapshot
  const Stopwatch sw;
  TN_RETURN_IF_ERROR(s.validate());
  const DualMapOptions& d = options.dual;
  auto same = [](double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); };
  if (d.hrm_resolution_m != 0 && !same(d.hrm_resolution_m, s.resolution_m))
    return InvalidArgument("occupancy planning map: hrm_resolution ", d.hrm_resolution_m,
                           " m differs from the snapshot's ", s.resolution_m, " m (use 0 to take the snapshot's)");
  if (d.lrm_resolution_m != 0 && !same(d.lrm_resolution_m, s.lrm_resolution_m))
    return InvalidArgument("occupancy planning map: lrm_resolution ", d.lrm_resolution_m,
                           " m differs from the snapshot's ", s.lrm_resolution_m, " m (use 0 to take the snapshot's)");
  if (d.inflation_cells < 0 || d.inflation_cells > 10)
    return InvalidArgument("occupancy planning map: inflation_cells = ", d.inflation_cells, " is outside [0, 10]");
  if (!(d.point_bucket_m > 0)) return InvalidArgument("occupancy planning map: point_bucket must be > 0 m");

  DualMap m;
  m.bounds = Aabb{s.origin, s.max_corner()};
  m.hrm_raw = VoxelGrid(m.bounds.min, m.bounds.max, s.resolution_m);
  m.lrm_raw = VoxelGrid(m.bounds.min, m.bounds.max, s.lrm_resolution_m);
  TN_RETURN_IF_ERROR(fill_blocked(m.hrm_raw, s.dims, s.occupied, s.known, "HRM"));
  TN_RETURN_IF_ERROR(fill_blocked(m.lrm_raw, s.lrm_dims, s.lrm_occupied, s.lrm_known, "LRM"));
  m.hrm = m.hrm_raw.inflated(d.inflation_cells);
  m.lrm = m.lrm_raw.inflated(d.inflation_cells);

  PointCloud pts;
  push_centers(s.occupied, s.dims, s.origin, s.resolution_m, pts);
  if (options.surface_points && !s.surface.empty()) {
    // The occupied cells' surface points (same order as their bits): centre + q/254 of a cell per axis.
    const double k = s.resolution_m / 254.0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const std::int8_t* q = s.surface.data() + 3 * i;
      pts[i] += Eigen::Vector3d(q[0], q[1], q[2]) * k;
    }
  }
  if (options.frontier_points) {
    // Unknown cells with a face neighbour that is free: shift the free bits by ±1 cell per axis,
    // masking cells on the faces that would wrap into the next row / plane.
    const std::size_t n = static_cast<std::size_t>(s.dims.x()) * s.dims.y() * s.dims.z();
    const std::size_t nx = s.dims.x(), ny = s.dims.y(), nz = s.dims.z();
    std::vector<std::uint64_t> freeb(s.known.size()), unknown(s.known.size());
    for (std::size_t i = 0; i < freeb.size(); ++i) {
      freeb[i] = s.known[i] & ~s.occupied[i];
      unknown[i] = ~s.known[i];
    }
    if (n & 63) unknown.back() &= (std::uint64_t{1} << (n & 63)) - 1;
    std::vector<std::uint64_t> x_last(freeb.size(), 0), x_first(freeb.size(), 0), y_last(freeb.size(), 0),
        y_first(freeb.size(), 0);
    for (std::size_t r = 0; r < ny * nz; ++r) {
      set_bit(x_first, r * nx);
      set_bit(x_last, r * nx + nx - 1);
    }
    for (std::size_t z = 0; z < nz; ++z) {
      set_run(y_first, z * nx * ny, nx);
      set_run(y_last, (z * ny + ny - 1) * nx, nx);
    }
    auto masked = [&](const std::vector<std::uint64_t>& mask) {
      std::vector<std::uint64_t> r(freeb.size());
      for (std::size_t i = 0; i < r.size(); ++i) r[i] = freeb[i] & ~mask[i];
      return r;
    };
    const long long sx = 1, sy = static_cast<long long>(nx), sz = static_cast<long long>(nx * ny);
    const auto a = shifted(masked(x_last), sx, n), b = shifted(masked(x_first), -sx, n);
    const auto c = shifted(masked(y_last), sy, n), e = shifted(masked(y_first), -sy, n);
    const auto f = shifted(freeb, sz, n), g = shifted(freeb, -sz, n);
    std::vector<std::uint64_t> frontier(freeb.size());
    for (std::size_t i = 0; i < frontier.size(); ++i)
      frontier[i] = unknown[i] & (a[i] | b[i] | c[i] | e[i] | f[i] | g[i]);
    push_centers(frontier, s.dims, s.origin, s.resolution_m, pts);
  }
  m.points = PointIndex(std::move(pts), d.point_bucket_m);
  m.build_time_s = sw.elapsed_s();
  return m;
}

}  // namespace tn::legacy
