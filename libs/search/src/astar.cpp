#include "tn/search/astar.hpp"

#include <sys/mman.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>

namespace tn::search {

namespace detail {

namespace {
constexpr std::size_t kMapThreshold = std::size_t{1} << 20;  // [bytes] mmap from here on
}

void* zeroed_alloc(std::size_t bytes) {
  if (bytes >= kMapThreshold) {
    void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    return p;
  }
  void* p = std::calloc(bytes, 1);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

void zeroed_free(void* p, std::size_t bytes) {
  if (bytes >= kMapThreshold) {
    ::munmap(p, bytes);
  } else {
    std::free(p);
  }
}

}  // namespace detail

namespace {

constexpr std::uint32_t kNotInHeap = std::numeric_limits<std::uint32_t>::max();

std::array<Index3, 26> make_moves() {
  std::array<Index3, 26> m{};
  int n = 0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        m[n++] = Index3(dx, dy, dz);
      }
  return m;
}

std::array<int, 26> make_move_class() {
  std::array<int, 26> c{};
  const auto& m = neighbour_moves();
  for (int i = 0; i < 26; ++i) c[i] = m[i].cwiseAbs().sum() - 1;  // 0 axis, 1 face diag, 2 space diag
  return c;
}

const std::array<int, 26>& move_class() {
  static const std::array<int, 26> c = make_move_class();
  return c;
}

}  // namespace

const std::array<Index3, 26>& neighbour_moves() {
  static const std::array<Index3, 26> m = make_moves();
  return m;
}

const std::array<std::int64_t, 3> AStar::kStepCost = {
    kCostUnit,
    static_cast<std::int64_t>(std::llround(std::sqrt(2.0) * static_cast<double>(kCostUnit))),
    static_cast<std::int64_t>(std::llround(std::sqrt(3.0) * static_cast<double>(kCostUnit))),
};

std::int64_t AStar::octile_units(const Index3& a, const Index3& b) {
  std::int64_t d[3] = {std::abs(a.x() - b.x()), std::abs(a.y() - b.y()), std::abs(a.z() - b.z())};
  // Sort descending: d0 >= d1 >= d2.
  if (d[0] < d[1]) std::swap(d[0], d[1]);
  if (d[1] < d[2]) std::swap(d[1], d[2]);
  if (d[0] < d[1]) std::swap(d[0], d[1]);
  return kStepCost[2] * d[2] + kStepCost[1] * (d[1] - d[2]) + kStepCost[0] * (d[0] - d[1]);
}

const char* to_string(SearchState s) {
  switch (s) {
    case SearchState::kIdle:
      return "idle";
    case SearchState::kRunning:
      return "running";
    case SearchState::kFound:
      return "found";
    case SearchState::kFailed:
      return "failed";
  }
  return "?";
}

const char* to_string(FailReason r) {
  switch (r) {
    case FailReason::kNone:
      return "";
    case FailReason::kExhausted:
      return "reachable space exhausted (goal unreachable in the window)";
    case FailReason::kBudgetExceeded:
      return "node-expansion budget exceeded";
    case FailReason::kStartBlocked:
      return "start cell blocked or outside the window";
    case FailReason::kGoalBlocked:
      return "goal cell blocked or outside the window";
  }
  return "?";
}

IndexBox IndexBox::around(const Index3& a, const Index3& b, int margin) {
  IndexBox w;
  w.lo = a.cwiseMin(b).array() - margin;
  w.hi = a.cwiseMax(b).array() + margin;
  return w;
}

IndexBox IndexBox::clipped_to(const map::VoxelGrid& grid) const {
  IndexBox w;
  w.lo = lo.cwiseMax(Index3::Zero());
  w.hi = hi.cwiseMin(grid.size() - Index3::Ones());
  return w;
}

void AStar::reserve(std::size_t max_window_cells, std::size_t max_path_cells) {
  grow(max_window_cells);
  path_.reserve(max_path_cells);
  path_points_.reserve(max_path_cells);
}

void AStar::grow(std::size_t cells) {
  if (stamp_.size() < cells) {
    stamp_.reset(cells);
    generation_ = 0;  // all stamps invalid again
    g_.reset(cells);
    heap_pos_.reset(cells);
    parent_move_.reset(cells);
    heap_.reset(cells);
  }
  const std::size_t words = (cells + 63) / 64;
  if (closed_.size() < words) closed_.resize(words);
}

Status AStar::start(const map::VoxelGrid& grid, const Index3& start, const Index3& goal, const IndexBox& window,
                    const SearchBudget& budget) {
  state_ = SearchState::kIdle;
  reason_ = FailReason::kNone;
  expanded_ = 0;
  goal_cost_ = -1;
  heap_size_ = 0;
  path_.clear();
  path_points_.clear();
  grid_ = nullptr;
  if (grid.empty()) return InvalidArgument("AStar::start: empty grid");
  if (budget.max_expansions <= 0) {
    return InvalidArgument("AStar::start: budget.max_expansions = ", budget.max_expansions, " must be > 0");
  }
  const IndexBox w = window.clipped_to(grid);
  if (w.empty()) {
    return InvalidArgument("AStar::start: window [", window.lo.transpose(), "]..[", window.hi.transpose(),
                           "] does not intersect the grid of ", grid.size().transpose(), " cells");
  }
  const std::size_t n = w.num_cells();
  if (n >= static_cast<std::size_t>(kNotInHeap) - 1) {
    return InvalidArgument("AStar::start: window of ", n, " cells is too large (max 2^32 - 2)");
  }
  grow(n);
  grid_ = &grid;
  window_ = w;
  dims_ = w.dims();
  ncells_ = n;
  budget_ = budget;
  if (++generation_ == 0) {  // wrapped: invalidate every stamp explicitly
    std::fill(stamp_.begin(), stamp_.end(), 0);
    generation_ = 1;
  }
  std::fill(closed_.begin(), closed_.begin() + static_cast<std::ptrdiff_t>((n + 63) / 64), 0);

  const auto& moves = neighbour_moves();
  const Index3 gs = grid.size();
  for (int d = 0; d < 26; ++d) {
    const Index3& m = moves[d];
    local_off_[d] = (static_cast<std::int64_t>(m.z()) * dims_.y() + m.y()) * dims_.x() + m.x();
    global_off_[d] = (static_cast<std::int64_t>(m.z()) * gs.y() + m.y()) * gs.x() + m.x();
  }

  state_ = SearchState::kRunning;
  const auto blocked = [&](const Index3& c) { return !w.contains(c) || grid.occupied(c); };
  if (blocked(start)) {
    fail(FailReason::kStartBlocked);
    return Status::Ok();
  }
  if (blocked(goal)) {
    fail(FailReason::kGoalBlocked);
    return Status::Ok();
  }
  start_cell_ = start - w.lo;
  goal_cell_ = goal - w.lo;
  goal_local_ = local_linear(goal_cell_);
  const std::uint32_t s = local_linear(start_cell_);
  stamp_[s] = generation_;
  g_[s] = 0;
  parent_move_[s] = 255;
  const std::int64_t h = octile_units(start_cell_, goal_cell_);
  heap_push({h, h, s});
  return Status::Ok();
}

void AStar::fail(FailReason r) {
  state_ = SearchState::kFailed;
  reason_ = r;
}

StepResult AStar::result() const {
  StepResult r;
  r.state = state_;
  r.reason = reason_;
  r.reason_text = to_string(reason_);
  return r;
}

StepResult AStar::run() {
  StepResult r = result();
  while (state_ == SearchState::kRunning) {
    const StepResult s = step(std::numeric_limits<std::int64_t>::max());
    r = s;
  }
  return r;
}

StepResult AStar::step(std::int64_t max_expansions) {
  StepResult r;
  if (state_ != SearchState::kRunning || max_expansions <= 0) {
    r = result();
    return r;
  }
  const map::VoxelGrid& grid = *grid_;
  const Index3 gs = grid.size();
  const int nx = dims_.x(), ny = dims_.y(), nz = dims_.z();
  const auto& moves = neighbour_moves();
  const auto& mclass = move_class();
  std::int64_t done = 0;
  while (done < max_expansions) {
    if (heap_size_ == 0) {
      fail(FailReason::kExhausted);
      break;
    }
    if (expanded_ >= budget_.max_expansions) {
      fail(FailReason::kBudgetExceeded);
      break;
    }
    const std::uint32_t u = heap_[0].cell;
    heap_pop();
    closed_[u >> 6] |= std::uint64_t{1} << (u & 63);
    ++expanded_;
    ++done;
    const Index3 xyz = local_xyz(u);
    if (log_ != nullptr) log_->push_back(xyz + window_.lo);
    if (u == goal_local_) {
      finish_found(u);
      break;
    }
    const Index3 gxyz = xyz + window_.lo;
    const std::int64_t ug = (static_cast<std::int64_t>(gxyz.z()) * gs.y() + gxyz.y()) * gs.x() + gxyz.x();
    const std::int64_t gu = g_[u];
    const bool interior =
        xyz.x() > 0 && xyz.y() > 0 && xyz.z() > 0 && xyz.x() < nx - 1 && xyz.y() < ny - 1 && xyz.z() < nz - 1;
    for (int d = 0; d < 26; ++d) {
      if (!interior) {
        const Index3 v3 = xyz + moves[d];
        if (v3.x() < 0 || v3.y() < 0 || v3.z() < 0 || v3.x() >= nx || v3.y() >= ny || v3.z() >= nz) continue;
      }
      const std::uint32_t v = static_cast<std::uint32_t>(static_cast<std::int64_t>(u) + local_off_[d]);
      if ((closed_[v >> 6] >> (v & 63)) & 1u) continue;
      if (grid.test(static_cast<std::size_t>(ug + global_off_[d]))) continue;
      const std::int64_t ng = gu + kStepCost[mclass[d]];
      if (stamp_[v] != generation_) {
        stamp_[v] = generation_;
        g_[v] = ng;
        parent_move_[v] = static_cast<std::uint8_t>(d);
        const std::int64_t h = octile_units(xyz + moves[d], goal_cell_);
        heap_push({ng + h, h, v});
      } else if (ng < g_[v]) {
        g_[v] = ng;
        parent_move_[v] = static_cast<std::uint8_t>(d);
        HeapEntry& e = heap_[heap_pos_[v]];
        e.f = ng + e.h;
        sift_up(heap_pos_[v]);
      }
    }
  }
  r = result();
  r.expanded = done;
  return r;
}

void AStar::finish_found(std::uint32_t goal_cell) {
  state_ = SearchState::kFound;
  goal_cost_ = g_[goal_cell];
  const auto& moves = neighbour_moves();
  path_.clear();
  std::uint32_t c = goal_cell;
  Index3 xyz = local_xyz(c);
  for (;;) {
    path_.push_back(xyz + window_.lo);
    const std::uint8_t m = parent_move_[c];
    if (m == 255) break;
    xyz -= moves[m];
    c = local_linear(xyz);
  }
  std::reverse(path_.begin(), path_.end());
  path_points_.clear();
  for (const Index3& i : path_) path_points_.push_back(grid_->to_center(i));
}

double AStar::cost() const {
  if (state_ != SearchState::kFound) return std::numeric_limits<double>::infinity();
  return static_cast<double>(goal_cost_) / static_cast<double>(kCostUnit) * grid_->resolution();
}

std::string AStar::message() const {
  switch (state_) {
    case SearchState::kIdle:
      return "A*: not started";
    case SearchState::kRunning:
      return str("A*: running, ", expanded_, " expanded, ", heap_size_, " open");
    case SearchState::kFound:
      return str("A*: found a path of ", path_.size(), " cells, cost ", cost(), " m, after ", expanded_, " expansions");
    case SearchState::kFailed: {
      std::string extra;
      if (reason_ == FailReason::kBudgetExceeded) extra = str(" (", budget_.max_expansions, " expansions)");
      if (reason_ == FailReason::kExhausted) extra = str(" after ", expanded_, " expansions");
      return str("A*: failed: ", to_string(reason_), extra, "; window ", window_.dims().transpose(), " cells");
    }
  }
  return "A*: ?";
}

// ---- indexed binary heap --------------------------------------------------------------------

void AStar::heap_push(const HeapEntry& e) {
  const std::size_t i = heap_size_++;
  heap_[i] = e;
  heap_pos_[e.cell] = static_cast<std::uint32_t>(i);
  sift_up(i);
}

void AStar::heap_pop() {
  heap_pos_[heap_[0].cell] = kNotInHeap;
  --heap_size_;
  if (heap_size_ == 0) return;
  heap_[0] = heap_[heap_size_];
  heap_pos_[heap_[0].cell] = 0;
  sift_down(0);
}

void AStar::sift_up(std::size_t i) {
  const HeapEntry e = heap_[i];
  while (i > 0) {
    const std::size_t p = (i - 1) / 2;
    if (!before(e, heap_[p])) break;
    heap_[i] = heap_[p];
    heap_pos_[heap_[i].cell] = static_cast<std::uint32_t>(i);
    i = p;
  }
  heap_[i] = e;
  heap_pos_[e.cell] = static_cast<std::uint32_t>(i);
}

void AStar::sift_down(std::size_t i) {
  const HeapEntry e = heap_[i];
  const std::size_t n = heap_size_;
  for (;;) {
    std::size_t c = 2 * i + 1;
    if (c >= n) break;
    if (c + 1 < n && before(heap_[c + 1], heap_[c])) ++c;
    if (!before(heap_[c], e)) break;
    heap_[i] = heap_[c];
    heap_pos_[heap_[i].cell] = static_cast<std::uint32_t>(i);
    i = c;
  }
  heap_[i] = e;
  heap_pos_[e.cell] = static_cast<std::uint32_t>(i);
}

}  // namespace tn::search
