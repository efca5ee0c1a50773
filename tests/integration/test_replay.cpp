// tn-driver's replay backend, with real processes over shared-memory DDS on a test-unique domain:
//   1. tn-driver (sim backend, `record:` set) runs a short flight in a 1-wall maze with no tracker
//      (its command failsafe holds, then descends) and writes every published sensor sample;
//   2. tn-driver (backend replay) plays the recording into a real tn-mapper while this test listens:
//      every odometry sample and every LiDAR scan arrives identical to the recording (same order,
//      stamps, values bit for bit), and the mapper integrates every replayed scan.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "recording.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/topics.hpp"

namespace tn::itest {
namespace {

namespace fs = std::filesystem;
namespace tt = tn::transport;

void write_variant(const fs::path& from, const fs::path& to,
                   const std::vector<std::pair<std::string, std::string>>& edits) {
  std::string text = ChildProcess::slurp(from.string());
  for (const auto& [a, b] : edits) {
    const auto k = text.find(a);
    ASSERT_NE(k, std::string::npos) << from << " has no '" << a << "'";
    text.replace(k, a.size(), b);
  }
  std::ofstream(to) << text;
}

TEST(Replay, RecordedScansAndOdometryReplayIdenticallyIntoTheMapper) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("tn-replay-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path repo = TN_SOURCE_DIR;
  const std::string profile = (repo / "config/dds/threadneedle-shm.xml").string();
  const int domain = 90 + ::getpid() % 50;
  ::setenv("TN_DDS_PROFILE", profile.c_str(), 1);
  ::setenv("TN_DDS_DOMAIN", std::to_string(domain).c_str(), 1);
  {
    ChildProcess gen({TN_TOOL, "world", "maze", "--walls", "1", "--seed", "1", "--out", (dir / "m").string()},
                     (dir / "world.out").string(), (dir / "world.err").string());
    ASSERT_EQ(gen.wait(60), 0) << gen.err();
  }
  const fs::path rec_file = dir / "sensors.tnrec";
  write_variant(repo / "config/driver.yaml", dir / "record.yaml",
                {{"wait_for_first_command: true", "wait_for_first_command: false"},
                 {"record: \"\"", "record: \"" + rec_file.string() + "\""}});
  {
    ChildProcess rec({TN_DRIVER, "--config", (dir / "record.yaml").string(), "--world", (dir / "m.stl").string(),
                      "--start", "1,0,1.5"},
                     (dir / "record.out").string(), (dir / "record.err").string());
    std::this_thread::sleep_for(std::chrono::seconds(3));
    rec.signal(SIGTERM);
    ASSERT_EQ(rec.wait(20), 0) << rec.err();
  }
  auto recs = tn::driver::read_recording(rec_file.string());
  ASSERT_TRUE(recs.ok()) << recs.status().to_string();
  std::vector<const tn::driver::Record*> odo, scans;
  for (const auto& r : *recs) {
    if (r.topic == tn::driver::RecTopic::kOdometry) odo.push_back(&r);
    if (r.topic == tn::driver::RecTopic::kLidar) scans.push_back(&r);
  }
  ASSERT_GE(scans.size(), 10u);
  ASSERT_GE(odo.size(), 100u);

  // The listener and the mapper, then the replay.
  std::mutex mu;
  std::vector<tt::OdometryFields> got_odo;
  std::vector<tn_msgs::PointCloud> got_scans;
  tt::ParticipantOptions po;
  po.domain_id = domain;
  po.profile_file = profile;
  po.name = "replay-test";
  auto dp = tt::Participant::create(po);
  ASSERT_TRUE(dp.ok()) << dp.status().to_string();
  tt::SubscriberOptions<tn_msgs::Odometry> oo;
  oo.on_sample = [&](const tn_msgs::Odometry& m, const tt::ReceiveInfo&) {
    std::lock_guard<std::mutex> lock(mu);
    got_odo.push_back(tt::odometry_from_msg(m));
  };
  tt::SubscriberOptions<tn_msgs::PointCloud> op;
  op.on_sample = [&](const tn_msgs::PointCloud& m, const tt::ReceiveInfo&) {
    std::lock_guard<std::mutex> lock(mu);
    got_scans.push_back(m);
  };
  auto s_odo = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry, oo);
  auto s_pts = tt::Subscriber<tn_msgs::PointCloud>::create(*dp, tt::topics::kLidarPoints, op);
  ASSERT_TRUE(s_odo.ok() && s_pts.ok());
  ChildProcess mapper({TN_MAPPER, "--config", (repo / "config/mapper.yaml").string()}, (dir / "mapper.out").string(),
                      (dir / "mapper.err").string());
  write_variant(repo / "config/driver.yaml", dir / "replay.yaml",
                {{"backend: sim ", "backend: replay "},
                 {"  file: \"\"", "  file: \"" + rec_file.string() + "\""},
                 {"start_delay: 1.0", "start_delay: 2.5"}});
  ChildProcess replay({TN_DRIVER, "--config", (dir / "replay.yaml").string()}, (dir / "replay.out").string(),
                      (dir / "replay.err").string());
  ASSERT_EQ(replay.wait(60), 0) << replay.err();
  EXPECT_NE(replay.out().find("REPLAY {"), std::string::npos) << replay.out();
  std::this_thread::sleep_for(std::chrono::seconds(1));
  mapper.signal(SIGTERM);
  ASSERT_EQ(mapper.wait(20), 0) << mapper.err();

  std::lock_guard<std::mutex> lock(mu);
  ASSERT_EQ(got_odo.size(), odo.size());
  for (std::size_t i = 0; i < odo.size(); ++i) {
    const auto& d = odo[i]->f64;
    const auto& g = got_odo[i];
    ASSERT_EQ(g.stamp_ns, odo[i]->stamp) << "odometry sample " << i;
    const double gv[13] = {g.position.x(),        g.position.y(),        g.position.z(),         g.orientation.w(),
                           g.orientation.x(),     g.orientation.y(),     g.orientation.z(),      g.linear_velocity.x(),
                           g.linear_velocity.y(), g.linear_velocity.z(), g.angular_velocity.x(), g.angular_velocity.y(),
                           g.angular_velocity.z()};
    for (int k = 0; k < 13; ++k) ASSERT_EQ(gv[k], d[k]) << "odometry sample " << i << " value " << k;
  }
  ASSERT_EQ(got_scans.size(), scans.size());
  for (std::size_t i = 0; i < scans.size(); ++i) {
    const auto& m = got_scans[i];
    ASSERT_EQ(m.header().stamp_ns(), scans[i]->stamp) << "scan " << i;
    ASSERT_EQ(m.header().frame_id(), "lidar");
    ASSERT_EQ(m.point_count(), scans[i]->point_count);
    ASSERT_EQ(m.point_stride(), scans[i]->point_stride);
    ASSERT_EQ(m.data().size(), scans[i]->f32.size());
    ASSERT_EQ(0, std::memcmp(m.data().data(), scans[i]->f32.data(), m.data().size() * sizeof(float))) << "scan " << i;
  }
  // The mapper integrated every replayed scan ("... stopping after N maps, M scans").
  std::smatch sm;
  const std::string mlog = mapper.err() + mapper.out();
  ASSERT_TRUE(std::regex_search(mlog, sm, std::regex("stopping after ([0-9]+) maps, ([0-9]+) scans"))) << mlog;
  EXPECT_EQ(std::stoul(sm[2]), scans.size()) << mlog;
  EXPECT_GT(std::stoul(sm[1]), 0u);
}

}  // namespace
}  // namespace tn::itest
