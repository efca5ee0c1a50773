#pragma once
// The offline plan a flight is measured against: the same mission planned on the world's full
// cloud with the same planner and vehicle configs, from rest to rest through every waypoint in turn.
#include <Eigen/Core>
#include <optional>
#include <string>

#include "tn/core/status.hpp"
#include "tn/map/world.hpp"
#include "tn/planner/receding.hpp"
#include "tn/sitl/score.hpp"

namespace tn::sitl {

struct OfflineInputs {
  std::string world_mesh;                ///< The flight's STL (the cloud if the world YAML names none).
  std::optional<map::WorldInfo> world;   ///< Its YAML: cloud path and bounds.
  std::optional<Eigen::Vector3d> start;  ///< [m]; none: no offline plan.
  std::string planner_config;            ///< config/planner.yaml of the flight.
};

/// Plans `mission`; a failure is the note (never an error: the flight is scored without ratios).
OfflinePlan plan_offline(const OfflineInputs& in, const Expected<planner::Mission>& mission);

}  // namespace tn::sitl
