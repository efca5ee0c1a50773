#pragma once
// 26-connected A* on a tn::map::VoxelGrid, restricted to an index window, with a stepwise API so
// that a search can be suspended between batches of expansions and resumed later (the parallel
// multi-resolution search of Ren et al., ICRA 2023, Sec. IV-B, suspends the low-resolution search).
//
// Costs. A move to one of the 26 neighbours costs 1, sqrt(2) or sqrt(3) cell edges. Internally
// costs are fixed-point integers (`kCostUnit` per cell edge, the diagonals rounded to the nearest
// unit), so that equal-f ties are exact and the search is bit-for-bit deterministic; `cost()`
// converts to metres (relative rounding error < 1e-9). The heuristic is the octile-3D distance
// (the exact shortest-path cost of the obstacle-free 26-connected lattice under the same integer
// costs), hence admissible and consistent: no cell is ever expanded twice.
//
// Ordering of the open list: smaller f first; on equal f the larger g (= smaller h); on equal h the
// smaller window-local linear index. The order is therefore fully defined by the inputs.
//
// Memory. Per-cell arrays (g, parent move, heap position, generation stamp) and the closed bitmap
// are sized to the window at `reserve()` or on first use and reused: after warm-up, `start()` and
// `step()` do not allocate as long as the window has at most the reserved number of cells and the
// path at most the reserved length. "Generation stamps" make resetting the per-cell arrays O(1).
//
// Thread safety: one AStar object per thread. The grid passed to `start()` must outlive the search.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "tn/core/status.hpp"
#include "tn/map/voxel_grid.hpp"

namespace tn::search {

using map::Index3;

/// An inclusive box of cell indices [lo, hi] (per axis). Cells outside it count as blocked.
struct IndexBox {
  Index3 lo = Index3::Zero();
  Index3 hi = Index3::Constant(-1);  ///< Default: empty.

  bool empty() const { return (hi.array() < lo.array()).any(); }
  bool contains(const Index3& i) const { return (i.array() >= lo.array()).all() && (i.array() <= hi.array()).all(); }
  Index3 dims() const { return (hi - lo).array() + 1; }
  std::size_t num_cells() const {
    if (empty()) return 0;
    const Index3 d = dims();
    return static_cast<std::size_t>(d.x()) * d.y() * d.z();
  }
  /// The smallest box holding both cells, grown by `margin` cells on every side.
  static IndexBox around(const Index3& a, const Index3& b, int margin);
  /// The whole grid.
  static IndexBox of(const map::VoxelGrid& grid) { return {Index3::Zero(), grid.size() - Index3::Ones()}; }
  /// Intersection with the grid's cells.
  IndexBox clipped_to(const map::VoxelGrid& grid) const;
};

/// Node-expansion budget (deterministic, unlike a time budget).
struct SearchBudget {
  std::int64_t max_expansions = 1'000'000;  ///< Expansions before failing with kBudgetExceeded, > 0.
};

enum class SearchState : std::uint8_t {
  kIdle,     ///< Never started, or start() rejected its input.
  kRunning,  ///< Open list non-empty, budget left: call step() again.
  kFound,    ///< The goal was expanded; path() is valid.
  kFailed,   ///< See FailReason.
};

enum class FailReason : std::uint8_t {
  kNone,
  kExhausted,       ///< Open list empty: the goal is unreachable inside the window.
  kBudgetExceeded,  ///< max_expansions reached.
  kStartBlocked,    ///< Start cell occupied or outside the window.
  kGoalBlocked,     ///< Goal cell occupied or outside the window.
};

const char* to_string(SearchState s);
const char* to_string(FailReason r);

struct StepResult {
  SearchState state = SearchState::kIdle;
  FailReason reason = FailReason::kNone;
  const char* reason_text = "";  ///< Static text for `reason` ("" unless failed); see AStar::message().
  std::int64_t expanded = 0;     ///< Expansions performed by this step() call.

