#pragma once
// The MR-search planner (Ren, Liang et al., ICRA 2023, Sec. IV) as a pipeline of stages; data moves
// one way, each stage takes the previous one's output and its own options:
//   1. decompose  LQMT from start to goal, sampled ≤ half an HRM voxel apart; runs that collide in
//                 the inflated LRM become padded, merged segments (s_i, e_i) whose ends lie in free
//                 space of both inflated maps.
//   2. search     per segment, HRS and LRS race (tn::search::MrSearch). LRS first → R3 sub-problem.
//                 HRS first → candidate SE(3) sub-problem; the LRS is suspended.
//   3. blocks     SE(3): line seeds from the HRS path and the raw HRM (overlapping seeds merged),
//                 three corridors per seed (point, line, point) plus point-seed corridors along the
//                 path to sphere-free ends, MINCO with the body ellipsoid R·diag(r, r, h). A seed
//                 whose corridors do not overlap is re-seeded (other lengths, the sphere-blocked
//                 seed). Success = feasible and verified; else the segment's LRS is woken.
//   4. chunks     R3 between SE(3) blocks: corridors along the collision-free global trajectory and
//                 the LRS paths, MINCO with boundary states equal to the neighbouring blocks' (C3).
//   5. refine     the one repair stage: one MINCO problem over every corridor of the stitched
//                 trajectory (SE(3) constraints on the blocks' corridors, R3 on the chunks'), junction
//                 positions and states free, warm-started from the stitched pieces. It makes the
//                 trajectory time-efficient (no block end fixed on the HRS path, no end state pulled
//                 towards rest) and joins a chunk that could not meet a block's end state.
//   6. verify     the refined trajectory, else the stitched one, must pass the verifier; nothing
//                 unverified is returned as a success.
// Every stage honours PlannerOptions::timeout_s as a deadline of the whole plan.

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "tn/core/config.hpp"
#include "tn/core/fields.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/corridor/corridor.hpp"
#include "tn/corridor/polytope.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/optim/optimizer.hpp"
#include "tn/planner/baselines.hpp"
#include "tn/search/mr_search.hpp"
#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/trajectory.hpp"
#include "tn/verify/verify.hpp"

namespace tn::planner {

enum class Method {
  kMr,   ///< The paper's MR-search pipeline (default).
  kHan,  ///< Baseline after Han et al. 2021: one HRM A* path, corridors along it, SE(3) MINCO over all.
  kR3,   ///< Baseline: sphere model only (LRM search, R3 corridors and MINCO).
  kLiu,  ///< Baseline after Liu et al. 2018: motion-primitive lattice A* with the body ellipsoid.
};
const char* to_string(Method m);
Expected<Method> parse_method(const std::string& text);

/// One rung of the SE(3) solver ladder: tried in turn until one gives a feasible, verified block.
struct Se3Attempt {
  int pieces_per_corridor = 2;    ///< [1, 8].
  double end_weight_scale = 1.0;  ///< Multiplies the free-end regularisation weights, [1e-3, 1e6].
  template <typename Fields>
  void fields(Fields& f) {
    f("pieces", pieces_per_corridor, Range::Closed(1, 8), "", "MINCO pieces per corridor");
    f("end_weight_scale", end_weight_scale, Range::Closed(1e-3, 1e6), "",
      "multiplies the free-end regularisation weights");
  }
};

/// One rung of the R3 chunk ladder.
struct R3Attempt {
  double max_leg_m = 3.0;  ///< Longest straight leg of the corridor chain [m], (0, 20].
  int pieces_per_leg = 1;  ///< [1, 8].
  template <typename Fields>
  void fields(Fields& f) {
    f("max_leg", max_leg_m, Range::OpenClosed(0, 20), "m", "longest straight leg of the corridor chain");
    f("pieces", pieces_per_leg, Range::Closed(1, 8), "", "MINCO pieces per leg");
  }
};

struct PlannerOptions {
  Method method = Method::kMr;
  map::DualMapOptions map;             ///< Resolutions (0 → follow the body) and inflation.
  search::SearchOptions search;        ///< Budgets and mode of the A* searches.
  traj::LqmtOptions lqmt;              ///< Time weight of the global trajectory.
  corridor::CorridorOptions corridor;  ///< Local box and plane limits of every corridor.
  optim::OptimOptions optim_se3;       ///< SE(3) sub-problems (blocks).
  optim::OptimOptions optim_r3;        ///< R3 sub-problems (chunks).
  optim::OptimOptions optim_refine;    ///< The joint refinement (its pieces_per_corridor too).
  verify::VerifierOptions verify;      ///< Safety margin and sampling of the final check.

