// Real tn-driver and tn-tracker processes over shared-memory DDS (config/dds/threadneedle-shm.xml)
// on a test-unique domain, observed and driven from this process's own participant:
//   - the driver alone, commanded "motors off" (DISARMED: zero thrust), free-falls at g (within 1 %);
//   - with no trajectory the tracker holds the hover start (altitude within 0.1 m over 3 s);
//   - a verified 2 m rest-to-rest trajectory published on tn/trajectory is flown within 10 cm RMS
//     and ends at its end, with no contact in a walled room; an invalid one before it is dropped
//     and counted; LiDAR scans of the room arrive in the sensor frame;
//   - a body started against a wall is reported as one contact episode (log, heartbeat, summary);
//   - SIGTERM ends both with exit 0 and no /dev/shm port files of the domain left behind.
// The simulator runs at rate_factor 0.5 so a loaded 2-core machine keeps up.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "test_support.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/mesh.hpp"
#include "tn/trajectory/lqmt.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/topics.hpp"
#include "tn/transport/trajectory_msg.hpp"

namespace tn::itest {
namespace {

namespace tt = tn::transport;
constexpr double kRate = 0.5;  // sim seconds per wall second

struct Truth {
  TimeNs t;
  Eigen::Vector3d p, v;
};

/// The test's side of the bus: records ground truth, the clock, heartbeats and clouds; publishes
/// trajectories, planner heartbeats and (driver-only tests) control commands.
class Probe {
 public:
  static std::unique_ptr<Probe> create(int domain, const std::string& profile) {
    auto p = std::unique_ptr<Probe>(new Probe);
    tt::ParticipantOptions o;
    o.domain_id = domain;
    o.profile_file = profile;
    o.name = "integration-test";
    auto dp = tt::Participant::create(o);
    if (!dp) {
      ADD_FAILURE() << dp.status().to_string();
      return nullptr;
    }
    Probe* self = p.get();
    tt::SubscriberOptions<tn_msgs::Odometry> to;
    to.on_sample = [self](const tn_msgs::Odometry& m, const tt::ReceiveInfo&) {
      std::lock_guard<std::mutex> lock(self->mu_);
      self->truth_.push_back({m.header().stamp_ns(), tt::from_msg(m.position()), tt::from_msg(m.linear_velocity())});
    };
    tt::SubscriberOptions<tn_msgs::SimClock> co;
    co.on_sample = [self](const tn_msgs::SimClock& m, const tt::ReceiveInfo&) {
      std::lock_guard<std::mutex> lock(self->mu_);
      self->sim_now_ = std::max(self->sim_now_, m.stamp_ns());
      if (m.rate_factor() > 0) self->running_ = true;
    };
    tt::SubscriberOptions<tn_msgs::Heartbeat> ho;
    ho.on_sample = [self](const tn_msgs::Heartbeat& m, const tt::ReceiveInfo&) {
      std::lock_guard<std::mutex> lock(self->mu_);
      if (m.node_name() == "tn-tracker") self->tracker_details_.push_back(m.detail());
      if (m.node_name() == "tn-driver") self->driver_detail_ = m.detail();
    };
    tt::SubscriberOptions<tn_msgs::PointCloud> po;
    po.on_sample = [self](const tn_msgs::PointCloud& m, const tt::ReceiveInfo&) {
      std::lock_guard<std::mutex> lock(self->mu_);
      ++self->clouds_;
      if (m.header().frame_id() != "lidar" || m.point_stride() != 4) ++self->bad_clouds_;
      self->min_cloud_points_ = std::min<std::uint64_t>(self->min_cloud_points_, m.point_count());
      for (std::uint32_t i = 0; i < m.point_count(); ++i) {
        const float* q = m.data().data() + 4 * i;
        self->max_point_range_ =
            std::max(self->max_point_range_, static_cast<double>(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])));
      }
    };
    auto truth = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kGroundTruth, to);
    auto clock = tt::Subscriber<tn_msgs::SimClock>::create(*dp, tt::topics::kClock, co);
    auto hb = tt::Subscriber<tn_msgs::Heartbeat>::create(*dp, tt::topics::kHeartbeat, ho);
    auto cloud = tt::Subscriber<tn_msgs::PointCloud>::create(*dp, tt::topics::kLidarPoints, po);
    auto traj = tt::Publisher<tn_msgs::Trajectory>::create(*dp, tt::topics::kTrajectory);
    auto phb = tt::Publisher<tn_msgs::Heartbeat>::create(*dp, tt::topics::kHeartbeat);
    auto ctl = tt::Publisher<tn_msgs::ControlCommand>::create(*dp, tt::topics::kControl);
    for (const Status* s : {&truth.status(), &clock.status(), &hb.status(), &cloud.status(), &traj.status(),
                            &phb.status(), &ctl.status()})
      if (!s->ok()) {
        ADD_FAILURE() << s->to_string();
        return nullptr;
      }
    p->truth_sub_.emplace(std::move(*truth));
    p->clock_sub_.emplace(std::move(*clock));
    p->hb_sub_.emplace(std::move(*hb));
    p->cloud_sub_.emplace(std::move(*cloud));
    p->traj_pub_.emplace(std::move(*traj));
    p->hb_pub_.emplace(std::move(*phb));
    p->control_pub_.emplace(std::move(*ctl));
    return p;
  }

  /// Forgets the clock, the recorded ground truth and the clouds (before a new simulation).
  void reset_recording() {
    std::lock_guard<std::mutex> lock(mu_);
    sim_now_ = 0;
    running_ = false;
    truth_.clear();
  }
  TimeNs sim_now() const {
    std::lock_guard<std::mutex> lock(mu_);
    return sim_now_;
  }
  bool running() const {
    std::lock_guard<std::mutex> lock(mu_);
    return running_;
  }
  std::vector<Truth> truth() const {
    std::lock_guard<std::mutex> lock(mu_);
    return truth_;
  }
  bool tracker_said(const std::string& needle) const {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& d : tracker_details_)
      if (d.find(needle) != std::string::npos) return true;
    return false;
  }
  std::string driver_detail() const {
    std::lock_guard<std::mutex> lock(mu_);
    return driver_detail_;
  }
  std::uint64_t clouds() const {
    std::lock_guard<std::mutex> lock(mu_);
    return clouds_;
  }
  std::uint64_t bad_clouds() const {
    std::lock_guard<std::mutex> lock(mu_);
    return bad_clouds_;
  }
  std::uint64_t min_cloud_points() const {
    std::lock_guard<std::mutex> lock(mu_);
    return min_cloud_points_;
  }
  double max_point_range() const {
    std::lock_guard<std::mutex> lock(mu_);
    return max_point_range_;
  }

  Status publish_trajectory(const tn_msgs::Trajectory& m) { return traj_pub_->publish(m); }
  void planner_heartbeat() {
    tt::fill_heartbeat(sim_now(), "tn-planner", tn_msgs::NODE_STATE_RUNNING, hb_seq_++, "test", hb_msg_);
    (void)hb_pub_->publish(hb_msg_);
  }
  void command(tn_msgs::ControlMode mode, double thrust) {
    tt::fill_control(sim_now(), thrust, Eigen::Vector3d::Zero(), mode, 0, cmd_msg_);
    (void)control_pub_->publish(cmd_msg_);
  }

 private:
  Probe() = default;
  mutable std::mutex mu_;
  TimeNs sim_now_ = 0;
  bool running_ = false;
  std::vector<Truth> truth_;
  std::vector<std::string> tracker_details_;
  std::string driver_detail_;
  std::uint64_t clouds_ = 0, bad_clouds_ = 0, min_cloud_points_ = ~0ull;
  double max_point_range_ = 0;
  std::optional<tt::Subscriber<tn_msgs::Odometry>> truth_sub_;
  std::optional<tt::Subscriber<tn_msgs::SimClock>> clock_sub_;
  std::optional<tt::Subscriber<tn_msgs::Heartbeat>> hb_sub_;
  std::optional<tt::Subscriber<tn_msgs::PointCloud>> cloud_sub_;
  std::optional<tt::Publisher<tn_msgs::Trajectory>> traj_pub_;
  std::optional<tt::Publisher<tn_msgs::Heartbeat>> hb_pub_;
  std::optional<tt::Publisher<tn_msgs::ControlCommand>> control_pub_;
  tn_msgs::Heartbeat hb_msg_;
  tn_msgs::ControlCommand cmd_msg_;
  std::uint64_t hb_seq_ = 0;
};

