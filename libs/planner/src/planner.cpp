#include "tn/planner/planner.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

#include "line_seed.hpp"
#include "pipeline.hpp"
#include "segments.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/log.hpp"

namespace tn::planner {

using Eigen::Vector3d;
using internal::append_samples;
using internal::Context;
using internal::LineSeed;
using internal::polyline_length;
using internal::Se3Block;
using internal::Segment;
using internal::solve_r3;
using internal::solve_se3;
using internal::StageTimer;

const char* to_string(Method m) {
  switch (m) {
    case Method::kMr:
      return "mr";
    case Method::kHan:
      return "han";
    case Method::kR3:
      return "r3";
  }
  return "?";
}

Expected<Method> parse_method(const std::string& text) {
  if (text == "mr") return Method::kMr;
  if (text == "han") return Method::kHan;
  if (text == "r3") return Method::kR3;
  return InvalidArgument("method '", text, "' is not one of mr, han, r3");
}

// ---------------------------------------------------------------------------------------------
namespace internal {

optim::HPolytope to_h(const corridor::Polytope& p) { return optim::HPolytope{p.A, p.b}; }

/// Drops consecutive near-duplicate points.
std::vector<Vector3d> densify(const std::vector<Vector3d>& pts, double step) {
  std::vector<Vector3d> out;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const int n = std::max(1, static_cast<int>(std::ceil((pts[i + 1] - pts[i]).norm() / step)));
    for (int k = 0; k < n; ++k) out.push_back(pts[i] + (pts[i + 1] - pts[i]) * (static_cast<double>(k) / n));
  }
  if (!pts.empty()) out.push_back(pts.back());
  return out;
}

std::vector<Vector3d> dedupe(const std::vector<Vector3d>& pts, double tol) {
  std::vector<Vector3d> out;
  for (const auto& p : pts) {
    if (out.empty() || (p - out.back()).norm() > tol) out.push_back(p);
  }
  return out;
}

}  // namespace internal

// ---------------------------------------------------------------------------------------------
struct Planner::Impl {
  explicit Impl(const PlannerOptions& o) : mr(o.search) {}
  search::MrSearch mr;  // segment 0 (and the baselines)
  // One MR-search per further segment: an HRS-won segment keeps its suspended LRS until its SE(3)
  // sub-problem is decided, while the next segments are searched. Kept between plans.
  std::vector<std::unique_ptr<search::MrSearch>> more;
  search::MrSearch& for_segment(std::size_t i, const search::SearchOptions& o) {
    if (i == 0) return mr;
    while (more.size() < i) more.push_back(std::make_unique<search::MrSearch>(o));
    return *more[i - 1];
  }
};

Planner::Planner(const VehicleConfig& vehicle, const PlannerOptions& options)
    : vehicle_(vehicle), options_(options), impl_(std::make_unique<Impl>(options)) {}
Planner::~Planner() = default;

namespace internal {

/// Greedy shortcut of `path` with sphere-clear straight legs no longer than max_leg_m.
std::vector<Vector3d> shortcut(const Context& ctx, const std::vector<Vector3d>& path) {
  if (path.size() <= 2) return path;
  std::vector<Vector3d> out{path.front()};
  std::size_t i = 0;
  while (i + 1 < path.size()) {
    std::size_t j = i + 1;
    for (std::size_t k = i + 2; k < path.size(); ++k) {
      if ((path[k] - path[i]).norm() > ctx.opts.max_leg_m || !ctx.leg_free(path[i], path[k])) break;
      j = k;
    }
    out.push_back(path[j]);
    i = j;
  }
  return out;
}

/// R3 sub-problem: corridors along the polyline `path` (C-space of the sphere: obstacle points,
/// polytopes shrunk by r + margin), MINCO with both boundary states fixed.
Expected<traj::Trajectory> solve_r3(Context& ctx, const std::vector<Vector3d>& raw_path, const traj::State& head,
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
  // Legs no longer than max_leg (then, if every setting failed, legs of at most 1 m: more, smaller
  // corridors whose overlaps follow the path more closely around obstacles).
  std::vector<Vector3d> legs;
  auto build = [&](double max_leg) -> Status {
    StageTimer t(ctx.result.timing_s, "corridor");
    PlannerOptions o = ctx.opts;
    o.max_leg_m = max_leg;
    Context leg_ctx = ctx.with(o, ctx.result);
    {
      StageTimer ts(ctx.result.timing_s, "shortcut");
      legs = shortcut(leg_ctx, path);
    }
    // C-space of the sphere: every obstacle point is a ball of radius r + margin.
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
      prob.corridors.push_back(to_h(c->poly));
      ++i;
    }
    return Status::Ok();
  };
  // Pieces per leg: the configured count, then one more, then one fewer (a short leg that must
  // absorb a fast SE(3) end state may need more freedom, a long easy one fewer).
  const int k0 = std::max(1, ctx.opts.optim_r3.default_pieces_per_corridor);
  const double short_leg = std::min(1.0, ctx.opts.max_leg_m);
  const std::array<std::pair<double, int>, 4> attempts = {
      std::pair{ctx.opts.max_leg_m, k0}, std::pair{ctx.opts.max_leg_m, k0 + 1},
      std::pair{ctx.opts.max_leg_m, std::max(1, k0 - 1)}, std::pair{short_leg, k0}};
  std::string why;
  double built_for = -1;
  std::vector<std::pair<double, int>> tried;
  for (const auto& [max_leg, k] : attempts) {
    if (std::find(tried.begin(), tried.end(), std::pair{max_leg, k}) != tried.end()) continue;  // k0 = 1
    tried.emplace_back(max_leg, k);
    if (max_leg != built_for) {
      const std::size_t before = legs.size();
      TN_RETURN_IF_ERROR(build(max_leg));
      if (built_for > 0 && legs.size() == before) continue;  // the same legs again
      built_for = max_leg;
    }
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
    optim::OptimResult r = optim::optimize(prob, ctx.opts.optim_r3);
    if (!r.status.ok()) return r.status.with_context("R3 optimisation");
    if (r.summary.feasible) return r.traj;
    ctx.result.rejected = r.traj;  // diagnostics only
    why += str(why.empty() ? "" : "; ", nlegs, " legs of <= ", max_leg, " m, ", k,
               " piece(s) per leg: infeasible: ", r.summary.brief());
  }
  return Error(ErrorCode::kFailed, "R3 optimisation: ", why);
}