  // --- decompose
  double segment_pad_m = 0.5;  ///< Padding of colliding runs into LRM-free space [m], [0, 5].
  // --- search
  int search_window_retries = 3;      ///< A window the searches exhaust is grown this often, [0, 10].
  double search_window_growth = 3.0;  ///< ... by this factor each time, [1, 100].
  /// Both searches still exhaust their grown window (a gap that the one-cell inflation of the HRM
  /// closes: a tilted 0.37 m gap's staircase of cells): search once more on the raw HRM. The SE(3)
  /// corridors, optimiser and verifier work on the raw map and the cloud, so the body's fit is still
  /// checked exactly; the inflation only guides the search. Our extension of the paper's search.
  bool search_raw_fallback = true;
  /// The global LQMT guide starts with the start state's derivatives up to this order: 3 = v, a
  /// and j (the paper's), 2 = v and a, 1 = v only. [-], [1, 3].
  int guide_start_order = 3;
  // --- blocks (SE(3))
  double line_seed_range_m = 0.0;   ///< d_c of the line seed [m]; 0 → 2r. [0, 5].
  double min_line_seed_m = 0.3;     ///< Shortest line seed [m], [0, 2].
  double corridor_margin_m = 0.01;  ///< Corridor planes keep verifier margin + this from every point [m], [0, 0.2].
  double nominal_speed_mps = 0.0;   ///< Initial-guess speed [m/s]; 0 → v_max / 2. [0, 30].
  double se3_approach_m = 0.8;      ///< Path kept in the SE(3) block on each side of a narrow place [m], [0, 5].
  double run_up_accel_mps2 = 4.0;  ///< SE(3) end-speed reference: v² = 2·this·(room before/after) [m/s²], (0, 100].
  /// No wind-up loops: a block's corridors forbid backward motion along their line seed's direction
  /// (optim weights.progress) where the HRS path through the block backtracks along it by at most
  /// progress_tolerance_m [m], [0, 1].
  bool block_progress = true;
  double progress_tolerance_m = 0.05;
  /// The solver ladder of a block (1 to 8 rungs).
  std::vector<Se3Attempt> se3_attempts = {{2, 1.0}, {3, 100.0}, {1, 10.0}};
  /// When every rung failed with the paper's seeds: the same ladder with these other line-seed
  /// lengths [m] (each in [0.05, 5], at most 8), then with the seed through the waypoints where the
  /// sphere does not fit (se3_blocked_seed).
  std::vector<double> se3_seed_lengths = {0.4, 0.9};
  bool se3_blocked_seed = true;
  int se3_threads = 0;  ///< Threads solving SE(3) sub-problems in parallel; 0 → one per core. [0, 64].
  // --- chunks (R3)
  /// The solver ladder of a chunk (1 to 8 rungs).
  std::vector<R3Attempt> r3_attempts = {{3.0, 1}, {3.0, 2}, {1.0, 1}};
  double max_leg_m = 3.0;  ///< Longest straight leg of the baselines' corridor chains [m], (0, 20].
  /// Han's and Liu's settings: `baselines: FILE` (tn/planner/baselines.hpp, config/baselines.yaml).
  BaselineOptions baselines;
  // --- refine
  bool refine = true;  ///< Run the joint refinement (off: the stitched trajectory is the result).
  // --- whole plan
  double timeout_s = 60.0;  ///< Deadline of one plan [s], (0, 3600]; every stage honours it.
  bool bounds_set = false;  ///< Map bounds from config (`bounds: {min, max}`) instead of the cloud's box.
  map::Aabb bounds;         ///< [m], ENU.

