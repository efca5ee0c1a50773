// Baselines, on the same maps, corridors, optimiser, options and limits as MR-search, so that a
// comparison isolates the method:
//  * R3-only: the common sphere-model planner: one LRS over the whole route, corridors on the
//    sphere's C-space, R3 MINCO. Fails wherever a gap needs attitude — its honest result.
//  * Han-style (after Han et al., "Fast-Racing", 2021): see plan_han below.
#include <algorithm>

#include "pipeline.hpp"
#include "tn/core/log.hpp"

namespace tn::planner::internal {

namespace {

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

/// One A* from start to goal on `grid` (a window growing ×3 from the configured margin).
Expected<std::vector<Vector3d>> whole_route_search(Context& ctx, const map::VoxelGrid& grid, const Vector3d& a,
                                                   const Vector3d& b) {
  StageTimer t(ctx.result.timing_s, "search");
  search::AStar astar;
  double margin = ctx.opts.search.window_margin_m;
  const double extent = ctx.maps.bounds.size().maxCoeff();
  const std::int64_t budget = std::max(ctx.opts.search.hrs_max_expansions, ctx.opts.search.lrs_max_expansions);
  for (int attempt = 0;; ++attempt) {
    const search::IndexBox window = search::MrSearch::window_for(grid, a, b, margin);
    TN_RETURN_IF_ERROR(astar.start(grid, grid.to_index(a), grid.to_index(b), window, search::SearchBudget{budget}));
    const search::StepResult r = astar.run();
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

void plan_r3(Context& ctx, const traj::State& start, const traj::State& goal) {
  auto path = whole_route_search(ctx, ctx.maps.lrm, start.p, goal.p);
  if (!path) return fail(ctx, "R3 baseline: no path for the sphere on the LRM: " + path.status().message());
  auto r3 = solve_r3(ctx, *path, start, goal);
  if (!r3) return fail(ctx, "R3 baseline: " + r3.status().message());
  finish(ctx, *r3);
}

}  // namespace

void plan_baseline(Method method, Context& ctx, search::MrSearch& /*mr*/, const traj::State& start,
                   const traj::State& goal) {
  switch (method) {
    case Method::kR3: return plan_r3(ctx, start, goal);
    case Method::kHan: return fail(ctx, "method han: the Han-style baseline is not built yet");
    case Method::kMr: break;
  }
  fail(ctx, "plan_baseline: not a baseline method");
}

}  // namespace tn::planner::internal
