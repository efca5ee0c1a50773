#include "tn/sitl/offline.hpp"

#include <filesystem>

#include "tn/core/vehicle.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/mapio/pcd.hpp"
#include "tn/planner/planner.hpp"

namespace tn::sitl {

OfflinePlan plan_offline(const OfflineInputs& in, const Expected<planner::Mission>& mission) {
  OfflinePlan out;
  const auto failed = [&](std::string note) {
    out.note = std::move(note);
    return out;
  };
  if (!mission) return failed(mission.status().message());
  if (!in.start) return failed("no start position (no --start and no world YAML)");
  auto vehicle = load_vehicle_config(default_vehicle_config_path());
  if (!vehicle) return failed(vehicle.status().message());
  auto options = planner::load_planner_options(in.planner_config);
  if (!options) return failed(options.status().message());
  std::string cloud_path = in.world_mesh;
  if (in.world && !in.world->cloud_path.empty() && std::filesystem::exists(in.world->cloud_path))
    cloud_path = in.world->cloud_path;
  auto cloud = mapio::load_obstacles(cloud_path);
  if (!cloud) return failed(cloud.status().message());
  map::Aabb bounds;
  for (const auto& p : *cloud) bounds.extend(p);
  if (in.world) bounds = in.world->bounds;
  if (options->bounds_set) bounds = options->bounds;
  auto maps = map::build_dual_map(*cloud, bounds, *vehicle, options->map);
  if (!maps) return failed(maps.status().message());
  planner::Planner planner(*vehicle, *options);
  traj::State from;
  from.p = *in.start;
  double duration = 0, length = 0;
  for (const Eigen::Vector3d& wp : mission->waypoints) {
    traj::State to;
    to.p = wp;
    const planner::PlanResult r = planner.plan(*maps, from, to);
    if (!r.ok) return failed("offline plan failed: " + r.reason.substr(0, 200));
    duration += r.traj.duration();
    length += r.traj.length();
    from = to;
  }
  out.duration_s = duration;
  out.length_m = length;
  return out;
}

}  // namespace tn::sitl