  bool running() const { return state == SearchState::kRunning; }
  bool found() const { return state == SearchState::kFound; }
  bool failed() const { return state == SearchState::kFailed; }
};

namespace detail {

/// A zero-initialised array of trivially copyable T whose pages are only touched when written:
/// large blocks come straight from the OS (anonymous mmap, zero pages on demand), small ones
/// from calloc. Move-only; `reset(n)` discards the contents.
void* zeroed_alloc(std::size_t bytes);
void zeroed_free(void* p, std::size_t bytes);

template <typename T>
class ZeroedArray {
 public:
  ZeroedArray() = default;
  ZeroedArray(const ZeroedArray&) = delete;
  ZeroedArray& operator=(const ZeroedArray&) = delete;
  ZeroedArray(ZeroedArray&& o) noexcept : p_(o.p_), n_(o.n_) { o.p_ = nullptr, o.n_ = 0; }
  ZeroedArray& operator=(ZeroedArray&& o) noexcept {
    if (this != &o) {
      release();
      p_ = o.p_, n_ = o.n_;
      o.p_ = nullptr, o.n_ = 0;
    }
    return *this;
  }
  ~ZeroedArray() { release(); }
  /// n zeroed elements (the old contents are dropped). Throws std::bad_alloc.
  void reset(std::size_t n) {
    release();
    if (n == 0) return;
    p_ = static_cast<T*>(zeroed_alloc(n * sizeof(T)));
    n_ = n;
  }
  std::size_t size() const { return n_; }
  T* begin() { return p_; }
  T* end() { return p_ + n_; }
  T& operator[](std::size_t i) { return p_[i]; }
  const T& operator[](std::size_t i) const { return p_[i]; }

 private:
  void release() {
    if (p_ != nullptr) zeroed_free(p_, n_ * sizeof(T));
    p_ = nullptr;
    n_ = 0;
  }
  T* p_ = nullptr;
  std::size_t n_ = 0;
};

}  // namespace detail

class AStar {
 public:
  /// Fixed-point units per cell edge.
  static constexpr std::int64_t kCostUnit = std::int64_t{1} << 30;
  /// Integer costs of an axis, face-diagonal and space-diagonal move.
  static const std::array<std::int64_t, 3> kStepCost;
  /// Octile-3D distance between two cells in fixed-point units (the heuristic).
  static std::int64_t octile_units(const Index3& a, const Index3& b);

  AStar() = default;

  /// Preallocates every buffer for windows of up to `max_window_cells` cells and paths of up to
  /// `max_path_cells` cells. Optional: buffers otherwise grow on first use.
  void reserve(std::size_t max_window_cells, std::size_t max_path_cells = 4096);

  /// Begins a search from `start` to `goal` (cell indices of `grid`) inside `window` (clipped to
  /// the grid). Errors (kInvalidArgument): empty grid, window empty after clipping, window of more
  /// than 2^32 - 2 cells, non-positive budget. A blocked/outside start or goal is not an error: the
  /// search is then kFailed with kStartBlocked/kGoalBlocked (step() reports it). `grid` must outlive
  /// the search. Any previous search is discarded.
  Status start(const map::VoxelGrid& grid, const Index3& start, const Index3& goal, const IndexBox& window,
               const SearchBudget& budget = {});

  /// Expands up to `max_expansions` (> 0) nodes; returns the state afterwards. Calling step() on a
  /// finished search returns its final state without doing anything.
  StepResult step(std::int64_t max_expansions);
  /// step() until the search finishes.
  StepResult run();

  SearchState state() const { return state_; }
  FailReason fail_reason() const { return reason_; }
  StepResult result() const;
  /// A readable one-line explanation of the current state (allocates; not for the inner loop).
  std::string message() const;

