#include "line_seed.hpp"

#include <cmath>

#include "tn/map/dual_map.hpp"

namespace tn::planner::internal {

std::vector<char> narrow_waypoints(const std::vector<Eigen::Vector3d>& path, const map::VoxelGrid& hrm_raw,
                                   double range_m, std::vector<Eigen::Vector3d>* obstacle_cells) {
  std::vector<char> narrow(path.size(), 0);
  const int radius_cells = static_cast<int>(std::ceil(range_m / hrm_raw.resolution()));
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Eigen::Vector3d& q = path[i];
    const auto oa = map::nearest_occupied(hrm_raw, hrm_raw.to_index(q), radius_cells);
    if (!oa) continue;
    const Eigen::Vector3d ca = hrm_raw.to_center(*oa);
    const Eigen::Vector3d away = q - ca;
    if (away.norm() < 1e-9) continue;
    const auto ob = map::first_occupied_on_ray(hrm_raw, q, away, range_m);
    if (!ob) continue;
    narrow[i] = 1;
    if (obstacle_cells) {
      obstacle_cells->push_back(ca);
      obstacle_cells->push_back(hrm_raw.to_center(*ob));
    }
  }
  return narrow;
}

std::vector<LineSeed> line_seeds(const std::vector<Eigen::Vector3d>& path, const map::VoxelGrid& hrm_raw,
                                 double range_m, double min_length_m, int max_gap) {
  std::vector<LineSeed> seeds;
  const int n = static_cast<int>(path.size());
  const std::vector<char> narrow = narrow_waypoints(path, hrm_raw, range_m, nullptr);
  int i = 0;
  while (i < n) {
    if (!narrow[i]) {
      ++i;
      continue;
    }
    // A cluster: narrow waypoints with gaps of at most max_gap others between them.
    int first = i, last = i, gap = 0;
    for (int k = i + 1; k < n; ++k) {
      if (narrow[k]) {
        last = k;
        gap = 0;
      } else if (++gap > max_gap) {
        break;
      }
    }
    i = last + 1;
    std::vector<Eigen::Vector3d> cells;
    int count = 0;
    Eigen::Vector3d dir_sum = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> members;
    for (int k = first; k <= last; ++k) {
      if (!narrow[k]) continue;
      ++count;
      members.push_back(path[k]);
      // Mean direction of travel through the narrow waypoints (central differences along the path).
      const Eigen::Vector3d t = path[std::min(k + 1, n - 1)] - path[std::max(k - 1, 0)];
      if (t.norm() > 1e-9) dir_sum += t.normalized();
    }
    if (count < 2 || dir_sum.norm() < 1e-9) continue;
    // O: the obstacle cells of the members.
    std::vector<Eigen::Vector3d> member_path(members);
    narrow_waypoints(member_path, hrm_raw, range_m, &cells);
    LineSeed s;
    s.direction = dir_sum.normalized();
    s.first = first;
    s.last = last;
    s.count = count;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& o : cells) c += o;
    c /= static_cast<double>(std::max<std::size_t>(1, cells.size()));
    double lo = 1e300, hi = -1e300;
    for (const auto& m : members) {
      const double t = (m - c).dot(s.direction);
      lo = std::min(lo, t);
      hi = std::max(hi, t);
    }
    // Centre the seed at the centre of O, across the narrow place; length from N's extent.
    const double len = std::max(hi - lo, min_length_m);
    const double mid_t = 0.5 * (lo + hi);
    // The midpoint lies on the line through c along the direction, at the middle of N's extent.
    s.midpoint = c + mid_t * s.direction;
    s.length = len;
    seeds.push_back(s);
  }
  return seeds;
}

}  // namespace tn::planner::internal