  /// The one list of the keys of config/planner.yaml (tn/core/fields.hpp): load(), validate() and
  /// `tn config show planner` derive from it; `bounds` is read by load() itself.
  template <typename Fields>
  void fields(Fields& f) {
    f.choice("method", method,
             {{"mr", Method::kMr}, {"han", Method::kHan}, {"r3", Method::kR3}, {"liu", Method::kLiu}},
             "mr: the paper's MR-search; han, r3, liu: the baselines");
    f.group("map", map);
    f.group("search", search);
    f.group("corridor", corridor);
    f.group("optim_se3", optim_se3);
    f.group("optim_r3", optim_r3);
    f.group("optim_refine", optim_refine);
    f.group("verify", verify);
    f("lqmt.rho", lqmt.rho, Range::OpenClosed(0, 1e12), "m^2/s^8", "time weight of the global LQMT trajectory");
    f("segment_pad", segment_pad_m, Range::Closed(0, 5), "m", "padding of colliding runs into LRM-free space");
    f("search_window_retries", search_window_retries, Range::Closed(0, 10), "",
      "a window the searches exhaust is grown this often");
    f("search_window_growth", search_window_growth, Range::Closed(1, 100), "", "... by this factor each time");
    f("search_raw_fallback", search_raw_fallback,
      "both searches still exhaust the grown window: search once more on the raw (uninflated) HRM");
    f("guide_start_order", guide_start_order, Range::Closed(1, 3), "",
      "the LQMT guide starts with the start's derivatives up to this order (3: v, a, j; 2: v, a; 1: v)");
    f("line_seed_range", line_seed_range_m, Range::Closed(0, 5), "m", "d_c of the line seed; 0: 2r");
    f("min_line_seed", min_line_seed_m, Range::Closed(0, 2), "m", "shortest line seed");
    f("corridor_margin", corridor_margin_m, Range::Closed(0, 0.2), "m",
      "corridor planes keep the verifier margin + this from every point");
    f("nominal_speed", nominal_speed_mps, Range::Closed(0, 30), "m/s", "initial-guess speed; 0: v_max / 2");
    f("max_leg", max_leg_m, Range::OpenClosed(0, 20), "m", "longest straight leg of the baselines' corridor chains");
    f("se3_approach", se3_approach_m, Range::Closed(0, 5), "m",
      "path kept in an SE(3) block on each side of a narrow place");
    f("run_up_accel", run_up_accel_mps2, Range::OpenClosed(0, 100), "m/s^2",
      "SE(3) end-speed reference: v^2 = 2 * this * room");
    f("timeout", timeout_s, Range::OpenClosed(0, 3600), "s", "deadline of one plan; every stage honours it");
    f("se3_threads", se3_threads, Range::Closed(0, 64), "", "threads solving SE(3) sub-problems; 0: one per core");
    f("se3_seed_lengths", se3_seed_lengths, Range::Closed(0.05, 5), "m", 8,
      "other line-seed lengths tried when every rung failed");
    f("se3_blocked_seed", se3_blocked_seed, "then a seed through the waypoints where the sphere does not fit");
    f("refine", refine, "run the joint refinement (off: the stitched trajectory is the plan)");
    f("block_progress", block_progress, "forbid backward motion along a block's line seed (no wind-up loops)");
    f("progress_tolerance", progress_tolerance_m, Range::Closed(0, 1), "m",
      "where the HRS path backtracks by at most this");
    f.list("se3_attempts", se3_attempts, 1, 8, "the solver ladder of an SE(3) block");
    f.list("r3_attempts", r3_attempts, 1, 8, "the solver ladder of an R3 chunk");
    f.note({"bounds.min, bounds.max", "[x, y, z]", "m", "unset", "each in [-1e5, 1e5], max > min",
            "map bounds instead of the cloud's box"});
  }
  /// Reads every key of a planner config map (see config/planner.yaml), then validate().
  Status load(const ConfigNode& node);
  /// Checks every bound (also of the nested options); the message names the field.
  Status validate() const;
};

/// Loads and validates a planner config file; errors name the file, line and field.
Expected<PlannerOptions> load_planner_options(const std::string& path);

struct SegmentReport {
  Eigen::Vector3d s = Eigen::Vector3d::Zero(), e = Eigen::Vector3d::Zero();
  std::string decision;                   ///< "R3", "SE3", "SE3->R3" (SE(3) failed, LRS woken), "failed".
  std::string note;                       ///< Why (e.g. the optimiser's summary when SE(3) failed).
  std::vector<Eigen::Vector3d> hrs_path;  ///< The HRS path when its SE(3) sub-problem failed (else empty) [m].
};

/// An SE(3) block of the returned trajectory: where it is and which way it goes through its gaps.
struct BlockReport {
  double t_begin = 0.0, t_end = 0.0;  ///< Times of its first and last SE(3) piece on the trajectory [s].
  /// Its line seeds' directions (unit, along the travel) and midpoints [m], in flight order.
  std::vector<Eigen::Vector3d> seed_directions, seed_midpoints;
};

struct PlanResult {
  bool ok = false;
  Status status;                 ///< OK, or why the plan failed (status.message() == reason).
  std::string failed_stage;      ///< decompose, search, blocks, chunks, refine, verify ("" when ok).
  std::string reason;            ///< Why it failed ("" when ok).
  traj::Trajectory traj;         ///< Verified trajectory (empty unless ok).
  traj::Trajectory rejected;     ///< When the final verification failed: what was rejected (diagnostics only).
  double planning_time_s = 0.0;  ///< Wall time of plan() on maps already built.
  /// lqmt, search, line_seed, corridor, shortcut, se3, r3, refine, verify [s]: each stage's time
  /// summed over the threads that ran it (the SE(3) sub-problems run in parallel), so they may add
  /// up to more than the wall time.
  std::map<std::string, double> timing_s;
  double se3_wall_s = 0.0;  ///< Wall time of the (parallel) SE(3) stage [s].
  std::vector<SegmentReport> segments;
  std::vector<BlockReport> blocks;   ///< The SE(3) blocks of `traj` (ok only).
  int se3_pieces = 0;                ///< SE(3) pieces of `traj`.
  bool refined = false;              ///< `traj` is the refined trajectory (else the stitched one).
  double stitched_duration_s = 0.0;  ///< Duration of the stitched trajectory before refinement [s] (0: none).
  std::string refine_note;           ///< Why the refined trajectory was not used (empty: it was, or refine is off).
};

/// A planner keeps its search and optimiser workspaces between calls (no re-allocation).
class Planner {
 public:
  Planner(const VehicleConfig& vehicle, const PlannerOptions& options);
  ~Planner();
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;

  /// Plans from `start` to `goal` (full states; rest-to-rest for `tn plan`) on `maps`.
  PlanResult plan(const map::DualMap& maps, const traj::State& start, const traj::State& goal);

  const VehicleConfig& vehicle() const { return vehicle_; }
  const PlannerOptions& options() const { return options_; }

 private:
  struct Impl;
  VehicleConfig vehicle_;
  PlannerOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tn::planner
