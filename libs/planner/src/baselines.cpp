// Baselines, on the same maps, corridors, optimiser, options and limits as MR-search, so that a
// comparison isolates the method:
//  * R3-only: the common sphere-model planner: one LRS over the whole route, corridors on the
//    sphere's C-space, R3 MINCO. Fails wherever a gap needs attitude — its honest result.
//  * Han-style (after Han et al., "Fast-Racing", 2021): see plan_han below.
#include <algorithm>
#include <array>
#include <cmath>

#include "pipeline.hpp"
#include "tn/core/log.hpp"
#include "tn/corridor/polytope.hpp"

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

// ---------------------------------------------------------------------------------------------
// Han-style baseline, after Han et al., "FAST-Racing: An Open-source Strong Baseline for SE(3)
// Planning in Autonomous Drone Racing", RA-L 2021, as Ren et al. compare against it (Sec. V-A):
//   1. one A* path on the inflated HRM over the whole route (the front end: a JPS-like path);
//   2. pruned to the fewest collision-free straight segments (each shortcut checked against the
//      inflated HRM by exact voxel traversal), long segments split so a corridor's box covers them;
//   3. one line-seed RILS corridor per segment (the same corridor code and options as MR-search's
//      SE(3) corridors);
//   4. SE(3) MINCO with the body ellipsoid over the ENTIRE trajectory, start and goal states fixed,
//      with the same solver retries as MR-search's SE(3) sub-problems; the first feasible result the
//      verifier accepts wins.
// No decomposition into R3/SE(3) parts and no gap-aligned line seeds: that is the method compared.

/// True if the straight segment a→b crosses no occupied cell of `grid` (Amanatides–Woo traversal).
bool grid_visible(const map::VoxelGrid& grid, const Vector3d& a, const Vector3d& b) {
  if (grid.occupied(a) || grid.occupied(b)) return false;
  const double d = (b - a).norm();
  if (d < 1e-9) return true;
  return !map::first_occupied_on_ray(grid, a, b - a, d).has_value();
}

/// Shortens an A* path to few collision-free straight segments on `grid`: a greedy forward pass
/// (from each anchor, the farthest waypoint reached before the first blocked one), then passes that
/// drop every vertex whose neighbours see each other, until none can be dropped.
std::vector<Vector3d> prune_path(const map::VoxelGrid& grid, const std::vector<Vector3d>& path) {
  std::vector<Vector3d> v = dedupe(path);
  if (v.size() <= 2) return v;
  std::vector<Vector3d> out{v.front()};
  std::size_t i = 0;
  while (i + 1 < v.size()) {
    std::size_t j = i + 1;
    for (std::size_t k = i + 2; k < v.size() && grid_visible(grid, v[i], v[k]); ++k) j = k;
    out.push_back(v[j]);
    i = j;
  }
  for (bool changed = true; changed && out.size() > 2;) {
    changed = false;
    for (std::size_t k = 1; k + 1 < out.size();) {
      if (grid_visible(grid, out[k - 1], out[k + 1])) {
        out.erase(out.begin() + static_cast<std::ptrdiff_t>(k));
        changed = true;
      } else {
        ++k;
      }
    }
  }
  return out;
}

/// Splits segments longer than `max_len` into equal parts.
std::vector<Vector3d> split_long(const std::vector<Vector3d>& v, double max_len) {
  std::vector<Vector3d> out{v.front()};
  for (std::size_t i = 1; i < v.size(); ++i) {
    const int n = std::max(1, static_cast<int>(std::ceil((v[i] - v[i - 1]).norm() / max_len)));
    for (int k = 1; k <= n; ++k) out.push_back(v[i - 1] + (v[i] - v[i - 1]) * (static_cast<double>(k) / n));
  }
  return out;
}

/// A point of `poly` near `v`: v itself if it is inside, else the point 90 % of the way from the
/// Chebyshev centre to where the segment centre→v leaves the polytope (v if there is no interior).
Vector3d pull_inside(const corridor::Polytope& poly, const Vector3d& v) {
  if (poly.contains(v)) return v;
  const corridor::ChebyshevBall ball = corridor::chebyshev_center(poly);
  if (!ball.has_interior() || !ball.bounded) return v;
  const Vector3d d = v - ball.center;
  double t = 1.0;
  for (Eigen::Index r = 0; r < poly.A.rows(); ++r) {
    const double ad = poly.A.row(r).dot(d);
    if (ad > 1e-12) t = std::min(t, (poly.b(r) - poly.A.row(r).dot(ball.center)) / ad);
  }
  return ball.center + 0.9 * std::max(0.0, t) * d;
}

