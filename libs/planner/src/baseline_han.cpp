// Han et al., "FAST-Racing: An Open-source Strong Baseline for SE(3) Planning in Autonomous Drone
// Racing", RA-L 2021, as their public code runs it (github.com/ZJU-FAST-Lab/Fast-Racing:
// src/plan_manage/src/MinCoPlan_CPU.cpp, include/se3gcopter/se3gcopter_cpu.hpp,
// src/path_searching/src/jps_planner/jps_planner.cpp), on our maps, corridor generator, optimiser
// and verifier. Our own code after reading theirs; the settings and where they come from are in
// tn/planner/baselines.hpp and config/baselines.yaml.
//   1. One optimal 26-connected A* path (theirs: JPS, the same optimal paths) from start to goal on
//      the HRM inflated by the path clearance (HanOptions::path_clearance_m).
//   2. Simplified like jps_planner.cpp:413-417: corner removal forward, then backward, then
//      collinear-point removal; then resampled at every grid cell it crosses (samplePath).
//   3. Corridors (MinCoPlan_CPU.cpp:44-83): from the current sample i, the farthest sample k that
//      is visible from it and closer than 4 m seeds a line corridor i→k (RILS in Han's local box);
//      j is the last sample from k on inside that corridor; the next corridor starts at
//      i + 4/5 (j − i). Then floor and ceiling planes on each (MinCoPlan_CPU.cpp:85-91).
//   4. One SE(3) MINCO problem over all corridors, one piece each, start and goal states fixed,
//      solved once (se3gcopter_cpu.hpp optimize()). No retries.
//   5. Success is our verifier's verdict alone (Han's code has none; the optimiser's own
//      feasibility flag is not consulted).
#include <algorithm>
#include <cmath>
#include <limits>

#include "baselines_internal.hpp"
#include "tn/core/log.hpp"
#include "tn/corridor/polytope.hpp"

namespace tn::planner::internal {

namespace {

/// Corner removal after jps_planner.cpp removeCornerPts: walking the path, a point is dropped when
/// going straight from the last kept point to the next one is shorter than via it (and visible).
std::vector<Vector3d> remove_corners(const map::VoxelGrid& grid, const std::vector<Vector3d>& path) {
  if (path.size() < 3) return path;
  const double inf = std::numeric_limits<double>::infinity();
  auto cost = [&](const Vector3d& a, const Vector3d& b) { return grid_visible(grid, a, b) ? (a - b).norm() : inf; };
  std::vector<Vector3d> out{path.front()};
  Vector3d kept = path.front();
  double to_here = cost(path[0], path[1]);  // from the last kept point to path[i]
  for (std::size_t i = 1; i + 1 < path.size(); ++i) {
    const double next = cost(path[i], path[i + 1]);
    const double direct = cost(kept, path[i + 1]);
    if (direct < to_here + next) {
      to_here = direct;
    } else {
      out.push_back(path[i]);
      kept = path[i];
      to_here = (path[i] - path[i + 1]).norm();
    }
  }
  out.push_back(path.back());
  return out;
}

/// Collinear-point removal after jps_planner.cpp removeLinePts (second difference, L1 < 1e-2 m).
std::vector<Vector3d> remove_line_points(const std::vector<Vector3d>& path) {
  if (path.size() < 3) return path;
  std::vector<Vector3d> out{path.front()};
  for (std::size_t i = 1; i + 1 < path.size(); ++i)
    if (((path[i + 1] - path[i]) - (path[i] - path[i - 1])).lpNorm<1>() > 1e-2) out.push_back(path[i]);
  out.push_back(path.back());
  return out;
}

/// Resampling after jps_planner.cpp samplePath: the first point, then the centre of every new grid
/// cell met walking each segment in steps of `step` [m]; the last point replaces its cell's centre.
std::vector<Vector3d> sample_cells(const map::VoxelGrid& grid, const std::vector<Vector3d>& path, double step) {
  std::vector<Vector3d> out{path.front()};
  map::Index3 last = grid.to_index(path.front());
  auto visit = [&](const Vector3d& p) {
    const map::Index3 c = grid.to_index(p);
    if (c != last) {
      out.push_back(grid.to_center(c));
      last = c;
    }
  };
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const Vector3d& a = path[i];
    const Vector3d& b = path[i + 1];
    const double l = (b - a).norm();
    if (l < 1e-12) continue;
    for (double d = 0; d < l; d += step) visit(a + (b - a) * (d / l));
    visit(b);
  }
  if (out.size() > 1 && grid.to_index(out.back()) == grid.to_index(path.back()))
    out.back() = path.back();
  else
    out.push_back(path.back());
  return out;
}

}  // namespace

