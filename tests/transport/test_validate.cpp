// Message validators: a good message passes; each broken field gives an error naming topic and field.
#include <gtest/gtest.h>

#include <limits>

#include "tn/map/occupancy.hpp"
#include "tn/transport/map_msgs.hpp"
#include "tn/transport/validate.hpp"

namespace tn::transport {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

template <typename T>
void expect_invalid(const T& msg, const std::string& topic, const std::string& field) {
  Status s = validate(msg);
  ASSERT_FALSE(s.ok()) << field;
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find(topic), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(field), std::string::npos) << s.message();
}

tn_msgs::Odometry good_odometry() {
  tn_msgs::Odometry o;
  o.header().frame_id("world");
  o.child_frame_id("body");
  o.orientation().w(1.0);
  o.position().z(1.0);
  return o;
}

TEST(Validate, Odometry) {
  ASSERT_TRUE(validate(good_odometry()).ok());
  auto o = good_odometry();
  o.orientation().w(0.5);  // not unit
  expect_invalid(o, "tn/odometry", "orientation");
  o = good_odometry();
  o.linear_velocity().y(kNaN);
  expect_invalid(o, "tn/odometry", "linear_velocity.y");
  o = good_odometry();
  o.pose_covariance()[35] = kNaN;
  expect_invalid(o, "tn/odometry", "pose_covariance[35]");
  o = good_odometry();
  o.child_frame_id("");
  expect_invalid(o, "tn/odometry", "child_frame_id");
  // Named topic for ground truth.
  o = good_odometry();
  o.position().x(kNaN);
  Status s = validate(o, topics::kGroundTruth);
  EXPECT_NE(s.message().find("tn/ground_truth: position.x"), std::string::npos) << s.message();
}

TEST(Validate, ImuOrientationOnlyCheckedWhenPresent) {
  tn_msgs::Imu imu;
  EXPECT_TRUE(validate(imu).ok()) << "zero quaternion ignored without has_orientation";
  imu.has_orientation(true);
  expect_invalid(imu, "tn/imu", "orientation");
  imu.orientation().w(1.0);
  EXPECT_TRUE(validate(imu).ok());
  imu.angular_velocity().x(std::numeric_limits<double>::infinity());
  expect_invalid(imu, "tn/imu", "angular_velocity.x");
}

TEST(Validate, PointCloudSizeMatchesCountTimesStride) {
  tn_msgs::PointCloud c;
  c.header().frame_id("lidar");
  c.point_count(10);
  c.point_stride(4);
  c.data().resize(40);
  EXPECT_TRUE(validate(c).ok());
  c.data().resize(39);
  expect_invalid(c, "tn/lidar/points", "data");
  c.data().resize(40);
  c.point_stride(2);
  expect_invalid(c, "tn/lidar/points", "point_stride");
}

tn_msgs::OccupancyLayer layer(std::uint32_t nx, std::uint32_t ny, std::uint32_t nz, double res) {
  tn_msgs::OccupancyLayer l;
  l.resolution(res);
  l.size_x(nx);
  l.size_y(ny);
  l.size_z(nz);
  const std::size_t words = (static_cast<std::size_t>(nx) * ny * nz + 63) / 64;
  l.occupied().assign(words, 0);
  l.known().assign(words, ~0ull);
  return l;
}

TEST(Validate, MapLayersMustHoldExactlyTheirCells) {
  tn_msgs::OccupancyMap m;
  m.header().frame_id("world");
  m.high_res(layer(125, 125, 40, 0.08));  // 625000 cells → 9766 words
  m.low_res(layer(40, 40, 13, 0.25));
  ASSERT_TRUE(validate(m).ok());
  EXPECT_EQ(m.high_res().occupied().size(), 9766u);

  auto bad = m;
  bad.high_res().occupied().pop_back();
  expect_invalid(bad, "tn/map", "high_res.occupied");
  bad = m;
  bad.low_res().known().push_back(0);
  expect_invalid(bad, "tn/map", "low_res.known");
  bad = m;
  bad.low_res().resolution(0);
  expect_invalid(bad, "tn/map", "low_res.resolution");
  bad = m;
  bad.high_res().size_z(0);
  expect_invalid(bad, "tn/map", "high_res");
  bad = m;
  bad.high_res().origin().x(kNaN);
  expect_invalid(bad, "tn/map", "high_res.origin.x");
  bad = m;
  bad.header().frame_id("body");
  expect_invalid(bad, "tn/map", "header.frame_id");
}

// high_res_surface: none, or 3 octets in [0, 254] per occupied high_res cell.
TEST(Validate, MapSurfaceHoldsThreeOctetsPerOccupiedCell) {
  tn_msgs::OccupancyMap m;
  m.header().frame_id("world");
  m.high_res(layer(125, 125, 40, 0.08));
  m.low_res(layer(40, 40, 13, 0.25));
  m.high_res().occupied()[3] = 0b1011;  // 3 occupied cells
  ASSERT_TRUE(validate(m).ok());
  m.high_res_surface().assign(9, 127);
  EXPECT_TRUE(validate(m).ok());
  auto bad = m;
  bad.high_res_surface().pop_back();
  expect_invalid(bad, "tn/map", "high_res_surface");
  bad = m;
  bad.high_res_surface()[4] = 255;
  expect_invalid(bad, "tn/map", "high_res_surface[4]");
}

