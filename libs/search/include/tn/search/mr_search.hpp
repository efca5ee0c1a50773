#pragma once
// Parallel multi-resolution search (Ren et al., ICRA 2023, Sec. IV-B).
//
// Two A* searches run from the same start to the same goal: the low-resolution search (LRS) on the
// inflated low-resolution map (LRM, cell = r, free ⇒ collision-free in any attitude) and the
// high-resolution search (HRS) on the inflated high-resolution map (HRM, cell = h, free ⇒ passable
// in some attitude). The first to REACH its goal decides:
//   * LRS first → an R3 sub-problem (winner kLRS); the HRS is cancelled.
//   * HRS first → a candidate SE(3) sub-problem (winner kHRS); the LRS is SUSPENDED between two
//     batches (open list and costs kept) and can be continued later with wake_lrs() if no feasible
//     SE(3) trajectory exists.
// A search that FAILS (budget exceeded, reachable space exhausted, start/goal blocked) cannot win;
// the other one continues. Both failing gives winner kNone with both reasons.
//
// Modes (SearchOptions::mode):
//   * kParallel: two threads (a persistent worker pair, or two std::threads per call). "First" is
//     wall time; each search checks its stop flag every `batch_expansions` expansions.
//     Default: a persistent pair of workers (started on first use, joined by the destructor),
//     woken by a condition variable. Measured with bench_search (BM_MrSearch_Trivial, a one-
//     expansion query, 2-core box under load ~9): persistent 9 µs per call wall time, two
//     std::threads per call 64 µs, interleaved 3.4 µs.
//   * kInterleaved: one thread, deterministic. Virtual time of a search = its expansions × weight
//     (LRS weight 1, HRS weight `hrs_expansion_weight`). Time advances in slices of
//     `batch_expansions`; in slice k each running search expands until its virtual time reaches
//     k·batch, the LRS first. If the LRS reaches its goal at virtual time t_L, the HRS runs only the
//     expansions that end strictly before t_L. Rule: the search with the smaller virtual finish
//     time wins, a tie goes to the LRS. This is exactly a parallel run in which one LRS expansion
//     takes 1 time unit and one HRS expansion `hrs_expansion_weight` units, for any batch size (the
//     winner and its expansion count do not depend on the batch; the suspended LRS may have run
//     to the end of the slice in which the HRS won, i.e. up to one batch further).
//
// Windows: each search is restricted to the cells of the box around start and goal grown by
// `window_margin_m`. Paths are cell centres of the winner's grid, start cell → goal cell.
//
// The grids passed to search() must stay alive (and unchanged) until the next search() or until
// wake_lrs() has been called. Not thread-safe: one MrSearch per planning thread.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tn/core/status.hpp"
#include "tn/map/voxel_grid.hpp"
#include "tn/search/astar.hpp"
#include "tn/search/options.hpp"

namespace tn::search {

enum class Winner { kNone, kLRS, kHRS };
const char* to_string(Winner w);

/// How one of the two searches ended in the last search() (or wake_lrs()).
enum class Outcome {
  kNotRun,     ///< Not started.
  kFound,      ///< Reached its goal.
  kFailed,     ///< Budget exceeded, exhausted, or start/goal blocked: see `reason`.
  kCancelled,  ///< HRS stopped because the LRS won.
  kSuspended,  ///< LRS stopped because the HRS won; wake_lrs() continues it.
  kWallCap,    ///< Stopped by the wall-clock safety cap (still resumable for the LRS).
};
const char* to_string(Outcome o);

struct SearchReport {
  Outcome outcome = Outcome::kNotRun;
  FailReason reason = FailReason::kNone;  ///< Set when kFailed.
  std::string message;                    ///< AStar::message() at the end.
  std::int64_t expanded = 0;              ///< Total expansions of this search so far.
  double time_s = 0;                      ///< Wall time spent expanding (this call) [s].
  double cost_m = 0;                      ///< Path cost [m] when kFound.
};

struct MrDecision {
  Winner winner = Winner::kNone;
  /// The winner's path: cell centres [m] of its grid, start → goal. Empty for kNone.
  std::vector<Eigen::Vector3d> path;
  std::vector<Index3> path_cells;  ///< The same path as cell indices of the winner's grid.
  double cost_m = 0;               ///< The winner's path cost [m].
  std::string reason;              ///< Why kNone (both reasons); empty otherwise.
  SearchReport lrs, hrs;
  double total_time_s = 0;  ///< Wall time of search() [s].
};

class MrSearch {
 public:
  explicit MrSearch(const SearchOptions& options = {});
  ~MrSearch();
  MrSearch(const MrSearch&) = delete;
  MrSearch& operator=(const MrSearch&) = delete;

  /// Replaces the options (validated first).
  Status set_options(const SearchOptions& options);
  const SearchOptions& options() const { return opts_; }

  /// Preallocates the A* buffers for windows of up to these many cells.
  void reserve(std::size_t lrs_window_cells, std::size_t hrs_window_cells);

  /// Runs the decision for one segment. `hrm`/`lrm`: the INFLATED high/low-resolution maps;
  /// `start`/`goal` [m], world frame. Errors (kInvalidArgument): empty grids, non-finite points.
  /// A failed decision is not an error: winner kNone with `reason`.
  Expected<MrDecision> search(const map::VoxelGrid& hrm, const map::VoxelGrid& lrm, const Eigen::Vector3d& start,
                              const Eigen::Vector3d& goal);

  /// True if the LRS of the last search() can still be continued (suspended or wall-capped).
  bool lrs_resumable() const;
  /// Continues the LRS of the last search() from where it stopped, in the calling thread, until it
  /// reaches the goal (returns its path, cell centres of the LRM) or fails (kFailed with the
  /// reason; kTimeout if the wall cap stops it — it can then be woken again). If the LRS had
  /// already found its path, returns that path. kFailed ("nothing to wake") before any search().
  /// It expands exactly the nodes an uninterrupted LRS would, each once.
  Expected<std::vector<Eigen::Vector3d>> wake_lrs();
  /// The LRS's report after the last search() or wake_lrs().
  const SearchReport& lrs_report() const { return lrs_report_; }

  /// The two underlying searches (for inspection: expanded(), cost(), path()).
  const AStar& lrs() const { return lrs_; }
  const AStar& hrs() const { return hrs_; }
  /// Test hook: expansion logs of the two searches (see AStar::set_expansion_log).
  void set_expansion_logs(std::vector<Index3>* lrs_log, std::vector<Index3>* hrs_log) {
    lrs_.set_expansion_log(lrs_log);
    hrs_.set_expansion_log(hrs_log);
  }

  /// The window of a search from `a` to `b` [m] on `grid` with `margin_m` (clipped to the grid).
  static IndexBox window_for(const map::VoxelGrid& grid, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             double margin_m);

 private:
  struct Workers;
  void run_parallel(MrDecision& d);
  void run_interleaved(MrDecision& d);
  void worker_body(int which);  // 0 = LRS, 1 = HRS

  SearchOptions opts_;
  AStar lrs_, hrs_;
  SearchReport lrs_report_, hrs_report_;
  std::unique_ptr<Workers> workers_;
  const map::VoxelGrid* lrm_ = nullptr;
  bool searched_ = false;
};

}  // namespace tn::search
