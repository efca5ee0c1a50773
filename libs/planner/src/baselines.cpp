// Baselines, on the same maps, corridors, optimiser, options and limits as MR-search, so that a
// comparison isolates the method:
//  * R3-only: the common sphere-model planner: one LRS over the whole route, corridors on the
//    sphere's C-space, R3 MINCO. Fails wherever a gap needs attitude — its honest result.
//  * Han et al., "Fast-Racing" (RA-L 2021), as their code runs it: baseline_han.cpp.
//  * Liu et al., search-based SE(3) planning (RA-L 2018), after mpl_ros: baseline_liu.cpp.
#include <algorithm>
#include <cmath>

#include "baselines_internal.hpp"
#include "tn/core/log.hpp"

namespace tn::planner::internal {

void finish(Context& ctx, const traj::Trajectory& out) {
  StageTimer t(ctx.result.timing_s, "verify");
  const verify::VerifyReport rep = verify::verify(out, ctx.maps.points, ctx.vehicle, ctx.opts.verify);
  if (!rep.ok) {
    ctx.result.ok = false;
    ctx.result.reason = "verifier rejected the trajectory: " + rep.summary();
    ctx.result.rejected = out;
    return;
  }
  ctx.result.ok = true;
  ctx.result.traj = out;
  for (const auto& p : out.pieces()) ctx.result.se3_pieces += p.kind == traj::PieceKind::kSE3 ? 1 : 0;
}

void fail(Context& ctx, const std::string& why) {
  ctx.result.ok = false;
  ctx.result.reason = why;
}

/// One A* from start to goal on `grid` (a window growing ×3 from the configured margin). The
/// configured budgets are sized for MR-search's segment windows; a whole-route search may expand
/// up to every cell of its window (complete there; the plan's timeout bounds it).
Expected<std::vector<Vector3d>> whole_route_search(Context& ctx, const map::VoxelGrid& grid, const Vector3d& a,
                                                   const Vector3d& b) {
  StageTimer t(ctx.result.timing_s, "search");
  search::AStar astar;
  double margin = ctx.opts.search.window_margin_m;
  const double extent = ctx.maps.bounds.size().maxCoeff();
  const std::int64_t configured = std::max(ctx.opts.search.hrs_max_expansions, ctx.opts.search.lrs_max_expansions);
  for (int attempt = 0;; ++attempt) {
    const search::IndexBox window = search::MrSearch::window_for(grid, a, b, margin);
    const std::int64_t budget = std::max(configured, static_cast<std::int64_t>(window.num_cells()));
    TN_RETURN_IF_ERROR(astar.start(grid, grid.to_index(a), grid.to_index(b), window, search::SearchBudget{budget}));
    Stopwatch sw;
    const search::StepResult r = astar.run();
    if (log::level() <= log::Level::kDebug)
      log::debug("whole-route A*: margin ", margin, " m, window ", window.dims().transpose(), ", ", astar.expanded(),
                 " expansions, ", 1e3 * sw.elapsed_s(), " ms: ", astar.message());
    if (r.found()) {
      std::vector<Vector3d> path = astar.path_points();
      path.front() = a;
      path.back() = b;
      return path;
    }
    if (r.reason != search::FailReason::kExhausted || margin >= extent || attempt >= 3)
      return Error(ErrorCode::kFailed, astar.message());
    margin = std::min(3 * margin, extent);
  }
}

bool grid_visible(const map::VoxelGrid& grid, const Vector3d& a, const Vector3d& b) {
  if (grid.occupied(a) || grid.occupied(b)) return false;
  const double d = (b - a).norm();
  if (d < 1e-9) return true;
  return !map::first_occupied_on_ray(grid, a, b - a, d).has_value();
}

namespace {

void plan_r3(Context& ctx, const traj::State& start, const traj::State& goal) {
  auto path = whole_route_search(ctx, ctx.maps.lrm, start.p, goal.p);
  if (!path) return fail(ctx, "R3 baseline: no path for the sphere on the LRM: " + path.status().message());
  auto r3 = solve_r3(ctx, *path, start, goal);
  if (!r3) return fail(ctx, "R3 baseline: " + r3.status().message());
  if (!r3->feasible) {
    ctx.result.rejected = r3->traj;
    return fail(ctx, "R3 baseline: R3 optimisation: " + r3->why);
  }
  finish(ctx, r3->traj);
}

}  // namespace

void plan_baseline(Method method, Context& ctx, search::MrSearch& /*mr*/, const traj::State& start,
                   const traj::State& goal) {
  switch (method) {
    case Method::kR3:
      return plan_r3(ctx, start, goal);
    case Method::kHan:
      return plan_han(ctx, start, goal);
    case Method::kLiu:
      return plan_liu(ctx, start, goal);
    case Method::kMr:
      break;
  }
  fail(ctx, "plan_baseline: not a baseline method");
}

}  // namespace tn::planner::internal
