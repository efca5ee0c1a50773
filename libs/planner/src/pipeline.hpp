#pragma once
// The stages of the MR-search pipeline (planner.hpp) and the building blocks they share with the
// baselines (baselines.cpp). Internal to libs/planner.

#include <Eigen/Core>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "line_seed.hpp"
#include "segments.hpp"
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
  TimeNs deadline_ns = 0;     // steady_now_ns() past which every stage gives up (0: none)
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
    c.deadline_ns = deadline_ns;
    c.fixed_head = fixed_head;
    c.fixed_tail = fixed_tail;
    return c;
  }

  /// Seconds left before the deadline (a large number when there is none; ≤ 0 when expired).
  double remaining_s() const;
  bool expired() const { return remaining_s() <= 0.0; }
  /// The timeout error of a stage.
  Status deadline_error(const char* stage) const;
  /// Optimiser options limited to the time left.
  optim::OptimOptions bounded(const optim::OptimOptions& o) const;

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

/// The corridors a sub-problem's pieces were optimised in, in flight order (for the refinement).
struct CorridorChain {
  std::vector<geometry::Polytope> corridors;
  std::vector<int> pieces;  ///< Pieces per corridor.
  traj::PieceKind kind = traj::PieceKind::kR3;
  std::vector<Eigen::Vector3d> progress;  ///< Per corridor: no-backtrack direction (zero: none), or empty.
};

struct Se3Block {
  CorridorChain chain;
  traj::Trajectory traj;
  traj::State head, tail;
  std::vector<LineSeed> seeds;  ///< The line seeds its corridors were built on (may be empty).
  int q_begin = 0, q_end = 0;   ///< Indices into the HRS path.
  bool head_is_start = false;   ///< Begins at the plan's start state (Context::fixed_head).
  bool tail_is_goal = false;    ///< Ends at the plan's goal state (Context::fixed_tail).
};

/// An R3 chunk's corridors and its optimised pieces; `feasible` false: the optimiser's best
/// (infeasible) attempt, kept as the refinement's initial guess.
struct R3Chunk {
  CorridorChain chain;
  traj::Trajectory traj;
  bool feasible = false;
  std::string why;  ///< Why every rung failed (feasible = false).
};

// ---- helpers ----
/// The polyline resampled so that consecutive points are at most `step` apart (vertices kept).
std::vector<Vector3d> densify(const std::vector<Vector3d>& pts, double step);
/// Drops consecutive near-duplicate points.
std::vector<Vector3d> dedupe(const std::vector<Vector3d>& pts, double tol = 1e-3);
/// Greedy shortcut of `path` with sphere-clear straight legs no longer than max_leg_m.
std::vector<Vector3d> shortcut(const Context& ctx, const std::vector<Vector3d>& path, double max_leg_m);
/// Corridor options for SE(3) corridors (obstacle points as balls of the verifier + corridor margin).
corridor::CorridorOptions se3_corridor_options(const Context& ctx);
/// Point-seed corridors along q[from..to], consecutive ones overlapping.
Status chain_along(Context& ctx, const std::vector<Vector3d>& q, int from, int to,
                   std::vector<corridor::Polytope>& out);
double polyline_length(const std::vector<Vector3d>& pts, std::size_t from = 0, std::size_t to = SIZE_MAX);
/// Length of the global trajectory between two times [m].
double path_length(const traj::Trajectory& g, double t0, double t1);
/// Samples of the global trajectory between two times every ~step metres (ends excluded).
void append_samples(const traj::Trajectory& g, double t0, double t1, double step, std::vector<Vector3d>& out);
/// Seeds (sorted along the path) whose segments overlap along their direction, merged into one.
std::vector<LineSeed> merge_overlapping(const std::vector<LineSeed>& seeds);

// ---- stage 1: decompose ----
struct Decomposition {
  traj::Trajectory global;        ///< The obstacle-free LQMT guide.
  std::vector<Segment> segments;  ///< Its colliding runs, padded and merged, in time order.
};
Expected<Decomposition> decompose(Context& ctx, const traj::State& start, const traj::State& goal);

// ---- stage 2: search (one segment) ----
/// The MR-search race on one segment; a window both searches exhaust is grown
/// (search_window_growth, search_window_retries) before the segment is declared impossible.
Expected<search::MrDecision> search_segment(Context& ctx, search::MrSearch& mr, const Segment& seg);

// ---- stage 3: blocks (one SE(3) sub-problem) ----
/// SE(3) sub-problem around the HRS path q (densified) with the configured seed: `seed_length` < 0
/// takes min_line_seed_m with the paper's seeds; `blocked_seed` seeds through the waypoints where the
/// sphere does not fit. `run_before` / `run_after`: path length available to the neighbouring R3
/// pieces [m]. The solver ladder (se3_attempts) is tried in turn.
Expected<Se3Block> solve_se3(Context& ctx, const std::vector<Vector3d>& q, double run_before, double run_after,
                             double seed_length, bool blocked_seed);
/// solve_se3 with the paper's line seeds, then the other seed lengths, then the sphere-blocked seed.
Expected<Se3Block> solve_se3_with_retries(Context& ctx, const std::vector<Vector3d>& q, double run_before,
                                          double run_after);

// ---- stage 4: chunks (one R3 sub-problem) ----
/// R3 sub-problem along the polyline `path` with both boundary states fixed (the r3_attempts
/// ladder). Errors only when no corridor can be built; an infeasible chunk comes back with
/// feasible = false and its best attempt.
Expected<R3Chunk> solve_r3(Context& ctx, const std::vector<Vector3d>& path, const traj::State& head,
                           const traj::State& tail);

// ---- stage 5: refine ----
struct Refined {
  traj::Trajectory traj;
  std::vector<int> pieces_per_chain;  ///< Pieces of `traj` per chain.
  int frozen_chains = 0;              ///< Chains kept as stitched (the joint problem failed there).
};
/// One MINCO problem over the chains (in flight order) from `guess` (their pieces, concatenated, of
/// one continuous trajectory from start to goal): optim_refine's pieces per corridor, SE(3)
/// constraints on SE(3) chains, R3 on the others. Where it ends infeasible, the offending chain is
/// kept as stitched and the rest refined around it; fails when that does not work either.
Expected<Refined> refine(Context& ctx, const std::vector<const CorridorChain*>& chains, const traj::Trajectory& guess,
                         const traj::State& start, const traj::State& goal);

/// The baselines (baselines.cpp): `ctx.result` is filled like Planner::plan fills it.
void plan_baseline(Method method, Context& ctx, search::MrSearch& mr, const traj::State& start,
                   const traj::State& goal);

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

}  // namespace tn::planner::internal