  /// Cells start→goal (both included); empty unless kFound.
  const std::vector<Index3>& path() const { return path_; }
  /// Cell centres of path() [m], ENU world frame.
  const std::vector<Eigen::Vector3d>& path_points() const { return path_points_; }
  /// Path cost [m] (cell edges × resolution); +inf unless kFound.
  double cost() const;
  /// Path cost in fixed-point units (exact); -1 unless kFound.
  std::int64_t cost_units() const { return state_ == SearchState::kFound ? goal_cost_ : -1; }
  /// Nodes expanded so far in this search (the goal's expansion included).
  std::int64_t expanded() const { return expanded_; }
  std::size_t open_size() const { return heap_size_; }
  const IndexBox& window() const { return window_; }
  const SearchBudget& budget() const { return budget_; }

  /// Test/debug hook: when non-null, every expanded cell is appended (in expansion order). The
  /// vector is not cleared by start(). Appending may allocate; leave null in real-time use.
  void set_expansion_log(std::vector<Index3>* log) { log_ = log; }

 private:
  struct HeapEntry {
    std::int64_t f;
    std::int64_t h;
    std::uint32_t cell;  // window-local linear index
  };
  static bool before(const HeapEntry& a, const HeapEntry& b) {
    if (a.f != b.f) return a.f < b.f;
    if (a.h != b.h) return a.h < b.h;
    return a.cell < b.cell;
  }
  void grow(std::size_t cells);
  void heap_push(const HeapEntry& e);
  void heap_pop();
  void sift_up(std::size_t i);
  void sift_down(std::size_t i);
  void finish_found(std::uint32_t goal_cell);
  void fail(FailReason r);
  Index3 local_xyz(std::uint32_t l) const {
    const std::uint32_t nx = static_cast<std::uint32_t>(dims_.x()), ny = static_cast<std::uint32_t>(dims_.y());
    return Index3(static_cast<int>(l % nx), static_cast<int>((l / nx) % ny), static_cast<int>(l / (nx * ny)));
  }
  std::uint32_t local_linear(const Index3& xyz) const {
    return static_cast<std::uint32_t>((static_cast<std::size_t>(xyz.z()) * dims_.y() + xyz.y()) * dims_.x() + xyz.x());
  }

  const map::VoxelGrid* grid_ = nullptr;
  IndexBox window_;
  Index3 dims_ = Index3::Zero();
  std::size_t ncells_ = 0;
  Index3 start_cell_ = Index3::Zero(), goal_cell_ = Index3::Zero();  // window-local
  std::uint32_t goal_local_ = 0;
  SearchBudget budget_;

  SearchState state_ = SearchState::kIdle;
  FailReason reason_ = FailReason::kNone;
  std::int64_t expanded_ = 0;
  std::int64_t goal_cost_ = -1;

  // Per-cell storage (capacity ≥ ncells_), valid where stamp_[c] == generation_.
  std::uint32_t generation_ = 0;
  // Lazily zeroed: a window's arrays are mapped, not written, when they grow, so that a search pays
  // for the cells it touches and not for its window (Office: a 0.3 M-cell window cost ~25 ms of
  // page faults and memset per plan while its search touched a few thousand cells).
  detail::ZeroedArray<std::uint32_t> stamp_;
  detail::ZeroedArray<std::int64_t> g_;
  detail::ZeroedArray<std::uint32_t> heap_pos_;
  detail::ZeroedArray<std::uint8_t> parent_move_;
  std::vector<std::uint64_t> closed_;    // bitmap
  detail::ZeroedArray<HeapEntry> heap_;  // binary min-heap storage, heap_size_ entries used
  std::size_t heap_size_ = 0;

  // Neighbour tables for the current window: local and global linear offsets, move class.
  std::array<std::int64_t, 26> local_off_{};
  std::array<std::int64_t, 26> global_off_{};

  std::vector<Index3> path_;
  std::vector<Eigen::Vector3d> path_points_;
  std::vector<Index3>* log_ = nullptr;
};

/// The 26 neighbour moves in the fixed order used by AStar (dz, then dy, then dx from -1 to 1).
const std::array<Index3, 26>& neighbour_moves();

}  // namespace tn::search