void plan_han(Context& ctx, const traj::State& start, const traj::State& goal) {
  Stopwatch clock;
  auto path = whole_route_search(ctx, ctx.maps.hrm, start.p, goal.p);
  if (!path) return fail(ctx, "Han baseline: no path on the HRM: " + path.status().message());
  std::vector<Vector3d> legs;
  {
    StageTimer t(ctx.result.timing_s, "search");  // path pruning belongs to the front end
    legs = split_long(prune_path(ctx.maps.hrm, *path), ctx.opts.max_leg_m);
  }
  if (legs.size() < 2) legs = {start.p, goal.p};
  const std::size_t nlegs = legs.size() - 1;

  optim::OptimProblem prob;
  prob.set_vehicle(ctx.vehicle);
  prob.kind = traj::PieceKind::kSE3;
  prob.head = start;
  prob.tail = goal;
  std::vector<corridor::Polytope> polys;
  std::vector<Vector3d> junctions;
  {
    StageTimer t(ctx.result.timing_s, "corridor");
    corridor::CorridorBuilder builder(se3_corridor_options(ctx));
    for (std::size_t i = 0; i < nlegs; ++i) {
      auto c = builder.line(legs[i], legs[i + 1], ctx.maps.points);
      if (!c) return fail(ctx, str("Han baseline: corridor ", i, ": ", c.status().message()));
      prob.corridors.push_back(c->poly);
      polys.push_back(std::move(c->poly));
    }
    // Junction guesses: each pruned-path vertex pulled into its two corridors' overlap (shrunk by
    // the optimiser's margin), from the overlap's Chebyshev centre towards the vertex.
    junctions.push_back(start.p);
    for (std::size_t i = 0; i + 1 < nlegs; ++i) {
      const corridor::Polytope ov = polys[i].intersected(polys[i + 1]).shrunk(ctx.opts.optim_se3.corridor_margin_m);
      junctions.push_back(pull_inside(ov, legs[i + 1]));
    }
    junctions.push_back(goal.p);
  }
  if (log::level() <= log::Level::kDebug) {
    log::debug("Han baseline: A* path of ", path->size(), " waypoints -> ", nlegs, " segments");
    for (std::size_t i = 0; i < legs.size(); ++i) log::debug("  v", i, " (", legs[i].transpose(), ")");
  }

  // The same solver settings in turn as MR-search's SE(3) sub-problems: the configured pieces per
  // corridor, one more, one fewer (end-state weights do not apply: both ends are fixed).
  const optim::OptimOptions& base = ctx.opts.optim_se3;
  const int k0 = std::max(1, base.default_pieces_per_corridor);
  const std::array<int, 3> attempts = {k0, k0 + 1, std::max(1, k0 - 1)};
  std::string why;
  for (std::size_t a = 0; a < attempts.size(); ++a) {
    if (a > 0 && attempts[a] == attempts[a - 1]) continue;
    if (clock.elapsed_s() > ctx.opts.timeout_s) {
      why += str("; timeout (", ctx.opts.timeout_s, " s) before attempt ", a + 1);
      break;
    }
    const int k = attempts[a];
    prob.pieces_per_corridor.assign(nlegs, k);
    // Initial waypoints: the junction guesses, evenly interpolated inside each corridor.
    prob.initial_waypoints.resize(3, static_cast<Eigen::Index>(nlegs * k - 1));
    Eigen::Index col = 0;
    for (std::size_t i = 0; i < nlegs; ++i) {
      for (int j = 1; j <= k; ++j) {
        if (i + 1 == nlegs && j == k) break;
        prob.initial_waypoints.col(col++) =
            junctions[i] + (junctions[i + 1] - junctions[i]) * (static_cast<double>(j) / k);
      }
    }
    optim::OptimOptions oo = base;
    oo.default_pieces_per_corridor = k;
    // The same iteration budget per corridor as an MR-search SE(3) block of three corridors gets:
    // the whole route is one larger problem, and L-BFGS needs more iterations for it.
    oo.max_iterations = std::max(base.max_iterations,
                                 static_cast<int>(std::ceil(base.max_iterations * static_cast<double>(nlegs) / 3.0)));
    optim::OptimResult res;
    {
      StageTimer t(ctx.result.timing_s, "se3");
      res = optim::optimize(prob, oo);
    }
    if (!res.status.ok()) return fail(ctx, "Han baseline: SE(3) optimisation: " + res.status.message());
    if (!res.summary.feasible) {
      ctx.result.rejected = res.traj;  // diagnostics only
      why += str(why.empty() ? "" : "; ", "attempt ", a + 1, " (", k,
                 " pieces/corridor): infeasible: ", res.summary.brief());
      continue;
    }
    finish(ctx, res.traj);
    if (ctx.result.ok) {
      ctx.result.reason.clear();
      ctx.result.segments.push_back(
          SegmentReport{start.p, goal.p, "SE3", str(nlegs, " corridors, attempt ", a + 1), {}});
      return;
    }
    why += str(why.empty() ? "" : "; ", "attempt ", a + 1, ": ", ctx.result.reason);
  }
  ctx.result.segments.push_back(SegmentReport{start.p, goal.p, "failed", str(nlegs, " corridors"), {}});
  fail(ctx, "Han baseline: SE(3) MINCO over the whole route: " + why);
}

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
    case Method::kMr:
      break;
  }
  fail(ctx, "plan_baseline: not a baseline method");
}

}  // namespace tn::planner::internal
