#pragma once
// Options of the comparison methods of Table I (Ren, Liang et al., ICRA 2023, Sec. V-A) that are not
// MR-search: Han et al.'s SE(3) planner as its authors run it (libs/planner/src/baseline_han.cpp).
// Their values live in config/baselines.yaml (named by `baselines:` in config/planner.yaml), each
// with the file and line of the authors' code it follows; the defaults below are the same values.
#include <Eigen/Core>
#include <string>

#include "tn/core/config.hpp"
#include "tn/core/fields.hpp"
#include "tn/core/status.hpp"
#include "tn/optim/optimizer.hpp"

namespace tn::planner {

/// Han et al., "FAST-Racing: An Open-source Strong Baseline for SE(3) Planning in Autonomous Drone
/// Racing", RA-L 2021, after their public code (github.com/ZJU-FAST-Lab/Fast-Racing, files below
/// relative to src/plan_manage/ unless named otherwise).
struct HanOptions {
  /// Clearance of the front-end path's samples from obstacle points [m], [0, 1]; 0 → h +
  /// verify.safety_margin (the body's half-height plus the verifier's margin: the thinnest the body
  /// can be when tilted edge-on, so the body fits around every sample). The samples are grid-cell
  /// centres (Han's samplePath), and a cell centre that is free on the raw HRM inflated by c cells
  /// lies ≥ (c + ½)·res from every obstacle point, so c = ⌈clearance / res − ½⌉ cells (default:
  /// 0.12 m on the 8 cm HRM → 1 cell; 2 cells close the mazes' 0.36 m gaps). Han's own grid
  /// (path_searching map_util.h:110, expand_size = 0) is not inflated: their worlds' gaps admit the
  /// body at any attitude, ours do not. Its own option: map.inflation_cells shapes MR-search's maps.
  double path_clearance_m = 0.0;
  /// Step of the path resampling, as a fraction of a grid cell, (0, 1] (Han: 0.02 m on a 0.1 m
  /// grid, path_searching jps_planner.cpp:130).
  double resample_step_cells = 0.2;
  /// A corridor's seed runs from the current path sample to the farthest one visible from it, at
  /// most this far [m], (0, 100] (MinCoPlan_CPU.cpp:48).
  double max_seed_length_m = 4.0;
  /// The next seed starts this fraction of the way from the current sample to the last one inside
  /// the current corridor, (0, 1] (MinCoPlan_CPU.cpp:81, wp = (1·i + 4·j) / 5).
  double next_seed_fraction = 0.8;
  /// Local box of each corridor [m] (zhangjiajie_params.yaml:10, PolyhedronBox), each in (0, 100].
  Eigen::Vector3d box_half_extents_m = Eigen::Vector3d(4.0, 4.0, 2.5);
  /// Floor and ceiling planes on every corridor (MinCoPlan_CPU.cpp:87-90): here the map's bounds.
  bool floor_ceiling = true;
  /// The SE(3) optimiser: one piece per corridor (MinCoPlan_CPU.cpp:117 passes gridRes = INFINITY
  /// to se3gcopter_cpu.hpp:1020, one interval per polytope), 48 samples per piece
  /// (zhangjiajie_params.yaml:13), L-BFGS stopped by a relative decrease of 1e-6 over 3 iterations
  /// (zhangjiajie_params.yaml:24, se3gcopter_cpu.hpp:1244-1247), no iteration cap (the plan's
  /// timeout bounds it), one solve (no penalty escalation, no retries). Weights: config.
  optim::OptimOptions optim = han_optim_defaults();

  static optim::OptimOptions han_optim_defaults();

