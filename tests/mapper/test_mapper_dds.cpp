// Multi-process: tn-mapper alone over SHM DDS. The test publishes odometry (100 Hz) and synthetic
// scans of a wall (10 Hz, sensor frame) and checks that a complete tn/map snapshot arrives and
// matches the scene. Bounded: every wait has a timeout; the child is stopped with SIGTERM.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <thread>

#include "tn/transport/map_msgs.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"

namespace tt = tn::transport;
using Eigen::Vector3d;

namespace {

TEST(MapperDds, PublishesASnapshotThatMatchesTheScans) {
  const int domain = 100 + static_cast<int>(getpid() % 100);
  const std::string profile = std::string(TN_SOURCE_DIR) + "/config/dds/threadneedle-shm.xml";
  setenv("TN_DDS_PROFILE", profile.c_str(), 1);
  setenv("TN_DDS_DOMAIN", std::to_string(domain).c_str(), 1);
  const std::string cfg = std::string(TN_BINARY_DIR) + "/test_mapper_dds.yaml";
  {
    std::ofstream f(cfg);
    f << "occupancy: {window_size: [10, 10, 4], range_cap: 20}\nclock: system\npublish_rate: 10\n"
         "lidar_extrinsic: {translation: [0, 0, 0.1], rpy: [0, 0, 0]}\n";
  }
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string bin = std::string(TN_BINARY_DIR) + "/bin/tn-mapper";
    const std::string veh = std::string(TN_SOURCE_DIR) + "/config/vehicle.yaml";
    execl(bin.c_str(), bin.c_str(), "--config", cfg.c_str(), "--vehicle", veh.c_str(), nullptr);
    _exit(127);
  }
  auto dp = tt::Participant::create({});
  ASSERT_TRUE(dp.ok()) << dp.status().message();
  auto pub_odom = tt::Publisher<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry);
  auto pub_pts = tt::Publisher<tn_msgs::PointCloud>::create(*dp, tt::topics::kLidarPoints);
  auto pub_imu = tt::Publisher<tn_msgs::Imu>::create(*dp, tt::topics::kImu);
  auto sub_map = tt::Subscriber<tn_msgs::OccupancyMap>::create(*dp, tt::topics::kMap);
  ASSERT_TRUE(pub_odom.ok() && pub_pts.ok() && pub_imu.ok() && sub_map.ok());
  EXPECT_TRUE(pub_pts->wait_for_subscribers(1, 10.0)) << "tn-mapper did not start";

  // Scene: a wall at x = 3 (world); vehicle at (0, 0, 1.5), so the sensor is at (0, 0, 1.6).
  const Vector3d body(0, 0, 1.5), sensor = body + Vector3d(0, 0, 0.1);
  std::vector<float> scan;
  for (int iy = -20; iy <= 20; ++iy)
    for (int iz = -10; iz <= 10; ++iz) {
      const Vector3d w(3.0, 0.05 * iy, 1.6 + 0.05 * iz);
      const Vector3d s = w - sensor;  // identity attitude: sensor frame = world axes
      scan.insert(scan.end(), {float(s.x()), float(s.y()), float(s.z()), 50.f});
    }
  // Bad messages must be dropped without crashing the mapper.
  std::vector<float> bad = {1.f, 2.f, 3.f};
  tn::SystemClock clock;
  std::optional<tn_msgs::OccupancyMap> got;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  int tick = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    const tn::TimeNs now = clock.now();
    tn_msgs::Odometry om;
    om.header().stamp_ns(now);
    om.header().frame_id("world");
    om.child_frame_id("body");
    om.position().x(body.x());
    om.position().y(body.y());
    om.position().z(body.z());
    om.orientation().w(1.0);
    ASSERT_TRUE(pub_odom->publish(om).ok());
    tn_msgs::Imu im;
    im.header().stamp_ns(now);
    im.header().frame_id("body");
    im.linear_acceleration().z(9.81);
    (void)pub_imu->publish(im);
    if (tick % 10 == 5) {
      auto cloud = [](tn::TimeNs t, const std::vector<float>& d, std::uint32_t count) {
        tn_msgs::PointCloud pc;
        pc.header().stamp_ns(t);
        pc.header().frame_id("lidar");
        pc.point_count(count);
        pc.point_stride(4);
        pc.data(d);
        return pc;
      };
      const tn_msgs::PointCloud pc = cloud(now - tn::s_to_ns(0.005), scan, std::uint32_t(scan.size() / 4));
      ASSERT_TRUE(pub_pts->publish(pc).ok());
      const tn_msgs::PointCloud pb = cloud(now, bad, 2);  // 2 x 4 floats claimed, 3 sent
      (void)pub_pts->publish(pb);
    }
    if (auto m = sub_map->take_latest()) {
      if (m->map_seq() >= 3) {
        got = std::move(m);
        break;
      }
    }
    ++tick;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, SIGTERM);
  int wstatus = 0;
  for (int i = 0; i < 100 && waitpid(pid, &wstatus, WNOHANG) == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  if (waitpid(pid, &wstatus, WNOHANG) == 0) {
    kill(pid, SIGKILL);
    waitpid(pid, &wstatus, 0);
    ADD_FAILURE() << "tn-mapper did not stop on SIGTERM";
  } else {
    EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << "exit status " << wstatus;
  }
  ASSERT_TRUE(got.has_value()) << "no tn/map snapshot with 3 scans arrived";
  auto snap = tt::from_msg(*got);
  ASSERT_TRUE(snap.ok()) << snap.status().message();
  EXPECT_DOUBLE_EQ(snap->resolution_m, 0.08);
  EXPECT_DOUBLE_EQ(snap->lrm_resolution_m, 0.25);
  auto cell = [&](const Vector3d& p) {
    return snap->state(((p - snap->origin) / snap->resolution_m).array().floor().cast<int>().matrix().eval());
  };
  EXPECT_EQ(cell(Vector3d(3.0, 0.0, 1.6)), tn::map::CellState::kOccupied);
  EXPECT_EQ(cell(Vector3d(1.5, 0.0, 1.6)), tn::map::CellState::kFree);
  EXPECT_EQ(cell(Vector3d(-2.0, 0.0, 1.6)), tn::map::CellState::kUnknown);
  EXPECT_EQ(cell(Vector3d(4.0, 0.0, 1.6)), tn::map::CellState::kUnknown) << "behind the wall";
}

}  // namespace
