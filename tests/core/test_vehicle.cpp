#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "tn/core/vehicle.hpp"

namespace {

std::string write_tmp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Vehicle, RepoFileLoadsWithDocumentedDefaults) {
  auto v = tn::load_vehicle_config(std::string(TN_SOURCE_DIR) + "/config/vehicle.yaml");
  ASSERT_TRUE(v.ok()) << v.status().message();
  EXPECT_DOUBLE_EQ(v->radius_m, 0.25);
  EXPECT_DOUBLE_EQ(v->half_height_m, 0.08);
  EXPECT_DOUBLE_EQ(v->v_max_mps, 6.0);
  EXPECT_DOUBLE_EQ(v->a_max_mps2, 20.0);
  EXPECT_DOUBLE_EQ(v->j_max_mps3, 100.0);
  EXPECT_NEAR(v->thrust_max_mps2 / tn::kGravity, 3.0, 1e-9);
  EXPECT_DOUBLE_EQ(v->body_rate_max_radps, 8.0);
}

TEST(Vehicle, RejectsBadValuesNamingFileLineField) {
  const auto p = write_tmp("v1.yaml", "body:\n  radius: 0.25\nlimits:\n  v_max: -3\n");
  auto v = tn::load_vehicle_config(p);
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.status().message(), p + ":4: limits.v_max = -3 is outside (0, 30] m/s");
}

TEST(Vehicle, RejectsUnknownKeyAndCrossFieldViolations) {
  const auto p = write_tmp("v2.yaml", "body:\n  radius: 0.25\n  halfheight: 0.1\n");
  auto v = tn::load_vehicle_config(p);
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.status().message(), p + ":3: unknown key 'body.halfheight'");
  const auto q = write_tmp("v3.yaml", "body:\n  radius: 0.1\n  half_height: 0.2\n");
  auto w = tn::load_vehicle_config(q);
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.status().message(), q + ": body.half_height = 0.2 must not exceed body.radius = 0.1 m");
}

}  // namespace
