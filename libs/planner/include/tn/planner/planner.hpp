#pragma once
// The MR-search planner (Ren, Liang et al., ICRA 2023, Sec. IV) behind one call:
//   1. LQMT from start to goal, sampled ≤ half an HRM voxel apart; runs that collide in the
//      inflated LRM become padded, merged segments (s_i, e_i).
//   2. Per segment, HRS and LRS race (tn::search::MrSearch). LRS first → R3 sub-problem.
//      HRS first → candidate SE(3) sub-problem; the LRS is suspended.
//   3. SE(3): a line seed from the HRS path and the raw HRM, three corridors (point seed, line
//      seed, point seed) plus point-seed corridors along the path to LRM-free ends, MINCO with the
//      body ellipsoid R·diag(r, r, h), free end states. Success = converged and verified; else the
//      segment becomes R3 and its LRS is woken.
//   4. R3 between SE(3) pieces: corridors along the collision-free global trajectory and the LRS
//      paths, MINCO with boundary states equal to the neighbouring SE(3) pieces' (C3 overall).
//   5. The whole trajectory is verified; nothing unverified is returned as a success.

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/corridor/corridor.hpp"
#include "tn/corridor/polytope.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/optim/optimizer.hpp"
#include "tn/search/mr_search.hpp"
#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/trajectory.hpp"
#include "tn/verify/verify.hpp"

namespace tn::planner {

enum class Method {
  kMr,   ///< The paper's MR-search pipeline (default).
  kHan,  ///< Baseline after Han et al. 2021: one HRM A* path, corridors along it, SE(3) MINCO over all.
  kR3,   ///< Baseline: sphere model only (LRM search, R3 corridors and MINCO).
};
const char* to_string(Method m);
Expected<Method> parse_method(const std::string& text);

struct PlannerOptions {
  Method method = Method::kMr;
  map::DualMapOptions map;             ///< Resolutions (0 → follow the body) and inflation.
  search::SearchOptions search;        ///< Budgets and mode of the A* searches.
  traj::LqmtOptions lqmt;              ///< Time weight of the global trajectory.
  corridor::CorridorOptions corridor;  ///< Local box and plane limits of every corridor.
  optim::OptimOptions optim_se3;       ///< SE(3) sub-problems.
  optim::OptimOptions optim_r3;        ///< R3 sub-problems.
  verify::VerifierOptions verify;      ///< Safety margin and sampling of the final check.

  double segment_pad_m = 0.5;       ///< Padding of colliding runs into LRM-free space [m], [0, 5].
  double line_seed_range_m = 0.0;   ///< d_c of the line seed [m]; 0 → 2r. [0, 5].
  double min_line_seed_m = 0.3;     ///< Shortest line seed [m], [0, 2].
  double corridor_margin_m = 0.01;  ///< Corridor planes keep verifier margin + this from every point [m], [0, 0.2].
  double nominal_speed_mps = 0.0;   ///< Initial-guess speed [m/s]; 0 → v_max / 2. [0, 30].
  double se3_approach_m = 0.8;      ///< Path kept in the SE(3) block on each side of a narrow place [m], [0, 5].
  double run_up_accel_mps2 = 4.0;  ///< SE(3) end-speed reference: v² = 2·this·(room before/after) [m/s²], (0, 100].
  double max_leg_m = 3.0;          ///< Longest straight leg of an R3 corridor chain [m], (0, 20].
  double timeout_s = 60.0;         ///< Whole-plan safety-net time limit [s], (0, 3600].
  int se3_threads = 0;             ///< Threads solving SE(3) sub-problems in parallel; 0 → one per core. [0, 64].
  bool bounds_set = false;         ///< Map bounds from config (`bounds: {min, max}`) instead of the cloud's box.
  map::Aabb bounds;                ///< [m], ENU.

  /// Reads every key of a planner config map (see config/planner.yaml).
  Status load(const ConfigNode& node);
};

/// Loads and validates a planner config file; errors name the file, line and field.
Expected<PlannerOptions> load_planner_options(const std::string& path);

struct SegmentReport {
  Eigen::Vector3d s = Eigen::Vector3d::Zero(), e = Eigen::Vector3d::Zero();
  std::string decision;                   ///< "R3", "SE3", "SE3->R3" (SE(3) failed, LRS woken), "failed".
  std::string note;                       ///< Why (e.g. the optimiser's summary when SE(3) failed).
  std::vector<Eigen::Vector3d> hrs_path;  ///< The HRS path when its SE(3) sub-problem failed (else empty) [m].
};

struct PlanResult {
  bool ok = false;
  std::string reason;            ///< Why it failed ("" when ok).
  traj::Trajectory traj;         ///< Verified trajectory (empty unless ok).
  traj::Trajectory rejected;     ///< When the final verification failed: what was rejected (diagnostics only).
  double planning_time_s = 0.0;  ///< Wall time of plan() on maps already built.
  /// lqmt, search, corridor, se3, r3, verify [s]: each stage's time summed over the threads that
  /// ran it (the SE(3) sub-problems run in parallel), so they may add up to more than the wall time.
  std::map<std::string, double> timing_s;
  double se3_wall_s = 0.0;  ///< Wall time of the (parallel) SE(3) stage [s].
  std::vector<SegmentReport> segments;
  int se3_pieces = 0;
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
