#pragma once
// Building blocks of the planning pipeline shared by the MR-search planner (planner.cpp) and the
// baselines (baselines.cpp). Internal to libs/planner.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "tn/core/clock.hpp"
#include "tn/planner/planner.hpp"

namespace tn::planner::internal {

using Eigen::Vector3d;

/// Accumulates the wall time of a stage into a timing map on destruction.
class StageTimer {
 public:
  StageTimer(std::map<std::string, double>& t, const char* key) : t_(t), key_(key) {}
  ~StageTimer() { t_[key_] += sw_.elapsed_s(); }

 private:
  std::map<std::string, double>& t_;
  const char* key_;
  Stopwatch sw_;
};

/// Everything one plan() call needs, so the helpers below stay short.
struct Context {
  const map::DualMap& maps;
  const VehicleConfig& vehicle;
  const PlannerOptions& opts;
  PlanResult& result;
  double body_clearance = 0;  // r + verifier margin: a sphere this big must be free for R3
  double point_margin = 0;    // verifier margin + corridor margin
  double end_clearance = 0;   // r + point_margin + the optimisers' soft margin + 2 cm
  // A segment that opens at the plan's start (closes at its goal): an SE(3) block reaching its first
  // (last) waypoint takes this state there, fixed, and no R3 piece comes before (after) it.
  const traj::State* fixed_head = nullptr;
  const traj::State* fixed_tail = nullptr;

  /// The same margins and fixed end states with other options and another result to fill (a retry
  /// with changed settings, or a task on another thread with its own timing and diagnostics).
  Context with(const PlannerOptions& o, PlanResult& r) const {
    Context c{maps, vehicle, o, r};
    c.body_clearance = body_clearance;
    c.point_margin = point_margin;
    c.end_clearance = end_clearance;
    c.fixed_head = fixed_head;
    c.fixed_tail = fixed_tail;
    return c;
  }

  /// True if a sphere of radius r + margin at p touches no obstacle point (and p is in bounds).
  bool sphere_free(const Vector3d& p) const {
    return maps.bounds.contains(p) && !maps.points.any_within(p, body_clearance);
  }
  /// A joint between an SE(3) block and an R3 chunk: clear of every point by r + all margins.
  bool end_free(const Vector3d& p) const {
    return maps.bounds.contains(p) && !maps.points.any_within(p, end_clearance);
  }
  bool leg_free(const Vector3d& a, const Vector3d& b) const {
    const double step = 0.5 * maps.hrm.resolution();
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
    for (int i = 0; i <= n; ++i) {
      if (!sphere_free(a + (b - a) * (static_cast<double>(i) / n))) return false;
    }
    return true;
  }
  /// True if a body at p (any attitude: a ball of radius r plus the SE(3) optimiser's margin) is
  /// inside the corridor: required at an SE(3) block's fixed end points.
  bool holds_body(const corridor::Polytope& poly, const Vector3d& p) const {
    return poly.max_violation(p) <= -(vehicle.radius_m + opts.optim_se3.corridor_margin_m + 0.01);
  }
  double nominal_speed() const { return opts.nominal_speed_mps > 0 ? opts.nominal_speed_mps : 0.5 * vehicle.v_max_mps; }
};

struct Se3Block {
  traj::Trajectory traj;
  traj::State head, tail;
  int q_begin = 0, q_end = 0;  // indices into the HRS path
  bool head_is_start = false;  // begins at the plan's start state (Context::fixed_head)
  bool tail_is_goal = false;   // ends at the plan's goal state (Context::fixed_tail)
};

/// The polyline resampled so that consecutive points are at most `step` apart (vertices kept).
std::vector<Vector3d> densify(const std::vector<Vector3d>& pts, double step);
/// Drops consecutive near-duplicate points.
std::vector<Vector3d> dedupe(const std::vector<Vector3d>& pts, double tol = 1e-3);
/// Greedy shortcut of `path` with sphere-clear straight legs no longer than max_leg_m.
std::vector<Vector3d> shortcut(const Context& ctx, const std::vector<Vector3d>& path);
/// R3 sub-problem along a polyline with both boundary states fixed.
Expected<traj::Trajectory> solve_r3(Context& ctx, const std::vector<Vector3d>& raw_path, const traj::State& head,
                                    const traj::State& tail);
/// Corridor options for SE(3) corridors (obstacle points as balls of the verifier + corridor margin).
corridor::CorridorOptions se3_corridor_options(const Context& ctx);
/// Point-seed corridors along q[from..to], consecutive ones overlapping.
Status chain_along(Context& ctx, const std::vector<Vector3d>& q, int from, int to,
                   std::vector<corridor::Polytope>& out);
double polyline_length(const std::vector<Vector3d>& pts, std::size_t from = 0, std::size_t to = SIZE_MAX);
/// SE(3) sub-problem around an HRS path (see planner.hpp, step 3). `blocked_seed`: skip the
/// paper's line seeds and seed through the waypoints where the sphere does not fit (the fallback
/// used anyway when the paper's method finds no narrow place).
Expected<Se3Block> solve_se3(Context& ctx, const std::vector<Vector3d>& q, double run_before, double run_after,
                             bool blocked_seed = false);
/// solve_se3 and its retries (other line-seed lengths, then the sphere-blocked seed).
Expected<Se3Block> solve_se3_with_retries(Context& ctx, const std::vector<Vector3d>& q, double run_before,
                                          double run_after);
/// Length of the global trajectory between two times [m].
double path_length(const traj::Trajectory& g, double t0, double t1);
/// Samples of the global trajectory between two times every ~step metres (ends excluded).
void append_samples(const traj::Trajectory& g, double t0, double t1, double step, std::vector<Vector3d>& out);

/// The baselines (baselines.cpp): `ctx.result` is filled like Planner::plan fills it.
void plan_baseline(Method method, Context& ctx, search::MrSearch& mr, const traj::State& start,
                   const traj::State& goal);

}  // namespace tn::planner::internal