/// Point-seed corridors along path[from..to] so that consecutive ones overlap: each next seed is
/// the farthest waypoint still inside the current polytope.
corridor::CorridorOptions se3_corridor_options(const Context& ctx) {
  corridor::CorridorOptions co = ctx.opts.corridor;
  co.point_margin_m = ctx.point_margin;
  return co;
}

Status chain_along(Context& ctx, const std::vector<Vector3d>& q, int from, int to,
                   std::vector<corridor::Polytope>& out) {
  int i = from;
  const corridor::CorridorOptions co = se3_corridor_options(ctx);
  while (true) {
    auto c = corridor::point_corridor(q[i], ctx.maps.points, co);
    if (!c) return c.status().with_context("SE(3) point corridor");
    out.push_back(c->poly);
    if (i >= to) break;
    int j = i;
    while (j + 1 <= to && c->poly.contains(q[j + 1], -0.02)) ++j;
    if (j == to) {
      // The block's end must hold the whole body, not only its centre: else one more corridor
      // seeded at the end itself.
      if (ctx.holds_body(c->poly, q[to])) break;
      i = to;
      continue;
    }
    i = std::max(j, i + 1);
  }
  return Status::Ok();
}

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

/// SE(3) sub-problem around the HRS path q. On success the block's ends are waypoints of q that are
/// free for the sphere (so R3 pieces can join there).
double polyline_length(const std::vector<Vector3d>& pts, std::size_t from, std::size_t to) {
  double len = 0;
  to = std::min(to, pts.size());
  for (std::size_t i = from + 1; i < to; ++i) len += (pts[i] - pts[i - 1]).norm();
  return len;
}

