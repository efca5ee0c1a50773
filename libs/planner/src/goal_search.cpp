#include "goal_search.hpp"

#include <algorithm>
#include <cmath>

namespace tn::planner::internal {

std::optional<FloodGoal> FloodGoalSearch::find(const map::DualMap& maps, const Eigen::Vector3d& from,
                                               const Eigen::Vector3d& waypoint, const FloodGoalOptions& o,
                                               const std::function<bool(const Eigen::Vector3d&)>& admissible) {
  const map::VoxelGrid& g = maps.hrm;
  if (g.empty()) return std::nullopt;
  const std::size_t n = g.num_cells();
  if (n >= 0xffffffffu) return std::nullopt;
  if (stamp_.size() != n) {
    stamp_.assign(n, 0);
    parent_.assign(n, 0);
    retreat_.assign(n, 0.0f);
    generation_ = 0;
  }
  best_any_ = 0xffffffffu;
  first_beyond_ = 0xffffffffu;
  best_any_progress_ = -1e300;
  if (++generation_ == 0) {
    std::fill(stamp_.begin(), stamp_.end(), 0);
    generation_ = 1;
  }
  queue_.clear();
  scored_.clear();
  const Eigen::Vector3i size = g.size();
  // Seeds: the start's cell, or (the start sits in the inflated margin near a wall) the free cells
  // within two cells of it.
  const map::Index3 s0 = g.to_index(from);
  for (int r = 0; r <= 2 && queue_.empty(); ++r)
    for (int dz = -r; dz <= r; ++dz)
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const map::Index3 c = s0 + map::Index3(dx, dy, dz);
          if (!g.in_bounds(c) || g.occupied(c)) continue;
          const std::size_t l = g.linear(c);
          if (stamp_[l] == generation_) continue;
          stamp_[l] = generation_;
          parent_[l] = static_cast<std::uint32_t>(l);  // a root
          retreat_[l] = 0.0f;
          queue_.push_back(static_cast<std::uint32_t>(l));
        }
  if (queue_.empty()) return std::nullopt;
  const Eigen::Vector3d to_wp = waypoint - from;
  const double d0 = to_wp.norm();
  const Eigen::Vector3d axis = d0 > 1e-9 ? Eigen::Vector3d(to_wp / d0) : Eigen::Vector3d::UnitX();
  const double reach2 = o.reach_m * o.reach_m;
  const std::int64_t sx = size.x(), sxy = static_cast<std::int64_t>(size.x()) * size.y();
  for (std::size_t head = 0; head < queue_.size() && queue_.size() < o.max_cells; ++head) {
    const std::uint32_t l = queue_[head];
    const std::int64_t z = l / sxy, rem = l % sxy, y = rem / sx, x = rem % sx;
    const Eigen::Vector3d c = g.to_center(map::Index3(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z)));
    const double progress = d0 - (waypoint - c).norm();
    if (progress > best_any_progress_) {
      best_any_progress_ = progress;
      best_any_ = l;
    }
    if (o.beyond_m >= 0 && first_beyond_ == 0xffffffffu && (c - o.beyond_origin).dot(o.beyond_normal) > o.beyond_m)
      first_beyond_ = l;
    // Candidates on every second cell per axis: the admissibility tests cover 8x the volume.
    if (progress >= o.min_progress_m && ((x | y | z) & 1) == 0) {
      const Eigen::Vector3d rel = c - from;
      const double off = (rel - rel.dot(axis) * axis).norm();
      const double back = std::max(0.0, static_cast<double>(retreat_[l]) - o.retreat_free_m);
      scored_.push_back({static_cast<float>(progress - o.offset_weight * off - o.retreat_weight * back), l});
    }
    // 6-neighbours (a tilted gap of the narrowest kind still leaves a 6-connected free core in the
    // inflated map: its free band is at least ~3 cells thick along the grid axes).
    const std::int64_t nb[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (const auto& d : nb) {
      const std::int64_t X = x + d[0], Y = y + d[1], Z = z + d[2];
      if (X < 0 || Y < 0 || Z < 0 || X >= size.x() || Y >= size.y() || Z >= size.z()) continue;
      const std::size_t m = static_cast<std::size_t>(Z * sxy + Y * sx + X);
      if (stamp_[m] == generation_ || g.test(m)) continue;
      stamp_[m] = generation_;
      parent_[m] = l;
      const Eigen::Vector3d cm =
          g.to_center(map::Index3(static_cast<int>(X), static_cast<int>(Y), static_cast<int>(Z)));
      retreat_[m] = std::max(retreat_[l], static_cast<float>((waypoint - cm).norm() - d0));
      if ((cm - from).squaredNorm() > reach2) continue;
      queue_.push_back(static_cast<std::uint32_t>(m));
    }
  }
  const std::size_t visited = queue_.size();
  const std::size_t k = std::min<std::size_t>(scored_.size(), static_cast<std::size_t>(o.candidates));
  std::partial_sort(scored_.begin(), scored_.begin() + static_cast<std::ptrdiff_t>(k), scored_.end(),
                    [](const Scored& a, const Scored& b) { return a.score > b.score; });
  for (std::size_t i = 0; i < k; ++i) {
    const Eigen::Vector3d c = g.to_center(g.unlinear(scored_[i].cell));
    if (!admissible(c)) continue;
    FloodGoal out;
    out.p = c;
    out.progress_m = d0 - (waypoint - c).norm();
    out.retreat_m = retreat_[scored_[i].cell];
    out.visited = visited;
    return out;
  }
  return std::nullopt;
}

FloodFrontier FloodGoalSearch::path_to(const map::DualMap& maps, std::uint32_t cell) const {
  FloodFrontier f;
  if (cell == 0xffffffffu) return f;
  const map::VoxelGrid& g = maps.hrm;
  f.p = g.to_center(g.unlinear(cell));
  std::uint32_t l = cell;
  for (std::size_t guard = 0; guard < queue_.size() + 1; ++guard) {
    f.path.push_back(g.to_center(g.unlinear(l)));
    if (parent_[l] == l) break;
    l = parent_[l];
  }
  std::reverse(f.path.begin(), f.path.end());
  return f;
}

FloodFrontier FloodGoalSearch::farthest(const map::DualMap& maps) const {
  FloodFrontier f = path_to(maps, best_any_);
  if (!f.path.empty()) f.progress_m = best_any_progress_;
  return f;
}

FloodFrontier FloodGoalSearch::beyond(const map::DualMap& maps) const { return path_to(maps, first_beyond_); }

}  // namespace tn::planner::internal
