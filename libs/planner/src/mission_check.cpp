#include "tn/planner/mission_check.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "tn/core/config.hpp"

namespace tn::planner {

namespace {

/// The nearest known occupied HRM cell centre within `radius` of p, if any.
std::optional<Eigen::Vector3d> occupied_near(const map::OccupancySnapshot& m, const Eigen::Vector3d& p, double radius) {
  const double h = m.resolution_m;
  if (!(h > 0)) return std::nullopt;
  const Eigen::Vector3d rel = (p - m.origin) / h;
  const int reach = static_cast<int>(std::ceil(radius / h)) + 1;
  const Eigen::Vector3i c(static_cast<int>(std::floor(rel.x())), static_cast<int>(std::floor(rel.y())),
                          static_cast<int>(std::floor(rel.z())));
  std::optional<Eigen::Vector3d> best;
  double best_d = radius;
  // A cell counts when any point of it is within radius of p (cell box distance).
  for (int dz = -reach; dz <= reach; ++dz)
    for (int dy = -reach; dy <= reach; ++dy)
      for (int dx = -reach; dx <= reach; ++dx) {
        const Eigen::Vector3i q = c + Eigen::Vector3i(dx, dy, dz);
        if ((q.array() < 0).any() || (q.array() >= m.dims.array()).any()) continue;
        if (m.state(q) != map::CellState::kOccupied) continue;
        const Eigen::Vector3d lo = m.origin + q.cast<double>() * h;
        const Eigen::Vector3d hi = lo + Eigen::Vector3d::Constant(h);
        const Eigen::Vector3d nearest = p.cwiseMax(lo).cwiseMin(hi);
        const double d = (nearest - p).norm();
        if (d <= best_d) {
          best_d = d;
          best = lo + Eigen::Vector3d::Constant(0.5 * h);
        }
      }
  return best;
}

}  // namespace

Status check_mission_waypoints(const Mission& mission, const std::vector<std::string>& where,
                               const std::string& fallback, const map::OccupancySnapshot* map,
                               const MissionCheckOptions& options) {
  if (!(std::isfinite(options.body_radius_m) && options.body_radius_m >= 0))
    return InvalidArgument("mission check: body radius ", options.body_radius_m, " m must be finite and >= 0");
  for (std::size_t i = 0; i < mission.waypoints.size(); ++i) {
    const Eigen::Vector3d& p = mission.waypoints[i];
    const std::string& at = i < where.size() ? where[i] : fallback;
    const std::string field = str("waypoints[", i, "].p");
    if (options.bounds && !options.bounds->contains(p))
      return InvalidArgument(at, ": ", field, " = ", vec_str(p), " is outside the mission bounds ",
                             vec_str(options.bounds->min), " .. ", vec_str(options.bounds->max), " m");
    if (map) {
      if (auto c = occupied_near(*map, p, options.body_radius_m))
        return InvalidArgument(at, ": ", field, " = ", vec_str(p),
                               " is inside a known obstacle of the current map (occupied cell at ", vec_str(*c),
                               " within the body radius ", options.body_radius_m, " m)");
    }
  }
  return Status::Ok();
}

Expected<Mission> parse_checked_mission(const std::string& yaml, const std::string& file,
                                        const map::OccupancySnapshot* map, const MissionCheckOptions& options) {
  auto m = parse_mission(yaml, file);
  if (!m) return m.status();
  // The waypoints' lines, from the same text.
  std::vector<std::string> where;
  if (auto root = ConfigNode::parse(yaml, file)) {
    if (auto seq = root->sequence("waypoints"))
      for (const ConfigNode& w : *seq) where.push_back(w.where("p"));
  }
  TN_RETURN_IF_ERROR(check_mission_waypoints(*m, where, file, map, options));
  return m;
}

Expected<Mission> load_checked_mission(const std::string& path, const map::OccupancySnapshot* map,
                                       const MissionCheckOptions& options) {
  std::ifstream in(path);
  if (!in) return Error(ErrorCode::kNotFound, path, ": cannot open the mission file");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Error(ErrorCode::kIo, path, ": read error");
  return parse_checked_mission(ss.str(), path, map, options);
}

}  // namespace tn::planner
