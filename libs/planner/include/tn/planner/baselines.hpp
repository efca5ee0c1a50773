#pragma once
// Options of the comparison methods of Table I (Ren, Liang et al., ICRA 2023, Sec. V-A) that are not
// MR-search: Han et al.'s SE(3) planner as its authors run it (libs/planner/src/baseline_han.cpp).
// Their values live in config/baselines.yaml (named by `baselines:` in config/planner.yaml), each
// with the file and line of the authors' code it follows; the defaults below are the same values.
#include <Eigen/Core>
#include <string>

#include "tn/core/config.hpp"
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
  /// Keys: path_clearance [m], resample_step_cells, max_seed_length [m], next_seed_fraction,
  /// box_half_extents [m], floor_ceiling, optim {OptimOptions keys}.
  Status load(const ConfigNode& node);
  Status validate() const;
};

struct BaselineOptions {
  HanOptions han;

  /// Reads `baselines: FILE` of a planner config, if present, and that file's `han:` map; every key
  /// of the file must be known. A relative FILE is looked for next to the planner config, else as
  /// config/FILE of the repository or installation (tn::find_repo_file).
  Status load_from(const ConfigNode& planner_node);
  Status validate() const;
};

}  // namespace tn::planner
