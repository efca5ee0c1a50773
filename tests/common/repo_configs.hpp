#pragma once
// The repository's own config files (config/vehicle.yaml, config/planner.yaml) as a test loads
// them: a load failure fails the test and leaves the defaults. Needs TN_SOURCE_DIR and gtest.
#include <gtest/gtest.h>

#include <string>

#include "tn/core/vehicle.hpp"
#include "tn/planner/planner.hpp"

namespace tn::test {

inline VehicleConfig repo_vehicle() {
  auto v = load_vehicle_config(std::string(TN_SOURCE_DIR) + "/config/vehicle.yaml");
  EXPECT_TRUE(v.ok()) << v.status().message();
  return v ? *v : VehicleConfig{};
}

inline planner::PlannerOptions repo_planner_options() {
  auto o = planner::load_planner_options(std::string(TN_SOURCE_DIR) + "/config/planner.yaml");
  EXPECT_TRUE(o.ok()) << o.status().message();
  return o ? *o : planner::PlannerOptions{};
}

}  // namespace tn::test