/// `run_before` / `run_after`: path length available to the neighbouring R3 pieces [m] (to reach
/// the block's entry speed from the previous state, and to stop after it at the goal).
Expected<Se3Block> solve_se3(Context& ctx, const std::vector<Vector3d>& q, double run_before, double run_after,
                             bool blocked_seed) {
  const int n = static_cast<int>(q.size());
  if (n < 2) return Error(ErrorCode::kFailed, "HRS path too short");
  const double r = ctx.vehicle.radius_m;
  const double range = ctx.opts.line_seed_range_m > 0 ? ctx.opts.line_seed_range_m : 2 * r;
  std::vector<LineSeed> seeds;
  {
    StageTimer t(ctx.result.timing_s, "line_seed");
    if (!blocked_seed) seeds = internal::line_seeds(q, ctx.maps.hrm_raw, range, ctx.opts.min_line_seed_m);
    if (blocked_seed) {
      // The last retry when the paper's seeds failed, or found no narrow place (e.g. the path
      // passes near the end of a slot, where the ray away from the nearest cell runs along the
      // slot, and point corridors chained through the gap may overlap too thinly for the body, the
      // paper's Fig. 4): a line seed through the waypoints where the bare sphere does not fit.
      if (auto fb = narrowest_seed(ctx, q, 0, n - 1)) seeds.push_back(*fb);
    } else {
      // Every stretch of the path where the sphere does not fit must lie inside the block: one
      // the paper's seeds miss (e.g. a second wall in a merged segment) gets its own seed.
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
    }
  }
  // The narrow part: from the first to the last narrow waypoint (or the whole path if none).
  int nb = 0, ne = n - 1;
  if (!seeds.empty()) {
    nb = seeds.front().first;
    ne = seeds.back().last;
  } else {
    const auto narrow = internal::narrow_waypoints(q, ctx.maps.hrm_raw, range, nullptr);
    int f = -1, l = -1;
    for (int i = 0; i < n; ++i) {
      if (narrow[i]) {
        if (f < 0) f = i;
        l = i;
      }
    }
    if (f >= 0) {
      nb = f;
      ne = l;
    } else {
      // No narrow place found: the LRM conflict is elsewhere (e.g. a low ceiling); use where the
      // sphere is not free.
      for (int i = 0; i < n; ++i) {
        if (!ctx.sphere_free(q[i])) {
          if (f < 0) f = i;
          l = i;
        }
      }
      if (f >= 0) {
        nb = f;
        ne = l;
      }
    }
  }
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
  {
    StageTimer t(ctx.result.timing_s, "corridor");
    if (!seeds.empty()) {
      int cursor = qb;
      for (const LineSeed& s : seeds) {
        // Index of the waypoint nearest the seed's start and end.
        auto nearest_index = [&](const Vector3d& p, int lo, int hi) {
          int best = lo;
          for (int i = lo; i <= hi; ++i) {
            if ((q[i] - p).squaredNorm() < (q[best] - p).squaredNorm()) best = i;
          }
          return best;
        };
        const int ia = nearest_index(s.a(), cursor, qe);
        const int ib = nearest_index(s.b(), ia, qe);
        const corridor::CorridorOptions co = se3_corridor_options(ctx);
        auto p1 = corridor::point_corridor(s.a(), ctx.maps.points, co);
        auto p2 = corridor::line_corridor(s.a(), s.b(), ctx.maps.points, co);
        auto p3 = corridor::point_corridor(s.b(), ctx.maps.points, co);
        if (!p1 || !p2 || !p3) return Error(ErrorCode::kFailed, "line-seed corridors failed");
        // Lead-in from the block start (or the previous seed) to P1.
        if (!(cursor == qb ? ctx.holds_body(p1->poly, q[cursor]) : p1->poly.contains(q[cursor], -0.02))) {
          std::vector<corridor::Polytope> lead;
          TN_RETURN_IF_ERROR(chain_along(ctx, q, cursor, std::max(cursor, ia - 1), lead));
          polys.insert(polys.end(), lead.begin(), lead.end());
        }
        polys.push_back(p1->poly);
        polys.push_back(p2->poly);
        polys.push_back(p3->poly);
        cursor = std::min(ib + 1, qe);
      }
      if (!ctx.holds_body(polys.back(), q[qe])) {
        std::vector<corridor::Polytope> tail;
        TN_RETURN_IF_ERROR(chain_along(ctx, q, cursor, qe, tail));
        polys.insert(polys.end(), tail.begin(), tail.end());
      }
    } else {
      TN_RETURN_IF_ERROR(chain_along(ctx, q, qb, qe, polys));
    }
  }

  if (log::level() <= log::Level::kDebug) {
    for (const auto& s : seeds)
      log::debug("line seed: a (", s.a().transpose(), ") b (", s.b().transpose(), ") |N| = ", s.count, " idx ", s.first,
                 "..", s.last);
    log::debug("SE(3) block q[", qb, "] = (", q[qb].transpose(), ") .. q[", qe, "] = (", q[qe].transpose(), "), ",
               polys.size(), " corridors");
    for (std::size_t i = 0; i < polys.size(); ++i) {
      const auto ball = corridor::chebyshev_center(polys[i]);
      log::debug(
          "  P", i, ": ", polys[i].num_planes(), " planes, inscribed r = ", ball.radius, " at (",
          ball.center.transpose(), ")",
          i + 1 < polys.size() ? str(", overlap r = ", corridor::overlap_ball_radius(polys[i], polys[i + 1])) : "");
    }
  }
  optim::OptimProblem prob;
  prob.set_vehicle(ctx.vehicle);
  prob.kind = traj::PieceKind::kSE3;
  prob.head.p = q[qb];
  prob.tail.p = q[qe];
  // The free end states are pulled towards a speed the neighbouring R3 pieces can reach and shed
  // with a gentle acceleration over the room they have (v² = 2·a·d), so they stay joinable; the
  // physical speed limit stays the vehicle's.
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
  for (const auto& p : polys) prob.corridors.push_back(to_h(p));
  // Joints between consecutive corridors: the path point deepest inside both (the optimiser's
  // default, the centroid of the overlap, can lie far off the path and lure it into loops).
  std::vector<Vector3d> joints;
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
    joints.push_back(pick);
  }
  auto initial_waypoints = [&](int k) {
    std::vector<Vector3d> knots{q[qb]};
    knots.insert(knots.end(), joints.begin(), joints.end());
    knots.push_back(q[qe]);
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

  // A few solver settings in turn (the penalty method can stall in a poor local minimum): the
  // configured one, then more pieces per corridor with stiffer end regularisation, then one piece.
  // The first feasible result that the verifier accepts wins.
  Se3Block block;
  std::string why;
  const optim::OptimOptions& base = ctx.opts.optim_se3;
  const int k0 = std::max(1, base.default_pieces_per_corridor);
  const std::array<std::pair<int, double>, 3> attempts = {std::pair{k0, 1.0}, std::pair{k0 + 1, 100.0},
                                                          std::pair{std::max(1, k0 - 1), 10.0}};
  bool solved = false;
  for (std::size_t k = 0; k < attempts.size() && !solved; ++k) {
    optim::OptimOptions oo = base;
    oo.default_pieces_per_corridor = attempts[k].first;
    oo.weight_free_end *= attempts[k].second;
    oo.weight_free_end_acc *= attempts[k].second;
    oo.weight_free_end_jerk *= attempts[k].second;
    prob.pieces_per_corridor.assign(polys.size(), attempts[k].first);
    prob.initial_waypoints = initial_waypoints(attempts[k].first);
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
    solved = true;
  }
  if (!solved) return Error(ErrorCode::kFailed, "SE(3) sub-problem: ", why);
  block.head = block.traj.state(0);
  block.tail = block.traj.state(block.traj.duration());
  block.q_begin = qb;
  block.q_end = qe;
  block.head_is_start = head_fixed;
  block.tail_is_goal = tail_fixed;
  return block;
}

