#pragma once
// Checking a mission file against what the planner knows before it replaces the running mission
// (tn-planner's live mission-file changes, `tn mission check`).
//
//   MissionCheckOptions o;  o.body_radius_m = vehicle.radius_m;  o.bounds = fence;   // optional
//   auto m = load_checked_mission("config/missions/maze3.yaml", &snapshot, o);
//   if (!m) log(m.status().message());   // "m.yaml:7: waypoints[1].p = (3, 1.5, 1) is inside a known obstacle ..."
//
// On top of load_mission (YAML, unknown keys, finite waypoints, limits in range), every waypoint
//   * lies inside `bounds` (when set: the flight volume / geofence of the deployment), and
//   * has no KNOWN OCCUPIED cell of the current map (HRM layer of the snapshot) within the body
//     radius: the body could never be at rest there. Unknown space is allowed (it may be free).
// Errors name the file, the waypoint's line and the field, like the loader's.

#include <optional>
#include <string>

#include "tn/core/status.hpp"
#include "tn/map/aabb.hpp"
#include "tn/map/occupancy.hpp"
#include "tn/planner/receding.hpp"

namespace tn::planner {

struct MissionCheckOptions {
  double body_radius_m = 0.25;      ///< Clearance from known occupied cells [m], >= 0.
  std::optional<map::Aabb> bounds;  ///< Waypoints must lie in this closed box [m] (unset: no fence).
};

/// Parses `yaml` (named `file` in messages) with parse_mission and checks its waypoints against
/// `map` (nullptr: no map yet, only the bounds are checked) and the options.
Expected<Mission> parse_checked_mission(const std::string& yaml, const std::string& file,
                                        const map::OccupancySnapshot* map, const MissionCheckOptions& options);
/// Reads the file once and does the same.
Expected<Mission> load_checked_mission(const std::string& path, const map::OccupancySnapshot* map,
                                       const MissionCheckOptions& options);

/// The checks alone on a parsed mission; `where[i]` is "file:line" of waypoint i (may be shorter:
/// then `fallback` is used). OK when every waypoint passes.
Status check_mission_waypoints(const Mission& mission, const std::vector<std::string>& where,
                               const std::string& fallback, const map::OccupancySnapshot* map,
                               const MissionCheckOptions& options);

}  // namespace tn::planner
