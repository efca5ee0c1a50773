// Stage 3 of the MR-search pipeline: the SE(3) sub-problem of an HRS-won segment (paper Sec. IV-C).
#include <algorithm>
#include <cmath>

#include "pipeline.hpp"
#include "tn/core/log.hpp"

namespace tn::planner::internal {
namespace {

/// A line seed through the narrowest waypoint of q[lo..hi] (least clearance to any point) and the
/// contiguous run around it where not even the bare sphere (radius r, no margin) fits: the gap
/// itself, not an approach along a wall that only the margins block. None if nothing is that narrow.
std::optional<LineSeed> narrowest_seed(const Context& ctx, const std::vector<Vector3d>& q, int lo, int hi) {
  const int n = static_cast<int>(q.size());
  const double r = ctx.vehicle.radius_m;
  lo = std::max(lo, 0);
  hi = std::min(hi, n - 1);
  if (hi < lo) return std::nullopt;
  std::vector<double> clear(static_cast<std::size_t>(n), 2 * r);
  int narrowest = -1;
  for (int i = lo; i <= hi; ++i) {
    std::uint32_t idx = 0;
    double d = 0;
    if (ctx.maps.points.nearest(q[i], 2 * r, idx, d)) clear[static_cast<std::size_t>(i)] = d;
    if (narrowest < 0 || clear[static_cast<std::size_t>(i)] < clear[static_cast<std::size_t>(narrowest)]) narrowest = i;
  }
  if (narrowest < 0 || clear[static_cast<std::size_t>(narrowest)] >= r) return std::nullopt;
  int a = narrowest, b = narrowest;
  while (a > lo && clear[static_cast<std::size_t>(a - 1)] < r) --a;
  while (b < hi && clear[static_cast<std::size_t>(b + 1)] < r) ++b;
  LineSeed fb;
  Vector3d dir = Vector3d::Zero(), c = Vector3d::Zero();
  for (int i = a; i <= b; ++i) {
    c += q[i];
    const Vector3d tangent = q[std::min(i + 1, n - 1)] - q[std::max(i - 1, 0)];
    if (tangent.norm() > 1e-9) dir += tangent.normalized();
  }
  fb.first = a;
  fb.last = b;
  fb.count = b - a + 1;
  if (fb.count < 2 || dir.norm() < 1e-9) return std::nullopt;
  fb.direction = dir.normalized();
  c /= fb.count;
  double t0 = 1e300, t1 = -1e300;
  for (int i = a; i <= b; ++i) {
    const double along = (q[i] - c).dot(fb.direction);
    t0 = std::min(t0, along);
    t1 = std::max(t1, along);
  }
  fb.length = std::max(t1 - t0, ctx.opts.min_line_seed_m);
  fb.midpoint = c + 0.5 * (t0 + t1) * fb.direction;
  return fb;
}

/// The seeds of a block: the paper's line seeds (plus one for every sphere-blocked stretch they
/// miss), overlapping ones merged; or the seed through the sphere-blocked waypoints.
std::vector<LineSeed> block_seeds(Context& ctx, const std::vector<Vector3d>& q, double min_length, bool blocked_seed) {
  StageTimer t(ctx.result.timing_s, "line_seed");
  const int n = static_cast<int>(q.size());
  const double r = ctx.vehicle.radius_m;
  const double range = ctx.opts.line_seed_range_m > 0 ? ctx.opts.line_seed_range_m : 2 * r;
  std::vector<LineSeed> seeds;
  if (blocked_seed) {
    // The last retry when the paper's seeds failed, or found no narrow place (e.g. the path passes
    // near the end of a slot, where the ray away from the nearest cell runs along the slot, and
    // point corridors chained through the gap may overlap too thinly for the body, the paper's
    // Fig. 4): a line seed through the waypoints where the bare sphere does not fit.
    if (auto fb = narrowest_seed(ctx, q, 0, n - 1)) seeds.push_back(*fb);
    return seeds;
  }
  seeds = line_seeds(q, ctx.maps.hrm_raw, range, min_length);
  // Every stretch of the path where the sphere does not fit must lie inside the block: one the
  // paper's seeds miss (e.g. a second wall in a merged segment) gets its own seed.
  for (int i = 0; i < n;) {
    if (ctx.sphere_free(q[i])) {
      ++i;
      continue;
    }
    int j = i;
    while (j + 1 < n && !ctx.sphere_free(q[j + 1])) ++j;
    bool covered = false;
    for (const LineSeed& sd : seeds) covered = covered || (sd.first <= j && sd.last >= i);
    if (!covered && !seeds.empty()) {
      if (auto fb = narrowest_seed(ctx, q, i, j)) seeds.push_back(*fb);
    }
    i = j + 1;
  }
  std::sort(seeds.begin(), seeds.end(), [](const LineSeed& x, const LineSeed& y) { return x.first < y.first; });
  return merge_overlapping(seeds);
}

/// The narrow part of q: from the first to the last narrow waypoint (or where the sphere does not
/// fit, or the whole path if nothing is narrow).
std::pair<int, int> narrow_part(const Context& ctx, const std::vector<Vector3d>& q,
                                const std::vector<LineSeed>& seeds) {
  const int n = static_cast<int>(q.size());
  if (!seeds.empty()) return {seeds.front().first, seeds.back().last};
  const double range = ctx.opts.line_seed_range_m > 0 ? ctx.opts.line_seed_range_m : 2 * ctx.vehicle.radius_m;
  const auto narrow = narrow_waypoints(q, ctx.maps.hrm_raw, range, nullptr);
  int f = -1, l = -1;
  for (int i = 0; i < n; ++i) {
    if (narrow[i]) {
      if (f < 0) f = i;
      l = i;
    }
  }
  if (f >= 0) return {f, l};
  // No narrow place found: the LRM conflict is elsewhere (e.g. a low ceiling); use where the
  // sphere is not free.
  for (int i = 0; i < n; ++i) {
    if (!ctx.sphere_free(q[i])) {
      if (f < 0) f = i;
      l = i;
    }
  }
  if (f >= 0) return {f, l};
  return {0, n - 1};
}

/// Corridors from q[qb] to q[qe]: per seed the three RILS corridors (P1 point at a, P2 line a→b, P3
/// point at b) with point-seed corridors along the path to and between them. Where two consecutive
/// corridors do not overlap (thin walls, a seed off the path), point corridors along the path
/// between them bridge the two; the block fails when that does not connect them either.
Status block_corridors(Context& ctx, const std::vector<Vector3d>& q, int qb, int qe, const std::vector<LineSeed>& seeds,
                       std::vector<corridor::Polytope>& polys, std::vector<int>& poly_seed) {
  StageTimer t(ctx.result.timing_s, "corridor");
  if (seeds.empty()) {
    TN_RETURN_IF_ERROR(chain_along(ctx, q, qb, qe, polys));
    poly_seed.assign(polys.size(), -1);
    return Status::Ok();
  }
  auto nearest_index = [&](const Vector3d& p, int lo, int hi) {
    int best = lo;
    for (int i = lo; i <= hi; ++i) {
      if ((q[i] - p).squaredNorm() < (q[best] - p).squaredNorm()) best = i;
    }
    return best;
  };
  const corridor::CorridorOptions co = se3_corridor_options(ctx);
  int cursor = qb;
  for (std::size_t si = 0; si < seeds.size(); ++si) {
    const LineSeed& s = seeds[si];
    const int ia = nearest_index(s.a(), cursor, qe);
    const int ib = nearest_index(s.b(), ia, qe);
    auto p1 = corridor::point_corridor(s.a(), ctx.maps.points, co);
    auto p2 = corridor::line_corridor(s.a(), s.b(), ctx.maps.points, co);
    auto p3 = corridor::point_corridor(s.b(), ctx.maps.points, co);
    if (!p1 || !p2 || !p3) return Error(ErrorCode::kFailed, "line-seed corridors failed");
    // Lead-in from the block start (or the previous seed) to P1.
    if (!(cursor == qb ? ctx.holds_body(p1->poly, q[cursor]) : p1->poly.contains(q[cursor], -0.02))) {
      TN_RETURN_IF_ERROR(chain_along(ctx, q, cursor, std::max(cursor, ia - 1), polys));
    }
    polys.push_back(p1->poly);
    polys.push_back(p2->poly);
    polys.push_back(p3->poly);
    poly_seed.resize(polys.size(), static_cast<int>(si));
    cursor = std::min(ib + 1, qe);
  }
  if (!ctx.holds_body(polys.back(), q[qe])) TN_RETURN_IF_ERROR(chain_along(ctx, q, cursor, qe, polys));
  poly_seed.resize(polys.size(), static_cast<int>(seeds.size()) - 1);
  // Bridge consecutive corridors that do not overlap: point corridors along the path from the last
  // waypoint inside the first to the first one inside the second, or (when one of them holds no
  // waypoint, e.g. a seed end off the path) a line corridor between the two's inscribed centres.
  for (std::size_t k = 0; k + 1 < polys.size(); ++k) {
    if (corridor::overlap_ball_radius(polys[k], polys[k + 1]) > 0.0) continue;
    int last_in = -1, first_in = -1;
    for (int i = qb; i <= qe; ++i) {
      if (polys[k].contains(q[i], -0.02)) last_in = i;
    }
    for (int i = std::max(qb, last_in); i <= qe && first_in < 0; ++i) {
      if (polys[k + 1].contains(q[i], -0.02)) first_in = i;
    }
    std::vector<corridor::Polytope> bridge;
    if (last_in >= 0 && first_in > last_in) {
      TN_RETURN_IF_ERROR(chain_along(ctx, q, last_in, first_in, bridge));
    } else {
      const auto ca = corridor::chebyshev_center(polys[k]), cb = corridor::chebyshev_center(polys[k + 1]);
      if (!ca.has_interior() || !cb.has_interior())
        return Error(ErrorCode::kFailed, "corridors ", k, " and ", k + 1, " do not overlap (one has no interior)");
      const Vector3d pa = last_in >= 0 ? q[last_in] : ca.center;
      const Vector3d pb = first_in >= 0 ? q[first_in] : cb.center;
      auto c = corridor::line_corridor(pa, pb, ctx.maps.points, co);
      if (!c) return c.status().with_context(str("bridge between SE(3) corridors ", k, " and ", k + 1));
      bridge.push_back(c->poly);
    }
    // The bridge connects them if its ends overlap them.
    if (bridge.empty() || corridor::overlap_ball_radius(polys[k], bridge.front()) <= 0.0 ||
        corridor::overlap_ball_radius(bridge.back(), polys[k + 1]) <= 0.0)
      return Error(ErrorCode::kFailed, "corridors ", k, " and ", k + 1,
                   " do not overlap, nor does a bridge between them");
    log::debug("SE(3) corridors ", k, " and ", k + 1, " do not overlap: bridged by ", bridge.size(), " corridor(s)");
    polys.insert(polys.begin() + static_cast<std::ptrdiff_t>(k) + 1, bridge.begin(), bridge.end());
    poly_seed.insert(poly_seed.begin() + static_cast<std::ptrdiff_t>(k) + 1, bridge.size(), poly_seed[k]);
    k += bridge.size();
  }
  return Status::Ok();
}

}  // namespace

Expected<Se3Block> solve_se3(Context& ctx, const std::vector<Vector3d>& q, double run_before, double run_after,
                             double seed_length, bool blocked_seed) {
  const int n = static_cast<int>(q.size());
  if (n < 2) return Error(ErrorCode::kFailed, "HRS path too short");
  if (ctx.expired()) return ctx.deadline_error("SE(3) block");
  const std::vector<LineSeed> seeds =
      block_seeds(ctx, q, seed_length > 0 ? seed_length : ctx.opts.min_line_seed_m, blocked_seed);
  const auto [nb, ne] = narrow_part(ctx, q, seeds);
  // Ends: the nearest waypoints outside the narrow part where the sphere clears every point by the
  // corridor margins (so both the SE(3) corridors and the adjoining R3 corridors hold them).
  // Then further out until the block has at least se3_approach_m of path on each side of the
  // narrow part (room to roll into the gap's attitude and back), as far as the path allows.
  int qb = nb, qe = ne;
  while (qb > 0 && !ctx.end_free(q[qb])) --qb;
  while (qe < n - 1 && !ctx.end_free(q[qe])) ++qe;
  for (int k = qb; k > 0 && (q[nb] - q[k]).norm() < ctx.opts.se3_approach_m;) {
    --k;
    if (ctx.end_free(q[k])) qb = k;
  }
  for (int k = qe; k < n - 1 && (q[k] - q[ne]).norm() < ctx.opts.se3_approach_m;) {
    ++k;
    if (ctx.end_free(q[k])) qe = k;
  }
  // A block reaching the plan's start or goal takes that state, fixed (e.g. a replan from a state
  // just before a gap, where no waypoint before the narrow place is clear for the sphere).
  const bool head_fixed = qb == 0 && ctx.fixed_head != nullptr;
  const bool tail_fixed = qe == n - 1 && ctx.fixed_tail != nullptr;
  if ((!head_fixed && !ctx.end_free(q[qb])) || (!tail_fixed && !ctx.end_free(q[qe])))
    return Error(ErrorCode::kFailed, "no sphere-free waypoint on the HRS path around the narrow place");

  std::vector<corridor::Polytope> polys;
  std::vector<int> poly_seed;  // the seed each corridor belongs to (-1: none)
  TN_RETURN_IF_ERROR(block_corridors(ctx, q, qb, qe, seeds, polys, poly_seed));
  // No wind-up: where the HRS path itself goes monotonically along a seed's direction through the
  // block (within the corridors' seed span, 5 cm), that seed's corridors forbid backward motion
  // along it. A path that has to turn back (a hairpin around a wall's end) keeps no such constraint.
  std::vector<Vector3d> progress(polys.size(), Vector3d::Zero());
  for (std::size_t si = 0; si < seeds.size(); ++si) {
    const Vector3d& d = seeds[si].direction;
    double high = -1e300, back = 0.0;
    for (int i = qb; i <= qe; ++i) {
      high = std::max(high, q[i].dot(d));
      back = std::max(back, high - q[i].dot(d));
    }
    if (back > ctx.opts.progress_tolerance_m) continue;
    for (std::size_t k = 0; k < polys.size(); ++k)
      if (poly_seed[k] == static_cast<int>(si)) progress[k] = d;
  }
  if (log::level() <= log::Level::kDebug) {
    for (const auto& s : seeds)
      log::debug("line seed: a (", s.a().transpose(), ") b (", s.b().transpose(), ") |N| = ", s.count, " idx ", s.first,
                 "..", s.last);
    log::debug("SE(3) block q[", qb, "] = (", q[qb].transpose(), ") .. q[", qe, "] = (", q[qe].transpose(), "), ",
               polys.size(), " corridors");
  }
  optim::OptimProblem prob;
  prob.set_vehicle(ctx.vehicle);
  prob.kind = traj::PieceKind::kSE3;
  prob.head.p = q[qb];
  prob.tail.p = q[qe];
  // The free end states are pulled towards a speed the neighbouring R3 pieces can reach and shed
  // with a gentle acceleration over the room they have (v² = 2·a·d), so they stay joinable; the
  // refinement later frees them.
  const double a_run = ctx.opts.run_up_accel_mps2;
  const double run_b = run_before + polyline_length(q, 0, static_cast<std::size_t>(qb) + 1);
  const double run_a = run_after + polyline_length(q, static_cast<std::size_t>(qe));
  const double v_cap = std::max(0.5, std::min(std::sqrt(2 * a_run * run_b), std::sqrt(2 * a_run * run_a)));
  const double v_nom = std::min(ctx.nominal_speed(), v_cap);
  const Vector3d dh = (q[std::min(qb + 1, n - 1)] - q[std::max(qb - 1, 0)]);
  const Vector3d dt = (q[std::min(qe + 1, n - 1)] - q[std::max(qe - 1, 0)]);
  prob.head.v = dh.norm() > 1e-9 ? Vector3d(dh.normalized() * v_nom) : Vector3d::Zero();
  prob.tail.v = dt.norm() > 1e-9 ? Vector3d(dt.normalized() * v_nom) : Vector3d::Zero();
  prob.free_head_vaj = !head_fixed;
  prob.free_tail_vaj = !tail_fixed;
  if (head_fixed) prob.head = *ctx.fixed_head;
  if (tail_fixed) prob.tail = *ctx.fixed_tail;
  prob.corridors.insert(prob.corridors.end(), polys.begin(), polys.end());
  // The directions go with the block's corridors to the refinement, which enforces them; the block's
  // own solve only has to be feasible (a loop there is a fine initial guess, and forbidding it makes
  // the short, end-constrained block infeasible far more often).
  // Joints between consecutive corridors: the path point deepest inside both (the optimiser's
  // default, the centroid of the overlap, can lie far off the path and lure it into loops).
  std::vector<Vector3d> knots{q[qb]};
  for (std::size_t c = 0; c + 1 < polys.size(); ++c) {
    double best = -1e300;
    Vector3d pick = q[qb];
    for (int i = qb; i <= qe; ++i) {
      const double depth = -std::max(polys[c].max_violation(q[i]), polys[c + 1].max_violation(q[i]));
      if (depth > best) {
        best = depth;
        pick = q[i];
      }
    }
    knots.push_back(pick);
  }
  knots.push_back(q[qe]);
  auto initial_waypoints = [&](int k) {
    Eigen::Matrix3Xd w(3, static_cast<Eigen::Index>(polys.size() * k - 1));
    Eigen::Index col = 0;
    for (std::size_t c = 0; c + 1 < knots.size(); ++c) {
      for (int j = 1; j <= k; ++j) {
        if (c + 2 == knots.size() && j == k) break;
        w.col(col++) = knots[c] + (knots[c + 1] - knots[c]) * (static_cast<double>(j) / k);
      }
    }
    return w;
  };

  // The solver ladder (the penalty method can stall in a poor local minimum): the first rung whose
  // result is feasible and accepted by the verifier wins.
  Se3Block block;
  std::string why;
  bool solved = false;
  const optim::OptimOptions& base = ctx.opts.optim_se3;
  for (std::size_t k = 0; k < ctx.opts.se3_attempts.size() && !solved; ++k) {
    if (ctx.expired()) return ctx.deadline_error("SE(3) block");
    const Se3Attempt& rung = ctx.opts.se3_attempts[k];
    optim::OptimOptions oo = ctx.bounded(base);
    oo.default_pieces_per_corridor = rung.pieces_per_corridor;
    oo.weight_free_end *= rung.end_weight_scale;
    oo.weight_free_end_acc *= rung.end_weight_scale;
    oo.weight_free_end_jerk *= rung.end_weight_scale;
    prob.pieces_per_corridor.assign(polys.size(), rung.pieces_per_corridor);
    prob.initial_waypoints = initial_waypoints(rung.pieces_per_corridor);
    optim::OptimResult res;
    {
      StageTimer t(ctx.result.timing_s, "se3");
      res = optim::optimize(prob, oo);
      log::debug("SE(3) attempt ", k + 1, " (", polys.size(), " corridors): ", res.summary.brief());
    }
    if (!res.status.ok()) return res.status.with_context("SE(3) optimisation");
    if (!res.summary.feasible) {
      ctx.result.rejected = res.traj;  // diagnostics only
      why += str(why.empty() ? "" : "; ", "attempt ", k + 1, ": infeasible: ", res.summary.brief());
      continue;
    }
    StageTimer t(ctx.result.timing_s, "verify");
    const verify::VerifyReport rep = verify::verify(res.traj, ctx.maps.points, ctx.vehicle, ctx.opts.verify);
    if (!rep.ok) {
      ctx.result.rejected = res.traj;
      why += str(why.empty() ? "" : "; ", "attempt ", k + 1, ": rejected by the verifier: ", rep.summary());
      continue;
    }
    block.traj = std::move(res.traj);
    block.chain.corridors = prob.corridors;
    block.chain.pieces = prob.pieces_per_corridor;
    block.chain.kind = traj::PieceKind::kSE3;
    if (ctx.opts.block_progress) block.chain.progress = progress;
    solved = true;
  }
  if (!solved) return Error(ErrorCode::kFailed, "SE(3) sub-problem: ", why);
  block.head = block.traj.state(0);
  block.tail = block.traj.state(block.traj.duration());
  block.seeds = seeds;
  block.q_begin = qb;
  block.q_end = qe;
  block.head_is_start = head_fixed;
  block.tail_is_goal = tail_fixed;
  return block;
}

Expected<Se3Block> solve_se3_with_retries(Context& ctx, const std::vector<Vector3d>& qd, double run_before,
                                          double run_after) {
  const PlannerOptions& opts = ctx.opts;
  auto block = solve_se3(ctx, qd, run_before, run_after, -1.0, false);
  if (block || block.status().code() == ErrorCode::kTimeout) return block;
  const double range = opts.line_seed_range_m > 0 ? opts.line_seed_range_m : 2 * ctx.vehicle.radius_m;
  std::vector<LineSeed> seeds0;
  {
    StageTimer t(ctx.result.timing_s, "line_seed");
    seeds0 = line_seeds(qd, ctx.maps.hrm_raw, range, opts.min_line_seed_m);
  }
  std::vector<double> lengths = opts.se3_seed_lengths;
  if (opts.se3_blocked_seed) lengths.push_back(-1.0);  // -1: the sphere-blocked seed
  for (const double len : lengths) {
    if (block || len == opts.min_line_seed_m) continue;
    const bool blocked = len < 0;
    if (!blocked) {
      // Only when the other length changes a seed (else the same corridors fail again).
      std::vector<LineSeed> seeds1;
      {
        StageTimer t(ctx.result.timing_s, "line_seed");
        seeds1 = line_seeds(qd, ctx.maps.hrm_raw, range, len);
      }
      const bool same = seeds1.size() == seeds0.size() &&
                        std::equal(seeds0.begin(), seeds0.end(), seeds1.begin(), [](const auto& x, const auto& y) {
                          return (x.a() - y.a()).norm() < 1e-6 && (x.b() - y.b()).norm() < 1e-6;
                        });
      if (same) continue;
    }
    auto retry = solve_se3(ctx, qd, run_before, run_after, blocked ? -1.0 : len, blocked);
    if (retry) {
      block = std::move(retry);
    } else {
      block = Status(retry.status().code() == ErrorCode::kTimeout ? ErrorCode::kTimeout : block.status().code(),
                     block.status().message() +
                         (blocked ? std::string("; with a seed through the sphere-blocked waypoints: ")
                                  : "; with a " + str(len) + " m line seed: ") +
                         retry.status().message());
      if (retry.status().code() == ErrorCode::kTimeout) return block;
    }
  }
  return block;
}

}  // namespace tn::planner::internal
