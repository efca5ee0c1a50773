// The guards the fault tests rely on, as units: tn::planner mission checks against the map
// (libs/planner mission_check) and tn::transport::OdometryGate (jumps, old stamps, NaN).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tn/planner/mission_check.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/validate.hpp"

namespace {

namespace tp = tn::planner;
namespace tt = tn::transport;

/// A 4 x 4 x 2 m window at 0.1 m, all known free except a 0.2 m thick wall at x in [2.0, 2.2).
tn::map::OccupancySnapshot wall_map() {
  tn::map::OccupancySnapshot s;
  s.resolution_m = 0.1;
  s.dims = Eigen::Vector3i(40, 40, 20);
  s.origin = Eigen::Vector3d::Zero();
  const std::size_t cells = 40 * 40 * 20, words = (cells + 63) / 64;
  s.occupied.assign(words, 0);
  s.known.assign(words, 0);
  for (int z = 0; z < 20; ++z)
    for (int y = 0; y < 40; ++y)
      for (int x = 0; x < 40; ++x) {
        const std::size_t l = (static_cast<std::size_t>(z) * 40 + y) * 40 + x;
        if (y >= 30) continue;  // y >= 3 m: unknown
        s.known[l >> 6] |= 1ull << (l & 63);
        if (x == 20 || x == 21) s.occupied[l >> 6] |= 1ull << (l & 63);
      }
  return s;
}

const char* kGood = "name: t\nid: 3\nwaypoints:\n  - {p: [1.0, 1.0, 1.0]}\n  - {p: [3.5, 1.0, 1.0]}\n";

TEST(MissionCheck, AGoodMissionPasses) {
  const auto map = wall_map();
  tp::MissionCheckOptions o;
  auto m = tp::parse_checked_mission(kGood, "m.yaml", &map, o);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->id, 3u);
  EXPECT_EQ(m->waypoints.size(), 2u);
}

TEST(MissionCheck, AWaypointInsideAKnownObstacleNamesFileLineAndField) {
  const auto map = wall_map();
  tp::MissionCheckOptions o;
  o.body_radius_m = 0.25;
  // Waypoint 1 is 0.15 m before the wall: the body sphere reaches into it.
  auto m = tp::parse_checked_mission("name: t\nwaypoints:\n  - {p: [1.0, 1.0, 1.0]}\n  - {p: [1.85, 1.0, 1.0]}\n",
                                     "m.yaml", &map, o);
  ASSERT_FALSE(m.ok());
  const std::string msg = m.status().message();
  EXPECT_NE(msg.find("m.yaml:4: waypoints[1].p"), std::string::npos) << msg;
  EXPECT_NE(msg.find("inside a known obstacle"), std::string::npos) << msg;
  // Unknown space is not an obstacle; far enough from the wall is fine.
  EXPECT_TRUE(tp::parse_checked_mission("waypoints:\n  - {p: [1.0, 3.5, 1.0]}\n", "m.yaml", &map, o).ok());
  EXPECT_TRUE(tp::parse_checked_mission("waypoints:\n  - {p: [1.7, 1.0, 1.0]}\n", "m.yaml", &map, o).ok());
  // Without a map only the loader's checks (and the bounds) apply.
  EXPECT_TRUE(tp::parse_checked_mission("waypoints:\n  - {p: [2.1, 1.0, 1.0]}\n", "m.yaml", nullptr, o).ok());
}

