#pragma once
// Local goals in REACHABLE known free space: a breadth-first flood of the inflated high-resolution
// map's free cells (unknown counts as occupied there) from the start, within a reach, scored by the
// progress each cell makes towards the waypoint. A goal seen through a gap, behind a wall, is found
// when the gap's free cells connect it to the start (the planner's HRS would find the same way), and
// a free pocket that no free path reaches (seen over a wall, or through a window the body cannot
// pass) is never chosen. Internal to libs/planner.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "tn/map/dual_map.hpp"

namespace tn::planner::internal {

struct FloodGoalOptions {
  double reach_m = 15.0;            ///< Cells farther than this from the start are not visited [m].
  std::size_t max_cells = 600'000;  ///< Visit budget (cells).
  double offset_weight = 0.3;       ///< Score = progress − this · distance from the start→waypoint line [-].
  int candidates = 400;             ///< Best-scored cells tried for admissibility, at most.
  double min_progress_m = 0.3;      ///< A goal must get at least this much closer to the waypoint [m].
  /// Score −= this · (how much farther from the waypoint than the start the flood's way to the cell
  /// goes, beyond `retreat_free_m`) [-]: a goal reached only by flying back or far aside first (known
  /// free space seen from earlier positions) is taken only when nothing else makes comparable progress.
  double retreat_weight = 3.0;
  double retreat_free_m = 0.3;  ///< Backward travel on the way that costs nothing [m].
  /// The first reached cell (breadth-first: the shortest way there) farther than beyond_m past the
  /// plane through beyond_origin with unit normal beyond_normal is kept for beyond(): past the wall
  /// that blocks the straight way, it shows the nearest way through it, however far aside [m];
  /// < 0 = off.
  double beyond_m = -1.0;
  Eigen::Vector3d beyond_origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d beyond_normal = Eigen::Vector3d::UnitX();
};

struct FloodGoal {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double progress_m = 0.0;  ///< How much closer to the waypoint than the start [m].
  double retreat_m = 0.0;   ///< How much farther from the waypoint than the start its way goes [m].
  std::size_t visited = 0;  ///< Cells the flood reached.
};

/// The reached cell that makes the most progress, admissible or not, and the flood's way to it
/// (cell centres from the start): known free space beyond a gap that holds no admissible goal yet
/// (the narrow cone seen through it) shows where the gap is.
struct FloodFrontier {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double progress_m = -1e300;
  std::vector<Eigen::Vector3d> path;
};

class FloodGoalSearch {
 public:
  /// The admissible reachable point with the best score, or none. `admissible(p)` is the caller's
  /// test of a goal (known free ball around p).
  std::optional<FloodGoal> find(const map::DualMap& maps, const Eigen::Vector3d& from, const Eigen::Vector3d& waypoint,
                                const FloodGoalOptions& o,
                                const std::function<bool(const Eigen::Vector3d&)>& admissible);
  /// After find(): the farthest-progress reached cell and the way to it.
  FloodFrontier farthest(const map::DualMap& maps) const;
  /// After find() with beyond_m ≥ 0: the first reached cell past beyond_m and the way to it (empty
  /// path: none reached).
  FloodFrontier beyond(const map::DualMap& maps) const;

 private:
  std::vector<std::uint32_t> stamp_;
  std::uint32_t generation_ = 0;
  std::vector<std::uint32_t> queue_;
  std::vector<std::uint32_t> parent_;  // per cell, valid where stamp_ == generation_
  std::vector<float> retreat_;  // per cell: how much farther from the waypoint than the start its flood way went [m]
  FloodFrontier path_to(const map::DualMap& maps, std::uint32_t cell) const;
  std::uint32_t best_any_ = 0xffffffffu;
  std::uint32_t first_beyond_ = 0xffffffffu;
  double best_any_progress_ = -1e300;
  struct Scored {
    float score;
    std::uint32_t cell;
  };
  std::vector<Scored> scored_;
};

}  // namespace tn::planner::internal
