// tn-mapper's core without DDS: odometry interpolation, the LiDAR extrinsic, sliding window, drops.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tn/mapper/mapper_core.hpp"
#include "tn/mapper/mapper_node.hpp"

namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;
using tn::mapper::MapperCore;
using tn::mapper::MapperOptions;
using tn::mapper::PoseBuffer;
using tn::mapper::StampedPose;

StampedPose pose(double t, const Vector3d& p, double yaw = 0) {
  return {tn::s_to_ns(t), p, Quaterniond(Eigen::AngleAxisd(yaw, Vector3d::UnitZ()))};
}

TEST(PoseBuffer, InterpolatesBetweenBracketingSamples) {
  PoseBuffer b(1.0);
  EXPECT_TRUE(b.push(pose(1.00, Vector3d(0, 0, 1), 0)));
  EXPECT_TRUE(b.push(pose(1.01, Vector3d(0.1, 0, 1), 0.2)));
  EXPECT_FALSE(b.push(pose(1.005, Vector3d(0, 0, 0))));  // out of order
  StampedPose nan = pose(1.02, Vector3d(std::nan(""), 0, 0));
  EXPECT_FALSE(b.push(nan));
  StampedPose out;
  ASSERT_EQ(b.at(tn::s_to_ns(1.0025), 0.05, out), PoseBuffer::Lookup::kOk);
  EXPECT_NEAR(out.p.x(), 0.025, 1e-9);
  EXPECT_NEAR(Eigen::AngleAxisd(out.q).angle(), 0.05, 1e-9);
  EXPECT_EQ(b.at(tn::s_to_ns(1.02), 0.05, out), PoseBuffer::Lookup::kWait);
  EXPECT_EQ(b.at(tn::s_to_ns(0.9), 0.05, out), PoseBuffer::Lookup::kMissing);
  EXPECT_EQ(b.at(tn::s_to_ns(1.005), 0.005, out), PoseBuffer::Lookup::kMissing);  // gap too large
  for (int i = 2; i < 300; ++i) b.push(pose(1.0 + 0.01 * i, Vector3d::Zero()));
  EXPECT_LE(b.size(), 102u);  // ~1 s of 100 Hz history
}

MapperOptions options() {
  MapperOptions o;
  o.occupancy.window_size_m = Vector3d(8, 8, 4);
  o.lidar_translation_m = Vector3d(0.1, 0, 0.05);
  o.lidar_rpy_deg = Vector3d(0, 0, 90);  // sensor x looks along body y
  return o;
}

TEST(MapperCore, UsesTheExtrinsicAndTheInterpolatedPose) {
  auto core = MapperCore::create(options());
  ASSERT_TRUE(core.ok()) << core.status().message();
  core->add_odometry(pose(0.0, Vector3d(0, 0, 1.5), 0));
  // A scan stamped before odometry reached it waits.
  tn::map::PointCloud pts = {Vector3d(2.0, 0, 0)};  // 2 m along sensor x
  EXPECT_EQ(core->insert(tn::s_to_ns(0.005), pts, false), MapperCore::Insert::kWait);
  core->add_odometry(pose(0.01, Vector3d(0.2, 0, 1.5), 0));
  ASSERT_EQ(core->insert(tn::s_to_ns(0.005), pts, false), MapperCore::Insert::kInserted);
  // Body at (0.1, 0, 1.5), yaw 0: sensor at (0.2, 0, 1.55) looking along world +y → hit at (0.2, 2, 1.55).
  EXPECT_EQ(core->map().state(Vector3d(0.2, 2.0, 1.55)), tn::map::CellState::kOccupied);
  EXPECT_EQ(core->map().state(Vector3d(0.2, 1.0, 1.55)), tn::map::CellState::kFree);
  EXPECT_EQ(core->map().state(Vector3d(2.1, 0.0, 1.5)), tn::map::CellState::kUnknown);
  EXPECT_EQ(core->map_seq(), 1u);
}

