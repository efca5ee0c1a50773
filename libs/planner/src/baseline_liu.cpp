// Liu et al., "Search-based Motion Planning for Aggressive Flight in SE(3)", RA-L 2018, after their
// public code (github.com/sikang/mpl_ros: mpl_test_node/src/ellipsoid_planner_node.cpp and its
// launch file, mpl_external_planner/include/mpl_external_planner/ellipsoid_planner/*.h). Our own
// code after reading theirs; settings and their sources in tn/planner/baselines.hpp and
// config/baselines.yaml.
//   * Lattice: from a state, every constant input of the control set U (num levels each side of 0
//     per axis, up to u_max) applied for dt gives a primitive; 2D: inputs in the plane through the
//     start (z input 0), 3D: z inputs up to u_max_z.
//   * A* (weighted by epsilon, as Liu runs it) over the lattice, edge cost ∫|u|² dt + w·dt, heuristic
//     w · (minimum time at v_max) = w · max_i |goal_i − p_i| / v_max (admissible).
//   * Every primitive is checked along its length (the verifier's step and margin) for the vehicle's
//     limits and for the body ellipsoid R·diag(r, r, h) under the flatness attitude z_b ∝ a + g e3
//     against the obstacle cloud (ellipsoid_util.h isFree; theirs samples coarser).
//   * Goal region (tolerances on position and speed); from there a closing polynomial to rest at the
//     goal, checked the same way (Liu's plan ends in the region).
//   * 2D first (the paper's Office and maze runs), the full 3D lattice behind a node budget when
//     the 2D search fails. Success: our verifier.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <queue>
#include <unordered_map>

#include "baselines_internal.hpp"
#include "tn/core/log.hpp"
#include "tn/trajectory/flatness.hpp"

namespace tn::planner::internal {

namespace {

struct LatticeState {
  Vector3d p = Vector3d::Zero(), v = Vector3d::Zero(), a = Vector3d::Zero(), j = Vector3d::Zero();
};

/// An SE(3) piece of duration T leaving s: p, v and a/2 as its first coefficients, the rest zero.
traj::Piece piece_from(const LatticeState& s, double T) {
  traj::Piece pc;
  pc.duration = T;
  pc.kind = traj::PieceKind::kSE3;
  pc.coeffs.col(0) = s.p;
  pc.coeffs.col(1) = s.v;
  pc.coeffs.col(2) = 0.5 * s.a;
  return pc;
}

/// The primitive of constant input u over dt from s: u is the jerk (order 3) or the snap (order 4).
traj::Piece primitive(const LatticeState& s, const Vector3d& u, double dt, int order) {
  traj::Piece pc = piece_from(s, dt);
  if (order == 3) {
    pc.coeffs.col(3) = u / 6.0;
  } else {
    pc.coeffs.col(3) = s.j / 6.0;
    pc.coeffs.col(4) = u / 24.0;
  }
  return pc;
}

/// The verifier's body and limits, for checking primitives while searching.
class BodyCheck {
 public:
  BodyCheck(const Context& ctx, double step_m)
      : ctx_(ctx),
        m_(ctx.opts.verify.safety_margin_m),
        r_(ctx.vehicle.radius_m + m_),
        h_(ctx.vehicle.half_height_m + m_),
        dt_(step_m / ctx.vehicle.v_max_mps),
        slack_(1.0 - ctx.opts.verify.limit_rel_tol) {}

  /// Limits and collision along the piece (both ends included).
  bool piece_ok(const traj::Piece& pc) {
    const int n = std::max(2, static_cast<int>(std::ceil(pc.duration / dt_)));
    for (int k = 0; k <= n; ++k) {
      const traj::State s = pc.state(pc.duration * k / n);
      if (!limits_ok(s) || !free(s.p, s.a)) return false;
    }
    return true;
  }