/// The number after `"key": ` in the line of `out` that starts with `tag` (NaN if absent).
double summary_value(const std::string& out, const std::string& tag, const std::string& key) {
  const auto line = out.find(tag + " {");
  if (line == std::string::npos) return std::nan("");
  const auto k = out.find("\"" + key + "\": ", line);
  if (k == std::string::npos) return std::nan("");
  return std::atof(out.c_str() + k + key.size() + 4);
}

class Daemons : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("tn_daemons_" + std::to_string(::getpid()) + "_" +
                                                     ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
    domain_ = tt::testing::test_domain(70);
    profile_ = tt::testing::repo_path(tt::kShmProfileFile);
    ASSERT_TRUE(std::filesystem::exists(TN_DRIVER)) << TN_DRIVER;
    ASSERT_TRUE(std::filesystem::exists(TN_TRACKER)) << TN_TRACKER;
    probe_ = Probe::create(domain_, profile_);
    ASSERT_TRUE(probe_);
  }
  void TearDown() override {
    if (HasFailure()) {
      for (auto* c : {driver_.get(), tracker_.get()})
        if (c) std::fprintf(stderr, "---- child stderr:\n%s\n---- stdout:\n%s\n", c->err().c_str(), c->out().c_str());
    }
    driver_.reset();
    tracker_.reset();
    probe_.reset();
    std::error_code ec;
    if (!HasFailure()) std::filesystem::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::vector<std::string> common() const {
    return {"--profile", profile_,
            "--domain",  std::to_string(domain_),
            "--vehicle", tt::testing::repo_path("config/vehicle.yaml")};
  }
  void start_driver(std::vector<std::string> extra) {
    std::vector<std::string> a = {TN_DRIVER, "--config", tt::testing::repo_path("config/driver.yaml"), "--rate-factor",
                                  std::to_string(kRate)};
    for (auto& s : common()) a.push_back(s);
    for (auto& s : extra) a.push_back(s);
    driver_ = std::make_unique<ChildProcess>(a, path("driver.out"), path("driver.err"));
    ASSERT_TRUE(driver_->started());
  }
  void start_tracker(const std::string& config = tt::testing::repo_path("config/tracker.yaml")) {
    std::vector<std::string> a = {TN_TRACKER, "--config", config};
    for (auto& s : common()) a.push_back(s);
    tracker_ = std::make_unique<ChildProcess>(a, path("tracker.out"), path("tracker.err"));
    ASSERT_TRUE(tracker_->started());
  }
  /// A walled room around the flight volume (the LiDAR sees it; the body must not touch it).
  std::string room_world() {
    const std::string p = path("room.stl");
    map::Aabb box{Eigen::Vector3d(-2, -2, 0), Eigen::Vector3d(4, 3, 2.5)};
    EXPECT_TRUE(map::save_stl(p, map::make_room(box)).ok());
    return p;
  }
  /// Waits (calling `tick` every ~50 ms wall) until the sim clock reaches `t_s`; false on timeout.
  template <typename Tick>
  bool wait_sim(double t_s, double timeout_s, Tick&& tick) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      tick();
      if (probe_->running() && probe_->sim_now() >= s_to_ns(t_s)) return true;
      if (driver_ && !driver_->running()) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }
  bool wait_sim(double t_s, double timeout_s) {
    return wait_sim(t_s, timeout_s, [] {});
  }
  /// SIGTERM the tracker then the driver; both must exit 0; then no port file of the domain may remain.
  void stop_all() {
    for (auto* c : {tracker_.get(), driver_.get()}) {
      if (!c) continue;
      c->signal(SIGTERM);
      const auto code = c->wait(20);
      ASSERT_TRUE(code.has_value()) << "did not exit within 20 s of SIGTERM";
      EXPECT_EQ(*code, 0);
      std::printf("%s", c->out().c_str());  // the DRIVER / TRACKER summary lines
    }
    probe_.reset();
    const int base = 7400 + 250 * domain_;
    std::vector<std::string> left;
    for (int i = 0; i < 40; ++i) {  // Fast DDS releases port files asynchronously: allow 2 s
      left.clear();
      std::error_code ec;
      for (const auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) {
        const std::string n = e.path().filename().string();
        const auto pos = n.find("fastrtps_port");
        if (pos == std::string::npos) continue;
        const int port = std::atoi(n.c_str() + pos + 13);
        if (port >= base && port < base + 250 && n.find(".lock") == std::string::npos) left.push_back(n);
      }
      if (left.empty()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    EXPECT_TRUE(left.empty()) << left.size() << " port files left, e.g. " << (left.empty() ? "" : left[0]);
  }

  std::filesystem::path dir_;
  int domain_ = 0;
  std::string profile_;
  std::unique_ptr<Probe> probe_;
  std::unique_ptr<ChildProcess> driver_, tracker_;
};

TEST_F(Daemons, ZeroThrustFreeFallsAtG) {
  start_driver({"--start", "0,0,40"});
  auto disarmed = [&] { probe_->command(tn_msgs::CONTROL_MODE_DISARMED, 0.0); };
  ASSERT_TRUE(wait_sim(1.6, 40, disarmed)) << "sim clock did not reach 1.6 s";
  const std::vector<Truth> truth = probe_->truth();
  // With linear drag k: d/dt (v_z + k·z) = −g exactly; skip the first 0.3 s (thrust decay, τ = 30 ms).
  const double k = VehicleConfig{}.drag_coeff_per_s;
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& s : truth) {
    const double t = ns_to_s(s.t);
    if (t < 0.3 || t > 1.6) continue;
    const double y = s.v.z() + k * s.p.z();
    n += 1;
    sx += t;
    sy += y;
    sxx += t * t;
    sxy += t * y;
  }
  ASSERT_GT(n, 80) << "ground-truth samples in [0.3, 1.6] s";
  const double a = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  std::printf("free fall: a_z + k v_z = %.5f m/s^2 (g = %.2f), %d samples\n", a, kGravity, static_cast<int>(n));
  EXPECT_NEAR(a, -kGravity, 0.01 * kGravity);
  stop_all();
  EXPECT_EQ(summary_value(driver_->out(), "DRIVER", "contacts"), 0.0);
}