TEST(MapperCore, DropsScansWithoutPoseAndCountsBadPoints) {
  auto core = MapperCore::create(options());
  ASSERT_TRUE(core.ok());
  tn::map::PointCloud pts = {Vector3d(1, 0, 0), Vector3d(std::nan(""), 0, 0),
                             Vector3d(std::numeric_limits<double>::infinity(), 0, 0)};
  core->add_odometry(pose(1.0, Vector3d(0, 0, 1.5)));
  core->add_odometry(pose(1.01, Vector3d(0, 0, 1.5)));
  EXPECT_EQ(core->insert(tn::s_to_ns(0.5), pts, false), MapperCore::Insert::kDropped);  // older than the buffer
  EXPECT_EQ(core->insert(tn::s_to_ns(3.0), pts, false), MapperCore::Insert::kDropped);  // odometry far behind
  EXPECT_EQ(core->counters().scans_no_pose, 2u);
  EXPECT_EQ(core->insert(tn::s_to_ns(1.01), pts, false), MapperCore::Insert::kInserted);
  EXPECT_EQ(core->counters().points_ignored, 2u);
}

TEST(MapperCore, TheWindowFollowsTheVehicle) {
  auto core = MapperCore::create(options());
  ASSERT_TRUE(core.ok());
  core->add_odometry(pose(0.0, Vector3d(0, 0, 1.5)));
  tn::map::PointCloud pts = {Vector3d(1, 0, 0)};
  ASSERT_EQ(core->insert(0, pts, false), MapperCore::Insert::kInserted);
  core->add_odometry(pose(0.1, Vector3d(20, 0, 1.5)));
  ASSERT_EQ(core->insert(tn::s_to_ns(0.1), pts, false), MapperCore::Insert::kInserted);
  const Vector3d c = 0.5 * (core->map().origin() + core->map().max_corner());
  EXPECT_LT((c - Vector3d(20, 0, 1.5)).norm(), 0.2);
  EXPECT_LT((core->window_center() - Vector3d(20, 0, 1.5)).norm(), 1e-12);
}

TEST(MapperOptions, LoadsTheRepositoryConfig) {
  auto root = tn::ConfigNode::load_file(std::string(TN_SOURCE_DIR) + "/config/mapper.yaml");
  ASSERT_TRUE(root.ok()) << root.status().message();
  MapperOptions o;
  tn::VehicleConfig v;
  ASSERT_TRUE(o.load(*root, v).ok());
  EXPECT_DOUBLE_EQ(o.occupancy.resolution_m, v.half_height_m);
  EXPECT_DOUBLE_EQ(o.occupancy.lrm_resolution_m, v.radius_m);
  EXPECT_GE(o.publish_rate_hz, 5.0);
}

}  // namespace

TEST(MapperCore, StartFreeRadiusFreesOnlyUnknownCellsAroundTheFirstPose) {
  MapperOptions o = options();
  o.lidar_translation_m = Vector3d::Zero();
  o.lidar_rpy_deg = Vector3d::Zero();
  o.start_free_radius_m = 0.6;
  auto core = MapperCore::create(o);
  ASSERT_TRUE(core.ok()) << core.status().message();
  core->add_odometry(pose(0.0, Vector3d(0, 0, 1.5)));
  core->add_odometry(pose(0.01, Vector3d(0, 0, 1.5)));
  // One return 0.4 m below the body (inside the radius): it stays occupied; the rest of the ball,
  // never seen by a ray, becomes free; beyond the radius stays unknown.
  tn::map::PointCloud pts = {Vector3d(0, 0, -0.4)};
  ASSERT_EQ(core->insert(tn::s_to_ns(0.005), pts, false), MapperCore::Insert::kInserted);
  EXPECT_EQ(core->map().state(Vector3d(0, 0, 1.1)), tn::map::CellState::kOccupied);
  EXPECT_EQ(core->map().state(Vector3d(0.3, 0.2, 1.3)), tn::map::CellState::kFree);
  EXPECT_EQ(core->map().state(Vector3d(-0.35, -0.3, 1.7)), tn::map::CellState::kFree);
  EXPECT_EQ(core->map().state(Vector3d(0.8, 0, 1.5)), tn::map::CellState::kUnknown);
  // Only with the first scan: a later scan leaves unknown cells unknown.
  core->add_odometry(pose(0.02, Vector3d(2, 0, 1.5)));
  core->add_odometry(pose(0.03, Vector3d(2, 0, 1.5)));
  ASSERT_EQ(core->insert(tn::s_to_ns(0.025), pts, false), MapperCore::Insert::kInserted);
  EXPECT_EQ(core->map().state(Vector3d(2.3, 0.2, 1.7)), tn::map::CellState::kUnknown);
}