TEST(MissionCheck, OutsideTheBoundsAndLoaderErrorsNameFileLineAndField) {
  tp::MissionCheckOptions o;
  tn::map::Aabb box;
  box.min = Eigen::Vector3d(0, -2, 0.3);
  box.max = Eigen::Vector3d(10, 2, 2.5);
  o.bounds = box;
  auto out = tp::parse_checked_mission("waypoints:\n  - {p: [1.0, 0.0, 1.0]}\n  - {p: [5.0, 0.0, 3.0]}\n", "f.yaml",
                                       nullptr, o);
  ASSERT_FALSE(out.ok());
  EXPECT_NE(out.status().message().find("f.yaml:3: waypoints[1].p"), std::string::npos) << out.status().message();
  EXPECT_NE(out.status().message().find("outside the mission bounds"), std::string::npos);
  auto unknown = tp::parse_checked_mission("waypoints:\n  - {p: [1.0, 0.0, 1.0]}\nspeed: 3\n", "f.yaml", nullptr, o);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("f.yaml:3"), std::string::npos) << unknown.status().message();
  EXPECT_NE(unknown.status().message().find("speed"), std::string::npos);
  auto limit =
      tp::parse_checked_mission("speed_limit: 50\nwaypoints:\n  - {p: [1.0, 0.0, 1.0]}\n", "f.yaml", nullptr, o);
  ASSERT_FALSE(limit.ok());
  EXPECT_NE(limit.status().message().find("f.yaml:1"), std::string::npos) << limit.status().message();
  auto yaml = tp::parse_checked_mission("waypoints: [\n", "f.yaml", nullptr, o);
  ASSERT_FALSE(yaml.ok());
  EXPECT_NE(yaml.status().message().find("f.yaml"), std::string::npos);
  auto missing = tp::load_checked_mission("/nonexistent/m.yaml", nullptr, o);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("/nonexistent/m.yaml"), std::string::npos);
}

tn_msgs::Odometry odom(tn::TimeNs t, double x, double vx = 0) {
  tt::OdometryFields f;
  f.stamp_ns = t;
  f.position = Eigen::Vector3d(x, 0, 1);
  f.linear_velocity = Eigen::Vector3d(vx, 0, 0);
  tn_msgs::Odometry m;
  tt::fill_odometry(f, "world", "body", m);
  return m;
}

TEST(OdometryGate, JumpsOldStampsAndNaNAreRejectedRepeatsAndSteadyMotionPass) {
  tt::OdometryGate gate;  // 30 m/s + 0.5 m
  const tn::TimeNs ms = 1'000'000;
  EXPECT_TRUE(gate.check(odom(10 * ms, 0.0)).ok());
  EXPECT_TRUE(gate.check(odom(10 * ms, 0.0)).ok());  // identical repeat
  EXPECT_TRUE(gate.check(odom(20 * ms, 0.02, 2)).ok());
  const auto jump = gate.check(odom(21 * ms, 20.0));
  ASSERT_FALSE(jump.ok());
  EXPECT_NE(jump.message().find("tn/odometry: position jumped"), std::string::npos) << jump.message();
  const auto old = gate.check(odom(5 * ms, 0.3));
  ASSERT_FALSE(old.ok());
  EXPECT_NE(old.message().find("header.stamp_ns"), std::string::npos) << old.message();
  auto nan = odom(30 * ms, 0.0);
  nan.position().x(std::numeric_limits<double>::quiet_NaN());
  const auto n = gate.check(nan);
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.message().find("position.x"), std::string::npos) << n.message();
  EXPECT_FALSE(gate.check(odom(31 * ms, 0.0, 100.0)).ok());  // speed beyond 30 m/s
  EXPECT_TRUE(gate.check(odom(40 * ms, 0.04, 2)).ok());      // the real track goes on
  EXPECT_EQ(gate.jumps(), 2u);
  EXPECT_EQ(gate.stale(), 1u);
}

TEST(OdometryGate, ReanchorsAfterAStreakAndAfterReset) {
  tt::OdometryGate::Options o;
  o.reanchor_after = 5;
  tt::OdometryGate gate(o);
  const tn::TimeNs ms = 1'000'000;
  ASSERT_TRUE(gate.check(odom(10 * ms, 0.0)).ok());
  // The source moved for real (e.g. a reset far away): after 5 rejections in a row it is accepted.
  int rejected = 0;
  for (int i = 1; i <= 5; ++i) rejected += gate.check(odom((10 + i) * ms, 100.0)).ok() ? 0 : 1;
  EXPECT_EQ(rejected, 4);
  EXPECT_EQ(gate.reanchors(), 1u);
  EXPECT_TRUE(gate.check(odom(20 * ms, 100.01)).ok());
  gate.reset();
  EXPECT_TRUE(gate.check(odom(1 * ms, -5.0)).ok());  // a new simulation: clock and place start over
}

}  // namespace