  template <typename Fields>
  void fields(Fields& f) {
    f("path_clearance", path_clearance_m, Range::Closed(0, 1), "m", "front-end path clearance; 0: h + verify margin");
    f("resample_step_cells", resample_step_cells, Range::OpenClosed(0, 1), "", "path resampling step [cells]");
    f("max_seed_length", max_seed_length_m, Range::OpenClosed(0, 100), "m", "longest corridor seed");
    f("next_seed_fraction", next_seed_fraction, Range::OpenClosed(0, 1), "",
      "where the next seed starts, along the part inside the corridor");
    f("box_half_extents", box_half_extents_m, Range::OpenClosed(0, 100), "m", "local box of each corridor");
    f("floor_ceiling", floor_ceiling, "floor and ceiling planes on every corridor");
    f.group("optim", optim);
  }
  /// Keys: the field list above (absent keys keep their defaults), then validate().
  Status load(const ConfigNode& node);
  Status validate() const;
};

/// Liu et al., "Search-based Motion Planning for Aggressive Flight in SE(3)", RA-L 2018, after
/// their public code (github.com/sikang/mpl_ros; files relative to mpl_test_node/): the Office run
/// launch/ellipsoid_planner_node/test.launch and src/ellipsoid_planner_node.cpp.
struct LiuOptions {
  /// Input of the primitives: "jerk" (state p, v, a: Liu's Office run, test.launch:44-45) or
  /// "snap" (state p, v, a, j; mpl's use_jrk mode: jerk-continuous, but a far larger lattice).
  std::string control = "jerk";
  /// Jerk control: our verifier (the same as MR-search's) requires a jerk-continuous trajectory,
  /// which a chain of constant-jerk primitives never is. On: the found chain is returned with each
  /// primitive replaced by the degree-7 piece between its end states (p, v, a exact; the jerk at a
  /// junction the mean of the inputs on either side), re-checked like the primitives. Not Liu's.
  bool smooth_jerk = true;
  double dt_s = 0.2;              ///< Duration of a primitive [s], (0, 2] (test.launch:3, 36).
  double u_max = 60.0;            ///< Largest input per horizontal axis, (0, 10000] (test.launch:39).
  double u_max_z = 60.0;          ///< ... vertical (3D), (0, 10000]; Liu's node defaults to 1 (flat worlds).
  int levels = 2;                 ///< Input levels on each side of 0 per axis, [1, 5] (test.launch:46, num).
  double w = 10000.0;             ///< Time weight of the edge cost ∫|u|²dt + w·dt, (0, 1e9] (test.launch:47).
  double epsilon = 2.0;           ///< Heuristic weight (weighted A*), [1, 10] (test.launch:48).
  double goal_tolerance_m = 2.0;  ///< Goal region radius [m], (0, 10] (ellipsoid_planner_node.cpp:74).
  double goal_speed_tolerance_mps = 2.0;  ///< ... and speed [m/s], (0, 30] (ellipsoid_planner_node.cpp:74).
  double max_closing_s = 10.0;            ///< Longest closing piece to rest at the goal [s], (0, 60].
  /// Collision/limit check step along a primitive [m], (0, 1] (theirs: about one body radius,
  /// ellipsoid_util.h:69; ours: fine enough for the verifier, with its margin on the body).
  double check_step_m = 0.04;
  int max_expansions_2d = 0;      ///< 2D node budget, [0, 1e8]; 0: none (test.launch:4, max_num −1): the timeout.
  bool use_3d_fallback = true;    ///< When the 2D search fails: the full 3D lattice ...
  int max_expansions_3d = 20000;  ///< ... behind this node budget, [1, 1e8].

  template <typename Fields>
  void fields(Fields& f) {
    f("control", control, {"jerk", "snap"}, "input of the primitives");
    f("smooth_jerk", smooth_jerk, "return the chain jerk-continuous (degree-7 pieces)");
    f("dt", dt_s, Range::OpenClosed(0, 2), "s", "duration of a primitive");
    f("u_max", u_max, Range::OpenClosed(0, 10000), "", "largest input per horizontal axis");
    f("u_max_z", u_max_z, Range::OpenClosed(0, 10000), "", "largest vertical input (3D)");
    f("levels", levels, Range::Closed(1, 5), "", "input levels on each side of 0 per axis");
    f("w", w, Range::OpenClosed(0, 1e9), "", "time weight of the edge cost");
    f("epsilon", epsilon, Range::Closed(1, 10), "", "heuristic weight (weighted A*)");
    f("goal_tolerance", goal_tolerance_m, Range::OpenClosed(0, 10), "m", "goal region radius");
    f("goal_speed_tolerance", goal_speed_tolerance_mps, Range::OpenClosed(0, 30), "m/s", "goal region speed");
    f("max_closing", max_closing_s, Range::OpenClosed(0, 60), "s", "longest closing piece to rest");
    f("check_step", check_step_m, Range::OpenClosed(0, 1), "m", "collision/limit check step along a primitive");
    f("max_expansions_2d", max_expansions_2d, Range::Closed(0, 1e8), "", "2D node budget; 0: none");
    f("use_3d_fallback", use_3d_fallback, "the 3D lattice when the 2D search fails");
    f("max_expansions_3d", max_expansions_3d, Range::Closed(1, 1e8), "", "3D node budget");
  }
  /// Keys: the field list above (absent keys keep their defaults), then validate().
  Status load(const ConfigNode& node);
  Status validate() const;
};

struct BaselineOptions {
  HanOptions han;
  LiuOptions liu;

  /// Reads `baselines: FILE` of a planner config, if present, and that file's `han:` and `liu:` maps; every key
  /// of the file must be known. A relative FILE is looked for next to the planner config, else as
  /// config/FILE of the repository or installation (tn::find_repo_file).
  Status load_from(const ConfigNode& planner_node);
  Status validate() const;
};

}  // namespace tn::planner