 private:
  bool limits_ok(const traj::State& s) const {
    const VehicleConfig& vc = ctx_.vehicle;
    if (s.v.norm() > vc.v_max_mps * slack_ || s.a.norm() > vc.a_max_mps2 * slack_ ||
        s.j.norm() > vc.j_max_mps3 * slack_)
      return false;
    const Vector3d f = s.a + kGravity * Vector3d::UnitZ();
    const double thrust = f.norm();
    if (thrust < vc.thrust_min_mps2 / slack_ || thrust > vc.thrust_max_mps2 * slack_) return false;
    const Vector3d z = f / thrust;
    if (std::acos(std::clamp(z.z(), -1.0, 1.0)) > vc.tilt_max_deg * M_PI / 180.0 * slack_) return false;
    // Tilt rate |ż_b| = |(I − z zᵀ) j| / |f| (the verifier's body-rate measure).
    const double rate = (s.j - z * z.dot(s.j)).norm() / thrust;
    return rate <= vc.body_rate_max_radps * slack_;
  }
  bool free(const Vector3d& p, const Vector3d& a) {
    const map::Aabb& b = ctx_.maps.bounds;
    if ((p.array() < b.min.array()).any() || (p.array() > b.max.array()).any()) return false;
    std::uint32_t idx = 0;
    double d = 0;
    if (!ctx_.maps.points.nearest(p, r_, idx, d)) return true;
    if (d < h_) return false;
    const Vector3d z = traj::thrust_axis(a);
    ctx_.maps.points.radius_query(p, r_, near_);
    const auto& pts = ctx_.maps.points.points();
    for (std::uint32_t i : near_) {
      const Vector3d q = pts[i] - p;
      const double dz = q.dot(z);
      const double perp2 = q.squaredNorm() - dz * dz;
      if (perp2 / (r_ * r_) + dz * dz / (h_ * h_) < 1.0) return false;
    }
    return true;
  }