// A mapper's snapshot (4 × 4 × 2 m at 0.1 / 0.25 m) after one scan of a wall: it has surface points.
map::OccupancySnapshot wall_snapshot() {
  map::OccupancyOptions o;
  o.window_size_m = Eigen::Vector3d(4, 4, 2);
  o.resolution_m = 0.1;
  o.lrm_resolution_m = 0.25;
  auto occ = map::OccupancyMap::create(o);
  EXPECT_TRUE(occ.ok());
  if (!occ.ok()) return {};
  map::PointCloud wall;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 20; ++j) wall.emplace_back(1.234, -1.0 + 0.05 * i + 0.013, -0.5 + 0.05 * j + 0.007);
  EXPECT_TRUE(occ->insert_scan(Eigen::Vector3d(-1, 0, 0), wall, 5).ok());
  return occ->snapshot();
}

// A mapper snapshot with surface points survives to_msg / from_msg exactly.
TEST(MapMsg, SnapshotWithSurfaceRoundTrips) {
  const map::OccupancySnapshot s = wall_snapshot();
  ASSERT_FALSE(s.surface.empty());
  tn_msgs::OccupancyMap msg;
  ASSERT_TRUE(to_msg(s, 1, Eigen::Vector3d::Zero(), msg).ok());
  EXPECT_EQ(msg.high_res_surface().size(), s.surface.size());
  auto back = from_msg(msg, "tn/map");
  ASSERT_TRUE(back.ok()) << back.status().to_string();
  EXPECT_EQ(back->surface, s.surface);
  EXPECT_EQ(back->occupied, s.occupied);
}

// from_msg into a kept snapshot (the planner's map thread): a message whose layers have the wrong
// sizes is refused naming the field, and the same snapshot then converts the next good message
// exactly as a fresh one.
TEST(MapMsg, ConversionIntoAKeptSnapshotRefusesWrongSizes) {
  tn_msgs::OccupancyMap msg;
  ASSERT_TRUE(to_msg(wall_snapshot(), 1, Eigen::Vector3d::Zero(), msg).ok());
  map::OccupancySnapshot kept;
  for (int field = 0; field < 3; ++field) {
    auto bad = msg;
    if (field == 0) bad.high_res().occupied().pop_back();
    if (field == 1) bad.low_res().known().push_back(0);
    if (field == 2) bad.high_res_surface().pop_back();
    const Status st = from_msg(bad, kept, "tn/map");
    EXPECT_FALSE(st.ok()) << field;
    EXPECT_NE(st.message().find("tn/map"), std::string::npos) << st.message();
  }
  ASSERT_TRUE(from_msg(msg, kept, "tn/map").ok());
  auto fresh = from_msg(msg, "tn/map");
  ASSERT_TRUE(fresh.ok());
  EXPECT_EQ(kept.dims, fresh->dims);
  EXPECT_EQ(kept.origin_cell, fresh->origin_cell);
  EXPECT_EQ(kept.occupied, fresh->occupied);
  EXPECT_EQ(kept.known, fresh->known);
  EXPECT_EQ(kept.lrm_occupied, fresh->lrm_occupied);
  EXPECT_EQ(kept.lrm_known, fresh->lrm_known);
  EXPECT_EQ(kept.surface, fresh->surface);
  EXPECT_TRUE(kept.validate().ok());
}

TEST(Validate, MissionControlClock) {
  tn_msgs::Mission mission;
  mission.header().frame_id("world");
  expect_invalid(mission, "tn/mission", "waypoints");
  tn_msgs::Vector3 wp;
  wp.x(3);
  mission.waypoints().push_back(wp);
  EXPECT_TRUE(validate(mission).ok());
  mission.has_speed_limit(true);
  expect_invalid(mission, "tn/mission", "speed_limit_mps");
  mission.speed_limit_mps(2.0);
  EXPECT_TRUE(validate(mission).ok());
  mission.waypoints()[0].z(kNaN);
  expect_invalid(mission, "tn/mission", "waypoints[0].z");

  tn_msgs::ControlCommand cmd;
  cmd.thrust_mps2(9.81);
  cmd.mode(tn_msgs::CONTROL_MODE_RATES);
  EXPECT_TRUE(validate(cmd).ok());
  cmd.thrust_mps2(-1);
  expect_invalid(cmd, "tn/control", "thrust_mps2");
  cmd.thrust_mps2(9.81);
  cmd.mode(static_cast<tn_msgs::ControlMode>(9));
  expect_invalid(cmd, "tn/control", "mode");

  tn_msgs::SimClock clock;
  clock.rate_factor(1.0);
  EXPECT_TRUE(validate(clock).ok());
  clock.rate_factor(-1.0);
  expect_invalid(clock, "tn/clock", "rate_factor");
}

}  // namespace
}  // namespace tn::transport