/// A few worker threads running queued tasks; the owner pushes tasks while doing other work, then
/// helps drain the queue in finish(). Threads inherit the creating thread's scheduling policy.
class TaskPool {
 public:
  explicit TaskPool(int extra_threads) {
    for (int i = 0; i < extra_threads; ++i) threads_.emplace_back([this] { run(false); });
  }
  ~TaskPool() { finish(); }
  TaskPool(const TaskPool&) = delete;
  TaskPool& operator=(const TaskPool&) = delete;
  void push(std::function<void()> f) {
    {
      std::lock_guard<std::mutex> lock(m_);
      q_.push_back(std::move(f));
    }
    cv_.notify_one();
  }
  /// Runs what is left on the calling thread too, and waits until every task has finished.
  void finish() {
    {
      std::lock_guard<std::mutex> lock(m_);
      closed_ = true;
    }
    cv_.notify_all();
    run(true);
    for (auto& t : threads_) t.join();
    threads_.clear();
  }

 private:
  void run(bool caller) {
    while (true) {
      std::function<void()> f;
      {
        std::unique_lock<std::mutex> lock(m_);
        if (!caller) cv_.wait(lock, [&] { return !q_.empty() || closed_; });
        if (q_.empty()) return;
        f = std::move(q_.front());
        q_.pop_front();
      }
      f();
    }
  }
  std::mutex m_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> q_;
  bool closed_ = false;
  std::vector<std::thread> threads_;
};

/// solve_se3 with the paper's line seeds, then other seed lengths (they move P1 and P3), then a
/// seed through the waypoints where the sphere does not fit.
Expected<Se3Block> solve_se3_with_retries(Context& ctx, const std::vector<Vector3d>& qd, double run_before,
                                          double run_after) {
  const PlannerOptions& opts = ctx.opts;
  auto block = solve_se3(ctx, qd, run_before, run_after, false);
  const double range = opts.line_seed_range_m > 0 ? opts.line_seed_range_m : 2 * ctx.vehicle.radius_m;
  std::vector<LineSeed> seeds0;
  if (!block) {
    StageTimer t(ctx.result.timing_s, "corridor");
    seeds0 = internal::line_seeds(qd, ctx.maps.hrm_raw, range, opts.min_line_seed_m);
  }
  for (const double len : {0.4, 0.9, -1.0}) {
    if (block || len == opts.min_line_seed_m) continue;
    const bool blocked = len < 0;
    if (!blocked) {
      // Only when the other length changes a seed (else the same corridors fail again).
      std::vector<LineSeed> seeds1;
      {
        StageTimer t(ctx.result.timing_s, "corridor");
        seeds1 = internal::line_seeds(qd, ctx.maps.hrm_raw, range, len);
      }
      const bool same = seeds1.size() == seeds0.size() &&
                        std::equal(seeds0.begin(), seeds0.end(), seeds1.begin(), [](const auto& x, const auto& y) {
                          return (x.a() - y.a()).norm() < 1e-6 && (x.b() - y.b()).norm() < 1e-6;
                        });
      if (same) continue;
    }
    PlannerOptions alt = opts;
    if (!blocked) alt.min_line_seed_m = len;
    Context alt_ctx = ctx.with(alt, ctx.result);
    auto retry = solve_se3(alt_ctx, qd, run_before, run_after, blocked);
    if (retry) {
      block = std::move(retry);
    } else {
      block = Status(block.status().code(),
                     block.status().message() +
                         (blocked ? std::string("; with a seed through the sphere-blocked waypoints: ")
                                  : "; with a " + str(len) + " m line seed: ") +
                         retry.status().message());
    }
  }
  return block;
}