  const Context& ctx_;
  double m_, r_, h_, dt_, slack_;
  std::vector<std::uint32_t> near_;
};

/// The degree-7 piece from state s to state e over T (p, v, a, j matched at both ends).
traj::Piece hermite7(const LatticeState& s, const LatticeState& e, double T) {
  traj::Piece pc = piece_from(s, T);
  pc.coeffs.col(3) = s.j / 6.0;
  // Rows: p, v, a, j at T from c4..c7; right-hand side: the end state minus the known terms.
  Eigen::Matrix4d M;
  for (int d = 0; d < 4; ++d) {
    for (int k = 4; k <= 7; ++k) {
      double f = 1.0;
      for (int m = 0; m < d; ++m) f *= static_cast<double>(k - m);
      M(d, k - 4) = f * std::pow(T, k - d);
    }
  }
  const Eigen::PartialPivLU<Eigen::Matrix4d> lu(M);
  for (int ax = 0; ax < 3; ++ax) {
    Eigen::Vector4d rhs;
    for (int d = 0; d < 4; ++d) {
      double known = 0.0;
      for (int k = d; k <= 3; ++k) {
        double f = 1.0;
        for (int m = 0; m < d; ++m) f *= static_cast<double>(k - m);
        known += f * pc.coeffs(ax, k) * std::pow(T, k - d);
      }
      const Vector3d* end[] = {&e.p, &e.v, &e.a, &e.j};
      rhs(d) = (*end[d])(ax)-known;
    }
    const Eigen::Vector4d c = lu.solve(rhs);
    for (int k = 0; k < 4; ++k) pc.coeffs(ax, 4 + k) = c(k);
  }
  return pc;
}

/// The degree-7 piece from state s to rest at g over T.
traj::Piece closing(const LatticeState& s, const Vector3d& g, double T) {
  LatticeState e;
  e.p = g;
  return hermite7(s, e, T);
}

/// The shortest closing piece of a geometric ladder of durations that passes `check`.
std::optional<traj::Piece> close_to_goal(BodyCheck& check, const LatticeState& s, const Vector3d& g, double dt,
                                         double vmax, double max_s) {
  for (double T = std::max(dt, 1.5 * (g - s.p).norm() / vmax); T <= max_s; T *= 1.25) {
    traj::Piece last = closing(s, g, T);
    if (check.piece_ok(last)) return last;
  }
  return std::nullopt;
}

struct Node {
  LatticeState s;
  double g = 0;
  int parent = -1;
  Vector3d u = Vector3d::Zero();
  bool closed = false;
};

using Key = std::array<std::int64_t, 12>;
struct KeyHash {
  std::size_t operator()(const Key& k) const {
    std::size_t h = 1469598103934665603ull;
    for (std::int64_t v : k) h = (h ^ static_cast<std::size_t>(v)) * 1099511628211ull;
    return h;
  }
};
Key key_of(const LatticeState& s) {
  Key k;
  const Vector3d* parts[] = {&s.p, &s.v, &s.a, &s.j};
  for (int i = 0; i < 4; ++i)
    for (int ax = 0; ax < 3; ++ax) k[3 * i + ax] = std::llround((*parts[i])(ax)*1e5);
  return k;
}

struct SearchOutcome {
  bool found = false;
  traj::Trajectory traj;
  std::int64_t expanded = 0;
  std::string why;
};

SearchOutcome lattice_search(Context& ctx, const traj::State& start, const traj::State& goal, bool use_3d,
                             std::int64_t budget) {
  const LiuOptions& lo = ctx.opts.baselines.liu;
  const int order = lo.control == "snap" ? 4 : 3;
  std::vector<Vector3d> U;
  for (int ix = -lo.levels; ix <= lo.levels; ++ix)
    for (int iy = -lo.levels; iy <= lo.levels; ++iy)
      for (int iz = use_3d ? -lo.levels : 0; iz <= (use_3d ? lo.levels : 0); ++iz)
        U.emplace_back(lo.u_max * ix / lo.levels, lo.u_max * iy / lo.levels, lo.u_max_z * iz / lo.levels);
  BodyCheck check(ctx, lo.check_step_m);
  const double vmax = ctx.vehicle.v_max_mps;
  // Minimum-time heuristic after mpl's env_base get_heur: the smaller of w·(time at v_max) and the
  // LQMT cost min_T w·T + (12|dp|² − 12 (v0 + v1)·dp·T + 4 (|v0|² + v0·v1 + |v1|²) T²) / T³ of the
  // double integrator to rest (v1 = 0) at the goal, both lower bounds of the remaining time cost.
  auto heuristic = [&](const Vector3d& p, const Vector3d& v0) {
    const Vector3d dp = goal.p - p;
    const double t_min = dp.cwiseAbs().maxCoeff() / vmax;
    double best = std::numeric_limits<double>::infinity();
    for (double T = std::max(1e-3, t_min); T < t_min + 20.0; T += 0.05) {
      const double J =
          lo.w * T + (12 * dp.squaredNorm() - 12 * v0.dot(dp) * T + 4 * v0.squaredNorm() * T * T) / (T * T * T);
      if (J > best) break;
      best = J;
    }
    return std::max(lo.w * t_min, std::min(best, lo.w * (t_min + 20.0)));
  };

  std::vector<Node> nodes;
  std::unordered_map<Key, int, KeyHash> index;
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  Node n0;
  n0.s.p = start.p;
  n0.s.v = start.v;
  n0.s.a = start.a;
  if (order == 4) n0.s.j = start.j;
  nodes.push_back(n0);
  index[key_of(n0.s)] = 0;
  open.push({lo.epsilon * heuristic(start.p, start.v), 0});
  SearchOutcome out;
  while (!open.empty()) {
    const int cur = open.top().second;
    open.pop();
    if (nodes[cur].closed) continue;
    nodes[cur].closed = true;
    if (++out.expanded > budget) {
      out.why = str("node budget (", budget, " expansions) exhausted");
      return out;
    }
    if ((out.expanded & 63) == 0 && ctx.expired()) {
      out.why = ctx.deadline_error("Liu lattice search").message();
      return out;
    }
    const LatticeState s = nodes[cur].s;
    // Goal region, then the closing piece to rest at the goal (its duration: the shortest of a
    // geometric ladder that passes the checks).
    if ((s.p - goal.p).norm() <= lo.goal_tolerance_m && s.v.norm() <= lo.goal_speed_tolerance_mps) {
      if (auto last = close_to_goal(check, s, goal.p, lo.dt_s, vmax, lo.max_closing_s)) {
        std::vector<int> chain;  // lattice nodes from the start to here
        for (int k = cur; k >= 0; k = nodes[k].parent) chain.push_back(k);
        std::reverse(chain.begin(), chain.end());
        out.found = true;
        if (order == 3 && lo.smooth_jerk && chain.size() > 1) {
          // Jerk-continuous version for the verifier: each primitive becomes the degree-7 piece
          // between its end states (p, v, a exact), the jerk at a junction the mean of the inputs
          // on either side; re-checked like the primitives.
          std::vector<LatticeState> J;
          for (std::size_t i = 0; i < chain.size(); ++i) {
            LatticeState x = nodes[chain[i]].s;
            const Vector3d before = i == 0 ? Vector3d(start.j) : nodes[chain[i]].u;
            const Vector3d after = i + 1 < chain.size() ? nodes[chain[i + 1]].u : Vector3d::Zero();
            x.j = i == 0 ? Vector3d(start.j) : 0.5 * (before + after);
            J.push_back(x);
          }
          traj::Trajectory smooth;
          bool ok = true;
          for (std::size_t i = 0; ok && i + 1 < J.size(); ++i) {
            const traj::Piece pc = hermite7(J[i], J[i + 1], lo.dt_s);
            ok = check.piece_ok(pc);
            smooth.append(pc);
          }
          auto tail = ok ? close_to_goal(check, J.back(), goal.p, lo.dt_s, vmax, lo.max_closing_s) : std::nullopt;
          if (tail) {
            smooth.append(*tail);
            out.traj = std::move(smooth);
            return out;
          }
          out.why = "the jerk-continuous version of the lattice path failed the checks; ";
        }
        for (std::size_t i = 1; i < chain.size(); ++i)
          out.traj.append(primitive(nodes[chain[i - 1]].s, nodes[chain[i]].u, lo.dt_s, order));
        out.traj.append(*last);
        return out;
      }
    }
    for (const Vector3d& u : U) {
      const traj::Piece pc = primitive(s, u, lo.dt_s, order);
      LatticeState t;
      t.p = pc.position(lo.dt_s);
      t.v = pc.velocity(lo.dt_s);
      t.a = pc.acceleration(lo.dt_s);
      if (order == 4) t.j = pc.jerk(lo.dt_s);
      const double g = nodes[cur].g + (u.squaredNorm() + lo.w) * lo.dt_s;
      const Key k = key_of(t);
      auto it = index.find(k);
      if (it != index.end() && (nodes[it->second].closed || nodes[it->second].g <= g)) continue;
      if (!check.piece_ok(pc)) continue;
      int id;
      if (it == index.end()) {
        id = static_cast<int>(nodes.size());
        nodes.push_back(Node{});
        index.emplace(k, id);
      } else {
        id = it->second;
      }
      nodes[id].s = t;
      nodes[id].g = g;
      nodes[id].parent = cur;
      nodes[id].u = u;
      open.push({g + lo.epsilon * heuristic(t.p, t.v), id});
    }
  }
  out.why = str("lattice exhausted after ", out.expanded, " expansions");
  return out;
}

}  // namespace

void plan_liu(Context& ctx, const traj::State& start, const traj::State& goal) {
  const LiuOptions& lo = ctx.opts.baselines.liu;
  std::string why;
  for (const bool use_3d : {false, true}) {
    if (use_3d && !lo.use_3d_fallback) break;
    if (!use_3d && std::fabs(goal.p.z() - start.p.z()) > lo.goal_tolerance_m) {
      why = "2D: the goal is off the start's plane; ";
      continue;
    }
    SearchOutcome o;
    {
      StageTimer t(ctx.result.timing_s, "search");
      const int b = use_3d ? lo.max_expansions_3d : lo.max_expansions_2d;
      o = lattice_search(ctx, start, goal, use_3d, b > 0 ? b : std::numeric_limits<std::int64_t>::max());
    }
    const char* dim = use_3d ? "3D" : "2D";
    if (!o.found) {
      why += str(dim, ": ", o.why, "; ");
      if (ctx.expired()) break;
      continue;
    }
    ctx.result.segments.push_back(SegmentReport{
        start.p, goal.p, "SE3", str(dim, " lattice, ", o.expanded, " expansions, ", o.traj.size(), " pieces"), {}});
    finish(ctx, o.traj);
    if (!ctx.result.ok) {
      ctx.result.segments.back().decision = "failed";
      ctx.result.reason = str("Liu (", dim, "): ", ctx.result.reason);
    }
    return;
  }
  fail(ctx, "Liu: no plan: " + why);
}

}  // namespace tn::planner::internal