TEST(MapperCore, BodyFreeRadiusFreesUnknownCellsAroundEveryScanPose) {
  MapperOptions o = options();
  o.lidar_translation_m = Vector3d::Zero();
  o.lidar_rpy_deg = Vector3d::Zero();
  o.body_free_radius_m = 0.3;
  auto core = MapperCore::create(o);
  ASSERT_TRUE(core.ok()) << core.status().message();
  core->add_odometry(pose(0.0, Vector3d(0, 0, 1.5)));
  core->add_odometry(pose(0.01, Vector3d(0, 0, 1.5)));
  core->add_odometry(pose(0.02, Vector3d(2, 0, 1.5)));
  core->add_odometry(pose(0.03, Vector3d(2, 0, 1.5)));
  // A return 0.2 m below the second pose (inside the radius) stays occupied.
  tn::map::PointCloud pts = {Vector3d(0, 0, -0.2)};
  ASSERT_EQ(core->insert(tn::s_to_ns(0.005), pts, false), MapperCore::Insert::kInserted);
  ASSERT_EQ(core->insert(tn::s_to_ns(0.025), pts, false), MapperCore::Insert::kInserted);
  for (const Vector3d& c : {Vector3d(0, 0, 1.5), Vector3d(2, 0, 1.5)}) {
    EXPECT_EQ(core->map().state(c + Vector3d(0.15, 0.15, 0.1)), tn::map::CellState::kFree) << c.transpose();
    EXPECT_EQ(core->map().state(c + Vector3d(-0.2, 0.1, 0.0)), tn::map::CellState::kFree) << c.transpose();
    EXPECT_EQ(core->map().state(c + Vector3d(0, 0, -0.2)), tn::map::CellState::kOccupied) << c.transpose();
    EXPECT_EQ(core->map().state(c + Vector3d(0.5, 0.0, 0.0)), tn::map::CellState::kUnknown) << c.transpose();
  }
  // Between the two poses nothing is assumed.
  EXPECT_EQ(core->map().state(Vector3d(1.0, 0, 1.5)), tn::map::CellState::kUnknown);
}

namespace {

// MapperNode: the daemon's loop around the core (the inboxes, the wait for odometry, when the
// window is due, the heartbeat's health).
TEST(MapperNode, ScansWaitForOdometryThenTheWindowIsDueOnce) {
  auto node_or = tn::mapper::MapperNode::create(options());
  ASSERT_TRUE(node_or.ok()) << node_or.status().message();
  tn::mapper::MapperNode& node = **node_or;
  EXPECT_EQ(node.health(0), tn::Health::kStarting);
  node.push_odometry(pose(0.0, Vector3d(0, 0, 1.5), 0));
  node.push_scan(tn::s_to_ns(0.005), false, {Vector3d(2.0, 0, 0)}, 0);
  node.step(tn::s_to_ns(0.01));  // odometry has not reached the stamp: the scan waits
  EXPECT_FALSE(node.map_due());
  node.push_odometry(pose(0.01, Vector3d(0.2, 0, 1.5), 0));
  node.step(tn::s_to_ns(0.02));
  ASSERT_TRUE(node.map_due());
  node.map_published(true, 0.001);
  EXPECT_FALSE(node.map_due());
  EXPECT_EQ(node.published(), 1u);
  node.note_imu(tn::s_to_ns(0.01));
  EXPECT_EQ(node.health(tn::s_to_ns(0.02)), tn::Health::kRunning);
  EXPECT_EQ(node.health(tn::s_to_ns(5.0)), tn::Health::kDegraded);  // IMU and odometry stale
  EXPECT_NE(node.heartbeat_detail(tn::s_to_ns(5.0), {}).find("imu stale"), std::string::npos);
}

TEST(MapperNode, KeepsAtMostFourPendingScans) {
  auto node_or = tn::mapper::MapperNode::create(options());
  ASSERT_TRUE(node_or.ok());
  for (int i = 0; i < 6; ++i) (*node_or)->push_scan(i, false, {Vector3d(1, 0, 0)}, 0);
  EXPECT_NE((*node_or)->heartbeat_detail(0, {}).find("overflow 2"), std::string::npos);
}

}  // namespace
