// Stage 4 of the MR-search pipeline: the R3 sub-problems between SE(3) blocks (paper Sec. IV-D).
#include <algorithm>

#include "pipeline.hpp"

namespace tn::planner::internal {

/// Corridors along the polyline (C-space of the sphere: obstacle points are balls of r + margin),
/// MINCO with both boundary states fixed, the r3_attempts ladder in turn.
Expected<R3Chunk> solve_r3(Context& ctx, const std::vector<Vector3d>& raw_path, const traj::State& head,
                           const traj::State& tail) {
  std::vector<Vector3d> path = dedupe(raw_path);
  if (path.size() < 2) path = {head.p, tail.p};
  path.front() = head.p;
  path.back() = tail.p;
  optim::OptimProblem prob;
  prob.set_vehicle(ctx.vehicle);
  prob.kind = traj::PieceKind::kR3;
  prob.head = head;
  prob.tail = tail;
  std::vector<Vector3d> legs;
  auto build = [&](double max_leg) -> Status {
    StageTimer t(ctx.result.timing_s, "corridor");
    {
      StageTimer ts(ctx.result.timing_s, "shortcut");
      legs = shortcut(ctx, path, max_leg);
    }
    corridor::CorridorOptions co = ctx.opts.corridor;
    co.point_margin_m = ctx.vehicle.radius_m + ctx.point_margin;
    prob.corridors.clear();
    // A plane tangent to the seed's ellipsoid and pushed back by the margin can be oblique to the
    // seed and cut off an end of it even where that end clears every point: such a leg is split at
    // its midpoint (still sphere-clear) and both halves get their own corridors.
    for (std::size_t i = 0; i + 1 < legs.size();) {
      auto c = corridor::line_corridor(legs[i], legs[i + 1], ctx.maps.points, co);
      if (!c) return c.status().with_context("R3 corridor");
      if (!c->seed_inside && (legs[i + 1] - legs[i]).norm() > 0.3 && legs.size() < 4 * path.size() + 8) {
        legs.insert(legs.begin() + static_cast<std::ptrdiff_t>(i) + 1, 0.5 * (legs[i] + legs[i + 1]));
        continue;
      }
      prob.corridors.push_back(c->poly);
      ++i;
    }
    return Status::Ok();
  };
  R3Chunk best;
  double built_for = -1;
  std::vector<std::pair<double, int>> tried;
  for (const R3Attempt& rung : ctx.opts.r3_attempts) {
    if (ctx.expired()) return ctx.deadline_error("R3 chunk");
    const std::pair<double, int> key{rung.max_leg_m, rung.pieces_per_leg};
    if (std::find(tried.begin(), tried.end(), key) != tried.end()) continue;
    tried.push_back(key);
    if (rung.max_leg_m != built_for) {
      const std::size_t before = legs.size();
      TN_RETURN_IF_ERROR(build(rung.max_leg_m));
      if (built_for > 0 && legs.size() == before) continue;  // the same legs again
      built_for = rung.max_leg_m;
    }
    const int k = rung.pieces_per_leg;
    // Initial waypoints: the legs' vertices, and evenly spaced points inside legs split into pieces.
    const std::size_t nlegs = legs.size() - 1;
    prob.pieces_per_corridor.assign(nlegs, k);
    prob.initial_waypoints.resize(3, static_cast<Eigen::Index>(nlegs * k - 1));
    Eigen::Index col = 0;
    for (std::size_t i = 0; i < nlegs; ++i) {
      for (int j = 1; j <= k; ++j) {
        if (i + 1 == nlegs && j == k) break;
        prob.initial_waypoints.col(col++) = legs[i] + (legs[i + 1] - legs[i]) * (static_cast<double>(j) / k);
      }
    }
    StageTimer t(ctx.result.timing_s, "r3");
    optim::OptimResult r = optim::optimize(prob, ctx.bounded(ctx.opts.optim_r3));
    if (!r.status.ok()) return r.status.with_context("R3 optimisation");
    const bool first = best.traj.empty();
    if (r.summary.feasible || first) {
      best.chain.corridors = prob.corridors;
      best.chain.pieces = prob.pieces_per_corridor;
      best.chain.kind = traj::PieceKind::kR3;
      best.traj = std::move(r.traj);
      best.feasible = r.summary.feasible;
    }
    if (r.summary.feasible) return best;
    best.why += str(best.why.empty() ? "" : "; ", nlegs, " legs of <= ", rung.max_leg_m, " m, ", k,
                    " piece(s) per leg: infeasible: ", r.summary.brief());
  }
  if (best.traj.empty()) return Error(ErrorCode::kFailed, "R3 optimisation: no rung was tried");
  return best;
}

}  // namespace tn::planner::internal