void plan_han(Context& ctx, const traj::State& start, const traj::State& goal) {
  const HanOptions& ho = ctx.opts.baselines.han;
  const map::VoxelGrid& raw = ctx.maps.hrm_raw;

  // 1. The path's grid: the raw HRM inflated by c cells, so that every free cell centre keeps the
  // path clearance from every obstacle point ((c + 1/2)·res ≥ clearance).
  const double clearance =
      ho.path_clearance_m > 0 ? ho.path_clearance_m : ctx.vehicle.half_height_m + ctx.opts.verify.safety_margin_m;
  const int cells = std::max(0, static_cast<int>(std::ceil(clearance / raw.resolution() - 0.5 - 1e-9)));
  map::VoxelGrid inflated;
  const map::VoxelGrid* grid = &ctx.maps.hrm;
  if (cells != ctx.opts.map.inflation_cells) {
    StageTimer t(ctx.result.timing_s, "search");  // part of the front end (Han's map is built once)
    inflated = raw.inflated(cells);
    grid = &inflated;
  }
  auto raw_path = whole_route_search(ctx, *grid, start.p, goal.p);
  if (!raw_path)
    return fail(
        ctx, str("Han: no path with ", clearance, " m clearance (", cells, " cells): ", raw_path.status().message()));

  // 2. Simplification and resampling.
  std::vector<Vector3d> path;
  {
    StageTimer t(ctx.result.timing_s, "search");
    std::vector<Vector3d> p = remove_corners(*grid, dedupe(*raw_path));
    std::reverse(p.begin(), p.end());
    p = remove_corners(*grid, p);
    std::reverse(p.begin(), p.end());
    p = remove_line_points(p);
    path = sample_cells(*grid, p, ho.resample_step_cells * grid->resolution());
  }
  if (path.size() < 2) path = {start.p, goal.p};

  // 3. The corridor loop.
  std::vector<corridor::Polytope> polys;
  {
    StageTimer t(ctx.result.timing_s, "corridor");
    corridor::CorridorOptions co = se3_corridor_options(ctx);
    co.box_half_extents_m = ho.box_half_extents_m;
    corridor::CorridorBuilder builder(co);
    const std::size_t n = path.size();
    for (std::size_t i = 0; i + 1 < n;) {
      if (ctx.expired()) return fail(ctx, ctx.deadline_error("Han: corridors").message());
      std::size_t k = i + 1;  // the farthest visible sample closer than max_seed_length
      while (k + 1 < n && (path[k + 1] - path[i]).norm() < ho.max_seed_length_m &&
             grid_visible(*grid, path[i], path[k + 1]))
        ++k;
      auto c = builder.line(path[i], path[k], ctx.maps.points);
      if (!c) return fail(ctx, str("Han: corridor ", polys.size(), ": ", c.status().message()));
      polys.push_back(std::move(c->poly));
      std::size_t j = k;  // the last sample from k on inside this corridor
      while (j + 1 < n && polys.back().contains(path[j + 1])) ++j;
      if (j + 1 >= n) break;
      // Han: i = (1·i + 4·j) / 5 in integers; at least one sample on (theirs could stall there).
      const std::size_t next =
          i + static_cast<std::size_t>(std::floor(ho.next_seed_fraction * static_cast<double>(j - i)));
      i = std::max(i + 1, next);
    }
    if (ho.floor_ceiling) {
      for (corridor::Polytope& p : polys) {
        p.add_plane(Vector3d(0, 0, 1), ctx.maps.bounds.max.z());
        p.add_plane(Vector3d(0, 0, -1), -ctx.maps.bounds.min.z());
      }
    }
  }
  if (log::level() <= log::Level::kDebug)
    log::debug("Han: A* path of ", raw_path->size(), " cells -> ", path.size(), " samples -> ", polys.size(),
               " corridors");

  // 4. One SE(3) MINCO solve over all corridors.
  optim::OptimProblem prob;
  prob.set_vehicle(ctx.vehicle);
  prob.kind = traj::PieceKind::kSE3;
  prob.head = start;
  prob.tail = goal;
  for (const corridor::Polytope& p : polys) prob.corridors.push_back(p);
  prob.pieces_per_corridor.assign(polys.size(), std::max(1, ho.optim.default_pieces_per_corridor));
  optim::OptimOptions oo = ctx.bounded(ho.optim);
  oo.initial_speed_fraction = std::min(ho.optim.initial_speed_fraction, 10.0 / ctx.vehicle.v_max_mps);
  optim::OptimResult res;
  {
    StageTimer t(ctx.result.timing_s, "se3");
    res = optim::optimize(prob, oo);
  }
  if (!res.status.ok()) return fail(ctx, "Han: SE(3) optimisation: " + res.status.message());
  ctx.result.segments.push_back(SegmentReport{start.p,
                                              goal.p,
                                              "SE3",
                                              str(polys.size(), " corridors, ", path.size(), " path samples, ", cells,
                                                  " clearance cells; ", res.summary.brief()),
                                              {}});
  if (ctx.expired()) {
    ctx.result.rejected = res.traj;
    return fail(ctx, ctx.deadline_error("Han: SE(3) optimisation").message());
  }
  // 5. The verifier decides.
  finish(ctx, res.traj);
  if (!ctx.result.ok) {
    ctx.result.segments.back().decision = "failed";
    ctx.result.reason = "Han: " + ctx.result.reason + " (optimiser: " + res.summary.brief() + ")";
  }
}

}  // namespace tn::planner::internal