TEST_F(Daemons, ContactWithTheWallIsReportedAndCounted) {
  // Started 0.15 m from the room's x = 4 wall (body radius 0.25 m), held at hover thrust by the test.
  start_driver({"--world", room_world(), "--start", "3.85,0,1"});
  auto hover = [&] { probe_->command(tn_msgs::CONTROL_MODE_RATES, kGravity); };
  ASSERT_TRUE(wait_sim(0.5, 30, hover));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (probe_->driver_detail().find("contacts=1") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    hover();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_NE(probe_->driver_detail().find("contacts=1"), std::string::npos) << probe_->driver_detail();
  stop_all();
  EXPECT_EQ(summary_value(driver_->out(), "DRIVER", "contacts"), 1.0);
  EXPECT_NE(driver_->err().find("CONTACT #1"), std::string::npos) << driver_->err();
}

TEST_F(Daemons, TrackerHoldsHoverWithoutTrajectory) {
  // This one runs the tracker's control loop with real-time priority on (SCHED_FIFO 80 where the
  // OS permits; otherwise one log line and the normal scheduler).
  std::string yaml = ChildProcess::slurp(tt::testing::repo_path("config/tracker.yaml"));
  const auto pos = yaml.find("enabled: false");
  ASSERT_NE(pos, std::string::npos);
  yaml.replace(pos, 14, "enabled: true ");
  const std::string config = path("tracker-rt.yaml");
  std::ofstream(config) << yaml;
  start_driver({"--world", room_world(), "--start", "0,0,1"});
  start_tracker(config);
  ASSERT_TRUE(wait_sim(3.6, 60)) << "sim clock did not reach 3.6 s";
  double max_dz = 0, max_dxy = 0;
  int n = 0;
  for (const auto& s : probe_->truth()) {
    if (ns_to_s(s.t) < 0.5 || ns_to_s(s.t) > 3.5) continue;
    max_dz = std::max(max_dz, std::abs(s.p.z() - 1.0));
    max_dxy = std::max(max_dxy, s.p.head<2>().norm());
    ++n;
  }
  std::printf("hover: max |dz| %.4f m, max |dxy| %.4f m over %d samples\n", max_dz, max_dxy, n);
  EXPECT_GT(n, 250);
  EXPECT_LT(max_dz, 0.1);
  EXPECT_LT(max_dxy, 0.1);
  EXPECT_TRUE(probe_->tracker_said("mode=BRAKE_HOVER"));
  EXPECT_NE(probe_->driver_detail().find("cmd=live"), std::string::npos) << probe_->driver_detail();

  // The tracker goes away: the driver's failsafe levels at hover thrust for 0.5 s, then descends.
  tracker_->signal(SIGTERM);
  ASSERT_TRUE(tracker_->wait(20).has_value());
  const double t_stop = ns_to_s(probe_->sim_now());
  ASSERT_TRUE(wait_sim(t_stop + 1.2, 30));
  EXPECT_NE(probe_->driver_detail().find("cmd=stale-descend"), std::string::npos) << probe_->driver_detail();
  double z_hold_min = 1e9;
  for (const auto& s : probe_->truth())
    if (ns_to_s(s.t) > t_stop && ns_to_s(s.t) < t_stop + 0.5) z_hold_min = std::min(z_hold_min, s.p.z());
  EXPECT_GT(z_hold_min, 0.9);  // held (about) its altitude during the hover hold

  stop_all();
  EXPECT_NE(tracker_->err().find("realtime: SCHED_FIFO"), std::string::npos) << tracker_->err();
  EXPECT_EQ(summary_value(driver_->out(), "DRIVER", "contacts"), 0.0);
  EXPECT_EQ(summary_value(driver_->out(), "DRIVER", "stale_episodes"), 1.0);
  EXPECT_EQ(summary_value(tracker_->out(), "TRACKER", "traj_received"), 0.0);
  EXPECT_GT(summary_value(tracker_->out(), "TRACKER", "commands"), 300.0);
}

TEST_F(Daemons, TrackerResetsWhenTheSimulationRestarts) {
  start_driver({"--start", "0,0,1"});
  start_tracker();
  ASSERT_TRUE(wait_sim(1.5, 40));
  driver_->signal(SIGTERM);
  ASSERT_EQ(driver_->wait(20), std::optional<int>(0));
  probe_->reset_recording();
  start_driver({"--start", "1,-1,1.5"});
  // 3 s of the new simulation: under CI's load the probe matched the new driver's ground truth up
  // to 1 s of sim time late (58 samples after 0.5 s by t = 2 s, against 100 expected).
  ASSERT_TRUE(wait_sim(3.0, 60)) << "the new simulation did not start (no command from the tracker?)";
  double max_err = 0;
  int n = 0;
  for (const auto& s : probe_->truth())
    if (ns_to_s(s.t) > 0.5) {
      max_err = std::max(max_err, (s.p - Eigen::Vector3d(1, -1, 1.5)).norm());
      ++n;
    }
  EXPECT_GT(n, 100);
  EXPECT_LT(max_err, 0.1);  // holds the new start, not the old hover point
  stop_all();
  EXPECT_NE(tracker_->err().find("tracker reset"), std::string::npos) << tracker_->err();
}

TEST_F(Daemons, FollowsPublishedTrajectoryWithoutContact) {
  start_driver({"--world", room_world(), "--start", "0,0,1"});
  start_tracker();
  auto planner = [&] { probe_->planner_heartbeat(); };
  ASSERT_TRUE(wait_sim(0.5, 40, planner)) << "sim clock did not reach 0.5 s";

  const Eigen::Vector3d a(0, 0, 1), b(1.8, 0.8, 1.2);  // 1.98 m
  const double T = 3.0;
  traj::State sa, sb;
  sa.p = a;
  sb.p = b;
  const traj::Trajectory ref({traj::min_snap_fixed_time(sa, sb, T)});
  tt::TrajectoryMeta meta;
  meta.stamp_ns = probe_->sim_now();
  meta.plan_id = 1;
  meta.start_time_ns = probe_->sim_now() + s_to_ns(0.6);

  // First a malformed one: the tracker must drop and count it.
  auto bad = tt::to_msg(ref, meta);
  ASSERT_TRUE(bad.ok()) << bad.status().to_string();
  bad->pieces()[0].duration_s(-1.0);
  ASSERT_TRUE(probe_->publish_trajectory(*bad).ok());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (!probe_->tracker_said("traj_invalid=1") && std::chrono::steady_clock::now() < deadline) {
    planner();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(probe_->tracker_said("traj_invalid=1"));

  meta.stamp_ns = probe_->sim_now();
  meta.start_time_ns = probe_->sim_now() + s_to_ns(0.6);
  const TimeNs t0 = meta.start_time_ns;
  auto good = tt::to_msg(ref, meta);
  ASSERT_TRUE(good.ok());
  ASSERT_TRUE(probe_->publish_trajectory(*good).ok());
  ASSERT_TRUE(wait_sim(ns_to_s(t0) + T + 1.5, 60, planner)) << "sim clock did not reach the end";

  const std::vector<Truth> truth = probe_->truth();
  double se = 0;
  int n = 0;
  for (const auto& s : truth) {
    const double t = ns_to_s(s.t - t0);
    if (t < 0 || t > T + 1.0) continue;
    se += (s.p - ref.position(std::min(t, T))).squaredNorm();
    ++n;
  }
  ASSERT_GT(n, 300);
  const double rms = std::sqrt(se / n);
  const Truth& last = truth.back();
  std::printf("trajectory: RMS %.4f m over %d samples, end error %.4f m, end speed %.4f m/s, %llu scans\n", rms, n,
              (last.p - b).norm(), last.v.norm(), static_cast<unsigned long long>(probe_->clouds()));
  EXPECT_LT(rms, 0.10);
  EXPECT_LT((last.p - b).norm(), 0.05);
  EXPECT_LT(last.v.norm(), 0.1);
  EXPECT_TRUE(probe_->tracker_said("mode=TRACKING"));
  EXPECT_TRUE(probe_->tracker_said("traj_ok=1"));
  // LiDAR: scans of the room, in the sensor frame (no return beyond the room's diagonal).
  EXPECT_GT(probe_->clouds(), 20u);
  EXPECT_EQ(probe_->bad_clouds(), 0u);
  EXPECT_GT(probe_->min_cloud_points(), 5000u);
  EXPECT_LT(probe_->max_point_range(), 8.0);
  EXPECT_NE(probe_->driver_detail().find("contacts=0"), std::string::npos) << probe_->driver_detail();
  stop_all();
  EXPECT_EQ(summary_value(driver_->out(), "DRIVER", "contacts"), 0.0);
  EXPECT_EQ(summary_value(tracker_->out(), "TRACKER", "traj_invalid"), 1.0);
  EXPECT_EQ(summary_value(tracker_->out(), "TRACKER", "traj_accepted"), 1.0);
  EXPECT_EQ(summary_value(tracker_->out(), "TRACKER", "no_odometry"), 0.0);
}

// The divergence guard in SITL (issue 14): a plan the vehicle cannot fly (4 m up in 0.8 s: 36 m/s²
// where 3 g of thrust gives 20) makes the tracking error grow; the tracker brakes to a hover from
// where the vehicle is, says why in its heartbeat, drops a fresh plan that starts 1 m away and
// resumes on one that starts at the vehicle. No contact (an empty world above the ground plane).
// (The guard trips at ~7 m/s upward; braking up-motion is bounded by thrust_min and the brake's
// 4 m/s², so the hover is ~25 m higher.)
TEST_F(Daemons, DivergenceGuardBrakesToAHoverAndResumesOnlyNearTheVehicle) {
  start_driver({"--start", "0,0,1.5"});
  start_tracker();
  auto planner = [&] { probe_->planner_heartbeat(); };
  ASSERT_TRUE(wait_sim(0.5, 40, planner)) << "sim clock did not reach 0.5 s";
  auto publish = [&](std::uint64_t id, const traj::Trajectory& t, double delay_s) {
    tt::TrajectoryMeta meta;
    meta.stamp_ns = probe_->sim_now();
    meta.plan_id = id;
    meta.start_time_ns = probe_->sim_now() + s_to_ns(delay_s);
    auto m = tt::to_msg(t, meta);
    EXPECT_TRUE(m.ok()) << m.status().to_string();
    if (m.ok()) {
      EXPECT_TRUE(probe_->publish_trajectory(*m).ok());
    }
    return meta.start_time_ns;
  };
  auto wait_for = [&](const std::string& needle, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!probe_->tracker_said(needle) && std::chrono::steady_clock::now() < deadline) {
      planner();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return probe_->tracker_said(needle);
  };
  const Eigen::Vector3d start(0, 0, 1.5);
  traj::State a, b;
  a.p = start;
  b.p = start + Eigen::Vector3d(0, 0, 4.0);
  const TimeNs t_wild = publish(1, traj::Trajectory({traj::min_snap_fixed_time(a, b, 0.8)}), 0.3);
  ASSERT_TRUE(wait_for("guard_trips=1", 30)) << "the guard did not trip";
  EXPECT_TRUE(probe_->tracker_said("guard: ")) << "no reason in the heartbeat";
  // Braked to a hover: wait until at rest for 1 s.
  TimeNs t_rest = 0;
  for (int i = 0; i < 400 && !t_rest; ++i) {
    planner();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const auto truth = probe_->truth();
    if (truth.empty() || ns_to_s(truth.back().t - t_wild) < 2.0) continue;
    double vmax = 0;
    for (auto it = truth.rbegin(); it != truth.rend() && it->t > truth.back().t - s_to_ns(1.0); ++it)
      vmax = std::max(vmax, it->v.norm());
    if (vmax < 0.1) t_rest = truth.back().t;
  }
  ASSERT_GT(t_rest, 0) << "not at rest after the trip";
  const Eigen::Vector3d here = probe_->truth().back().p;
  EXPECT_TRUE(probe_->tracker_said("mode=BRAKE_HOVER"));
  // A fresh plan 1 m beside the vehicle: dropped; the hover goes on.
  traj::State f, g;
  f.p = here + Eigen::Vector3d(0, 1.0, 0);
  g.p = f.p + Eigen::Vector3d(1.0, 0, 0);
  const TimeNs t_far = publish(2, traj::Trajectory({traj::min_snap_fixed_time(f, g, 2.0)}), 0.3);
  EXPECT_TRUE(wait_for("far=1", 20)) << "the far plan was not dropped";
  ASSERT_TRUE(wait_sim(ns_to_s(t_far) + 1.0, 30, planner));
  EXPECT_LT((probe_->truth().back().p - here).norm(), 0.1) << "moved on a far plan";
  // One from where the vehicle is, 1 m along x: flown.
  traj::State n0, n1;
  n0.p = probe_->truth().back().p;
  n1.p = n0.p + Eigen::Vector3d(1.0, 0, 0);
  const TimeNs t_near = publish(3, traj::Trajectory({traj::min_snap_fixed_time(n0, n1, 2.0)}), 0.3);
  ASSERT_TRUE(wait_sim(ns_to_s(t_near) + 3.0, 40, planner)) << "sim clock did not reach the near plan's end";
  EXPECT_LT((probe_->truth().back().p - n1.p).norm(), 0.05);
  EXPECT_TRUE(probe_->tracker_said("mode=TRACKING"));
  std::printf("guard: at rest at (%.2f %.2f %.2f) after the trip, then flew the near plan to within %.3f m\n", here.x(),
              here.y(), here.z(), (probe_->truth().back().p - n1.p).norm());
  EXPECT_NE(probe_->driver_detail().find("contacts=0"), std::string::npos) << probe_->driver_detail();
  stop_all();
  EXPECT_EQ(summary_value(driver_->out(), "DRIVER", "contacts"), 0.0);
  EXPECT_EQ(summary_value(tracker_->out(), "TRACKER", "guard_trips"), 1.0);
  EXPECT_EQ(summary_value(tracker_->out(), "TRACKER", "far_rejections"), 1.0);
  const std::string err = tracker_->err();
  const auto k = err.find("divergence guard: ");
  EXPECT_NE(k, std::string::npos) << err;
  if (k != std::string::npos) std::printf("%s\n", err.substr(k, err.find('\n', k) - k).c_str());
}

}  // namespace
}  // namespace tn::itest