/// Length of the global trajectory between two times [m] (sampled).
double path_length(const traj::Trajectory& g, double t0, double t1) {
  if (t1 <= t0) return 0.0;
  const int n = std::max(2, static_cast<int>(std::ceil((t1 - t0) / 0.02)));
  double len = 0;
  Vector3d prev = g.position(t0);
  for (int i = 1; i <= n; ++i) {
    const Vector3d p = g.position(t0 + (t1 - t0) * i / n);
    len += (p - prev).norm();
    prev = p;
  }
  return len;
}

/// Samples the global trajectory between two times every ~step metres (both ends excluded).
void append_samples(const traj::Trajectory& g, double t0, double t1, double step, std::vector<Vector3d>& out) {
  if (t1 <= t0) return;
  const double len = (g.position(t1) - g.position(t0)).norm() + 1e-9;
  const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
  for (int i = 1; i < n; ++i) out.push_back(g.position(t0 + (t1 - t0) * i / n));
}

}  // namespace internal

PlanResult Planner::plan(const map::DualMap& maps, const traj::State& start, const traj::State& goal) {
  Stopwatch total;
  PlanResult result;
  for (const char* k : {"lqmt", "search", "line_seed", "corridor", "shortcut", "se3", "r3", "verify"})
    result.timing_s[k] = 0.0;
  Context ctx{maps, vehicle_, options_, result};
  // Corridor planes are pushed back from every obstacle point by the verifier's margin plus the
  // corridor margin (SE(3): the ellipsoid must stay inside), and by r more for R3 (the sphere).
  // The optimisers accept a result that crosses a face by up to their corridor tolerance: keep that
  // much more, so that an accepted result always passes the verifier's margin.
  ctx.point_margin = options_.verify.safety_margin_m + options_.corridor_margin_m +
                     std::max(options_.optim_se3.corridor_tolerance_m, options_.optim_r3.corridor_tolerance_m);
  ctx.body_clearance = vehicle_.radius_m + options_.verify.safety_margin_m;
  ctx.end_clearance = vehicle_.radius_m + ctx.point_margin +
                      std::max(options_.optim_se3.corridor_margin_m, options_.optim_r3.corridor_margin_m) + 0.02;
  if (options_.method != Method::kMr) {
    internal::plan_baseline(options_.method, ctx, impl_->mr, start, goal);
    result.planning_time_s = total.elapsed_s();
    return result;
  }
  auto fail = [&](const std::string& why) {
    result.ok = false;
    result.reason = why;
    if (result.rejected.empty()) result.rejected = std::move(result.traj);
    result.traj = traj::Trajectory();
    result.planning_time_s = total.elapsed_s();
    return result;
  };

  // 1. Global obstacle-free trajectory and its colliding segments.
  traj::Trajectory global;
  std::vector<Segment> segments;
  {
    StageTimer t(result.timing_s, "lqmt");
    traj::KinematicLimits lim{vehicle_.v_max_mps, vehicle_.a_max_mps2, vehicle_.j_max_mps3};
    traj::LqmtFeasibleOptions lo;
    lo.lqmt = options_.lqmt;
    auto piece = traj::lqmt_feasible(start, goal, lim, lo);
    if (!piece && piece.status().code() == ErrorCode::kFailed) {
      // No duration keeps one polynomial within every limit (e.g. a replan from a state with high
      // acceleration and jerk: short pieces break a_max / j_max, long ones overshoot v_max). The
      // global trajectory only guides the decomposition; the optimisers and the verifier enforce the
      // limits: take the unconstrained LQMT piece.
      piece = traj::lqmt(start, goal, options_.lqmt);
    }
    if (!piece) return fail("global LQMT trajectory: " + piece.status().message());
    global.append(*piece);
    internal::SegmentOptions so;
    so.step_m = 0.5 * maps.hrm.resolution();
    so.pad_m = options_.segment_pad_m;
    segments = internal::colliding_segments(global, maps.lrm, so);
  }

  // 2. MR-search on every segment (each with its own MrSearch, so that an HRS-won segment keeps its
  // suspended LRS for a possible wake-up).
  struct Work {
    SegmentReport rep;
    search::MrSearch* mr = nullptr;
    search::MrDecision dec;
    std::vector<Vector3d> qd;  // HRS path, densified
    double run_before = 0, run_after = 0;
    bool from_start = false, to_goal = false;  // the segment opens at the start / closes at the goal
    Expected<Se3Block> block = Status(ErrorCode::kInternal, "not solved");
    PlanResult scratch;  // the task's own timing and diagnostics (merged afterwards)
  };
  std::vector<Work> work(segments.size());
  // 3. (overlapping 2) The SE(3) sub-problems of HRS-won segments are independent of each other:
  // they are solved by worker threads while the next segments are searched, then by the calling
  // thread too (at most PlannerOptions::se3_threads threads in all). Each result depends only on
  // its own segment, so the plan does not depend on the thread count or timing.
  auto solve_block = [&](Work& w) {
    for (const char* key : {"line_seed", "corridor", "se3", "verify"}) w.scratch.timing_s[key] = 0.0;
    Context wctx = ctx.with(options_, w.scratch);
    wctx.fixed_head = w.from_start ? &start : nullptr;
    wctx.fixed_tail = w.to_goal ? &goal : nullptr;
    w.block = internal::solve_se3_with_retries(wctx, w.qd, w.run_before, w.run_after);
  };
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int nthreads = options_.se3_threads > 0 ? options_.se3_threads : hw;
  Stopwatch se3_wall;
  internal::TaskPool pool(nthreads - 1);
  for (std::size_t si = 0; si < segments.size(); ++si) {
    const Segment& seg = segments[si];
    Work& w = work[si];
    w.rep.s = seg.s;
    w.rep.e = seg.e;
    w.mr = &impl_->for_segment(si, options_.search);
    w.from_start = seg.from_start;
    w.to_goal = seg.to_goal;
    Expected<search::MrDecision> dec = Status(ErrorCode::kInternal, "not searched");
    {
      // A search that exhausts its window may only lack room for the detour: grow the window
      // (×3 per retry) until a search finishes, a budget runs out, or the window is the whole map.
      StageTimer t(result.timing_s, "search");
      search::SearchOptions so = options_.search;
      const double map_extent = maps.bounds.size().maxCoeff();
      for (int attempt = 0;; ++attempt) {
        if (Status st = w.mr->set_options(so); !st.ok()) return fail("search options: " + st.message());
        dec = w.mr->search(maps.hrm, maps.lrm, seg.s, seg.e);
        if (!dec || dec->winner != search::Winner::kNone) break;
        const bool window_bound =
            dec->lrs.reason == search::FailReason::kExhausted || dec->hrs.reason == search::FailReason::kExhausted;
        if (!window_bound || so.window_margin_m >= map_extent || attempt >= 3) break;
        so.window_margin_m = std::min(3.0 * so.window_margin_m, map_extent);
      }
    }
    if (!dec) return fail(str("segment ", si, ": ", dec.status().message()));
    if (dec->winner == search::Winner::kNone) {
      w.rep.decision = "failed";
      w.rep.note = dec->reason;
      for (std::size_t k = 0; k <= si; ++k) result.segments.push_back(work[k].rep);
      return fail(
          str("segment ", si, " (", seg.s.transpose(), ") -> (", seg.e.transpose(), "): no path: ", dec->reason));
    }
    w.dec = std::move(*dec);
    if (w.dec.winner == search::Winner::kHRS) {
      // The HRS path resampled at a quarter HRM cell, so that a thin wall's hole holds several
      // waypoints (the line seed needs at least two narrow ones).
      w.qd = internal::densify(w.dec.path, 0.25 * maps.hrm.resolution());
      // Room for the neighbouring R3 pieces to reach / shed the block's speed: the global
      // trajectory's free stretch before and after this segment.
      const double from = si == 0 ? 0.0 : segments[si - 1].t_end;
      w.run_before = si == 0 && seg.from_start ? 0.0 : internal::path_length(global, from, seg.t_begin);
      const double to = si + 1 < segments.size() ? segments[si + 1].t_begin : global.duration();
      w.run_after = seg.to_goal ? 0.0 : internal::path_length(global, seg.t_end, to);
      pool.push([&, si] { solve_block(work[si]); });
    }
  }

  pool.finish();
  result.se3_wall_s = se3_wall.elapsed_s();
  for (Work& w : work) {
    if (w.dec.winner != search::Winner::kHRS) continue;
    for (const auto& [key, v] : w.scratch.timing_s) result.timing_s[key] += v;
    if (!w.block && !w.scratch.rejected.empty()) result.rejected = w.scratch.rejected;
  }

  // Collect the R3 polylines between the blocks (in flight order); a failed SE(3) sub-problem
  // wakes its segment's suspended LRS for a detour.
  std::vector<std::vector<Vector3d>> chunks(1, std::vector<Vector3d>{start.p});
  std::vector<Se3Block> blocks;
  std::vector<Work*> block_work;  // the segment each block came from
  const double sample_step = 0.5;
  double t_cursor = 0.0;
  for (std::size_t si = 0; si < segments.size(); ++si) {
    const Segment& seg = segments[si];
    Work& w = work[si];
    append_samples(global, t_cursor, seg.t_begin, sample_step, chunks.back());
    if (!seg.from_start) chunks.back().push_back(seg.s);
    if (w.dec.winner == search::Winner::kLRS) {
      w.rep.decision = "R3";
      chunks.back().insert(chunks.back().end(), w.dec.path.begin(), w.dec.path.end());
    } else if (w.block) {
      w.rep.decision = "SE3";
      const auto& q = w.qd;
      chunks.back().insert(chunks.back().end(), q.begin(), q.begin() + w.block->q_begin + 1);
      chunks.emplace_back(q.begin() + w.block->q_end, q.end());
      blocks.push_back(*w.block);
      block_work.push_back(&w);
    } else {
      w.rep.decision = "SE3->R3";
      w.rep.note = w.block.status().message();
      w.rep.hrs_path = w.dec.path;  // for the caller (the receding planner lines up before the gap)
      Expected<std::vector<Vector3d>> lrs = Status(ErrorCode::kInternal, "LRS not resumable");
      {
        StageTimer t(result.timing_s, "search");
        if (w.mr->lrs_resumable()) lrs = w.mr->wake_lrs();
      }
      if (!lrs) {
        for (std::size_t k = 0; k <= si; ++k) result.segments.push_back(work[k].rep);
        return fail(str("segment ", si, ": SE(3) failed (", w.block.status().message(),
                        ") and the woken LRS found no detour (", lrs.status().message(), ")"));
      }
      chunks.back().insert(chunks.back().end(), lrs->begin(), lrs->end());
    }
    if (!seg.to_goal) chunks.back().push_back(seg.e);
    t_cursor = seg.t_end;
  }
  for (const Work& w : work) result.segments.push_back(w.rep);
  append_samples(global, t_cursor, global.duration(), sample_step, chunks.back());
  chunks.back().push_back(goal.p);

  // 4. R3 sub-problems between the SE(3) blocks, with the blocks' end states as boundaries:
  // independent of each other too, solved in parallel like the blocks.
  struct Chunk {
    traj::State head, tail;
    Expected<traj::Trajectory> traj = Status(ErrorCode::kInternal, "not solved");
    PlanResult scratch;
  };
  std::vector<Chunk> r3(chunks.size());
  // No R3 piece before a block that begins at the start state, or after one that ends at the goal.
  auto chunk_empty = [&](std::size_t c) {
    return (c == 0 && !blocks.empty() && blocks.front().head_is_start) ||
           (c == blocks.size() && !blocks.empty() && blocks.back().tail_is_goal);
  };
  auto solve_chunks = [&](const std::vector<std::size_t>& which) {
    internal::TaskPool r3_pool(std::min<int>(nthreads, static_cast<int>(which.size())) - 1);
    for (const std::size_t c : which) {
      if (chunk_empty(c)) {
        r3[c].traj = traj::Trajectory();
        continue;
      }
      r3[c].head = c == 0 ? start : blocks[c - 1].tail;
      r3[c].tail = c == blocks.size() ? goal : blocks[c].head;
      r3[c].scratch = PlanResult();
      log::debug("R3 chunk ", c, ": head v (", r3[c].head.v.transpose(), ") a (", r3[c].head.a.transpose(), ") j (",
                 r3[c].head.j.transpose(), "), tail v (", r3[c].tail.v.transpose(), ") a (", r3[c].tail.a.transpose(),
                 ") j (", r3[c].tail.j.transpose(), "), ", chunks[c].size(), " path points");
      r3_pool.push([&, c] {
        Chunk& ch = r3[c];
        Context cctx = ctx.with(options_, ch.scratch);
        ch.traj = solve_r3(cctx, chunks[c], ch.head, ch.tail);
      });
    }
    r3_pool.finish();
    for (const std::size_t c : which)
      for (const auto& [key, v] : r3[c].scratch.timing_s) result.timing_s[key] += v;
  };
  {
    std::vector<std::size_t> all(chunks.size());
    for (std::size_t c = 0; c < all.size(); ++c) all[c] = c;
    solve_chunks(all);
  }
  // An R3 chunk that cannot join a block's fast end state: solve the neighbouring blocks again with
  // stiff, slower end states (v along the path at half the reference speed, a = j = 0, weighted
  // ×1000), then the chunks next to them.
  {
    std::vector<std::size_t> redo;
    for (std::size_t c = 0; c < chunks.size(); ++c) {
      if (r3[c].traj) continue;
      if (c > 0) redo.push_back(c - 1);
      if (c < blocks.size()) redo.push_back(c);
    }
    std::sort(redo.begin(), redo.end());
    redo.erase(std::unique(redo.begin(), redo.end()), redo.end());
    if (!redo.empty()) {
      PlannerOptions stiff = options_;
      stiff.optim_se3.weight_free_end *= 1000.0;
      stiff.optim_se3.weight_free_end_acc *= 1000.0;
      stiff.optim_se3.weight_free_end_jerk *= 1000.0;
      stiff.run_up_accel_mps2 *= 0.25;  // half the end-speed reference
      std::vector<Expected<Se3Block>> again(redo.size(), Status(ErrorCode::kInternal, "not solved"));
      {
        internal::TaskPool p(std::min<int>(nthreads, static_cast<int>(redo.size())) - 1);
        for (std::size_t k = 0; k < redo.size(); ++k) {
          p.push([&, k] {
            Work& w = *block_work[redo[k]];
            Context wctx = ctx.with(stiff, w.scratch);
            wctx.fixed_head = w.from_start ? &start : nullptr;
            wctx.fixed_tail = w.to_goal ? &goal : nullptr;
            again[k] = internal::solve_se3_with_retries(wctx, w.qd, w.run_before, w.run_after);
            const Se3Block& old_block = blocks[redo[k]];
            if (!again[k] || again[k]->q_begin != old_block.q_begin || again[k]->q_end != old_block.q_end) {
              // Too stiff for this block: a milder setting (×30, the reference speed kept).
              PlannerOptions mild = options_;
              for (double* wgt : {&mild.optim_se3.weight_free_end, &mild.optim_se3.weight_free_end_acc,
                                  &mild.optim_se3.weight_free_end_jerk})
                *wgt *= 30.0;
              Context mctx = wctx.with(mild, w.scratch);
              again[k] = internal::solve_se3_with_retries(mctx, w.qd, w.run_before, w.run_after);
            }
          });
        }
        p.finish();
      }
      std::vector<std::size_t> chunks_again;
      for (std::size_t k = 0; k < redo.size(); ++k) {
        const std::size_t b = redo[k];
        // Only a block with the same ends on the path (the chunks' polylines end there).
        if (!again[k] || again[k]->q_begin != blocks[b].q_begin || again[k]->q_end != blocks[b].q_end) continue;
        log::debug("SE(3) block ", b, " solved again with stiff end states for its R3 neighbours");
        blocks[b] = std::move(*again[k]);
        chunks_again.push_back(b);
        chunks_again.push_back(b + 1);
      }
      std::sort(chunks_again.begin(), chunks_again.end());
      chunks_again.erase(std::unique(chunks_again.begin(), chunks_again.end()), chunks_again.end());
      if (!chunks_again.empty()) solve_chunks(chunks_again);
    }
  }
  traj::Trajectory out;
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    if (!r3[c].traj) {
      if (!r3[c].scratch.rejected.empty()) result.rejected = r3[c].scratch.rejected;
      return fail(str("R3 sub-problem ", c, ": ", r3[c].traj.status().message()));
    }
    out.append(*r3[c].traj);
    if (c < blocks.size()) {
      out.append(blocks[c].traj);
      result.se3_pieces += static_cast<int>(blocks[c].traj.size());
    }
  }

  // 5. The whole trajectory must pass the verifier.
  {
    StageTimer t(result.timing_s, "verify");
    const verify::VerifyReport rep = verify::verify(out, maps.points, vehicle_, options_.verify);
    if (!rep.ok) {
      fail("verifier rejected the trajectory: " + rep.summary());
      result.rejected = std::move(out);
      return result;
    }
  }
  result.ok = true;
  result.traj = std::move(out);
  result.planning_time_s = total.elapsed_s();
  return result;
}

}  // namespace tn::planner
