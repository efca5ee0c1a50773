// tn-planner's systemd watchdog while a plan runs long (issue 16, item 4), with real processes: a
// tn-planner started as systemd would start it (NOTIFY_SOCKET, WATCHDOG_USEC = 2 s) beside this
// test's own participant, which plays the rest of the stack on a test-unique shared-memory domain:
// tn/clock (sim time = wall time since the start), tn/odometry (at rest at the start) and tn/map (a
// 12 × 4 × 3 m window, all known free). The mission is 5 m straight ahead, so each plan succeeds in
// milliseconds; $TN_DEBUG_PLAN_DELAY_S makes every planning step 5 s longer.
//   * no delay: a plan is published (the setup can make the planner publish);
//   * 5 s steps, the planner's 60 s timeout: WATCHDOG=1 and tn/heartbeat keep coming (no gap of 1 s) through the
//     steps and the daemon stays alive; the first plan (from rest, where the vehicle still waits)
//     is published after 5 s, verified; the next one, from the moving committed plan, finishes 5 s
//     after its own start time and is refused (never committed, never sent). Every trajectory
//     received is checked here too: inside the known free window at every 10 ms, within v_max;
//   * 5 s steps past a 2 s deadline (timeout 1 s + plan_deadline_margin 1 s): the step is abandoned
//     (logged, its statuses "[abandoned]"), the watchdog starves from the deadline until the step
//     returns, nothing is published, and feeding resumes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "notify_socket.hpp"
#include "test_support.hpp"
#include "tn/map/occupancy.hpp"
#include "tn/transport/map_msgs.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/trajectory_msg.hpp"

namespace tn::ops {
namespace {

namespace tt = tn::transport;
using itest::ChildProcess;

std::vector<std::uint64_t> first_bits(std::size_t n) {
  std::vector<std::uint64_t> w((n + 63) / 64, 0);
  for (std::size_t l = 0; l < n; ++l) w[l >> 6] |= std::uint64_t{1} << (l & 63);
  return w;
}

/// A window of known free space: HRM h = 0.08 m, LRM r = 0.25 m (the body of config/vehicle.yaml,
/// what tn-mapper uses), origin (-2, -2, 0) m, 12 × 4 × 2.96 m.
map::OccupancySnapshot free_window(TimeNs stamp) {
  map::OccupancySnapshot s;
  s.stamp = stamp;
  s.resolution_m = 0.08;
  s.origin_cell = Eigen::Vector3i(-25, -25, 0);
  s.origin = s.origin_cell.cast<double>() * s.resolution_m;
  s.dims = Eigen::Vector3i(150, 50, 37);
  const std::size_t n = static_cast<std::size_t>(s.dims.prod());
  s.known = first_bits(n);
  s.occupied.assign(s.known.size(), 0);
  s.lrm_resolution_m = 0.25;
  for (int a = 0; a < 3; ++a)
    s.lrm_dims[a] = static_cast<int>(std::ceil(s.dims[a] * s.resolution_m / s.lrm_resolution_m - 1e-9));
  const std::size_t nl = static_cast<std::size_t>(s.lrm_dims.prod());
  s.lrm_known = first_bits(nl);
  s.lrm_occupied.assign(s.lrm_known.size(), 0);
  return s;
}

class PlannerWatchdog : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("tn_ops_planner_wd_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    static int cases = 0;  // a fresh domain per case: no sample of the previous case's planner
    domain_ = tt::testing::test_domain(70 + 7 * cases++);
    ::setenv("TN_DDS_PROFILE", tt::testing::repo_path(tt::kShmProfileFile).c_str(), 1);
    ::setenv("TN_DDS_DOMAIN", std::to_string(domain_).c_str(), 1);
    ::setenv("TN_VEHICLE", tt::testing::repo_path("config/vehicle.yaml").c_str(), 1);
    tt::ParticipantOptions po;
    po.name = "test-stack";
    auto dp = tt::Participant::create(po);
    ASSERT_TRUE(dp.ok()) << dp.status().message();
    dp_ = std::make_unique<tt::Participant>(*dp);
    auto pc = tt::Publisher<tn_msgs::SimClock>::create(*dp_, tt::topics::kClock);
    auto po2 = tt::Publisher<tn_msgs::Odometry>::create(*dp_, tt::topics::kOdometry);
    auto pm = tt::Publisher<tn_msgs::OccupancyMap>::create(*dp_, tt::topics::kMap);
    ASSERT_TRUE(pc.ok() && po2.ok() && pm.ok());
    pub_clock_ = std::make_unique<tt::Publisher<tn_msgs::SimClock>>(std::move(*pc));
    pub_odom_ = std::make_unique<tt::Publisher<tn_msgs::Odometry>>(std::move(*po2));
    pub_map_ = std::make_unique<tt::Publisher<tn_msgs::OccupancyMap>>(std::move(*pm));
    tt::SubscriberOptions<tn_msgs::Trajectory> ot;
    ot.on_sample = [this](const tn_msgs::Trajectory& m, const tt::ReceiveInfo&) {
      const std::string bad = check_trajectory(m);
      std::lock_guard<std::mutex> lock(mu_);
      trajectories_.push_back(m.plan_id());
      if (!bad.empty()) unsafe_.push_back(bad);
    };
    tt::SubscriberOptions<tn_msgs::PlannerStatus> os;
    os.on_sample = [this](const tn_msgs::PlannerStatus& m, const tt::ReceiveInfo&) {
      std::lock_guard<std::mutex> lock(mu_);
      statuses_.push_back({Clock::now(), m.state(), m.plan_id(), m.reason()});
    };
    tt::SubscriberOptions<tn_msgs::Heartbeat> oh;
    oh.on_sample = [this](const tn_msgs::Heartbeat& m, const tt::ReceiveInfo&) {
      if (m.node_name() != "tn-planner") return;
      std::lock_guard<std::mutex> lock(mu_);
      heartbeats_.push_back(Clock::now());
    };
    auto sh = tt::Subscriber<tn_msgs::Heartbeat>::create(*dp_, tt::topics::kHeartbeat, oh);
    ASSERT_TRUE(sh.ok());
    sub_hb_ = std::make_unique<tt::Subscriber<tn_msgs::Heartbeat>>(std::move(*sh));
    auto st = tt::Subscriber<tn_msgs::Trajectory>::create(*dp_, tt::topics::kTrajectory, ot);
    auto ss = tt::Subscriber<tn_msgs::PlannerStatus>::create(*dp_, tt::topics::kPlannerStatus, os);
    ASSERT_TRUE(st.ok() && ss.ok());
    sub_traj_ = std::make_unique<tt::Subscriber<tn_msgs::Trajectory>>(std::move(*st));
    sub_status_ = std::make_unique<tt::Subscriber<tn_msgs::PlannerStatus>>(std::move(*ss));
    feeder_ = std::thread([this] { feed(); });
  }
  void TearDown() override {
    if (planner_) {
      if (HasFailure())
        std::fprintf(stderr, "---- tn-planner stderr:\n%s\n---- stdout:\n%s\n", planner_->err().c_str(),
                     planner_->out().c_str());
      planner_->signal(SIGTERM);
      planner_->wait(15);
      planner_.reset();
    }
    stop_ = true;
    if (feeder_.joinable()) feeder_.join();
    sub_traj_.reset();
    sub_hb_.reset();
    sub_status_.reset();
    pub_clock_.reset();
    pub_odom_.reset();
    pub_map_.reset();
    dp_.reset();
    for (const char* v : {"TN_DDS_PROFILE", "TN_DDS_DOMAIN", "TN_VEHICLE", "TN_DEBUG_PLAN_DELAY_S"}) ::unsetenv(v);
    std::error_code ec;
    if (!HasFailure()) std::filesystem::remove_all(dir_, ec);
  }

  /// tn/clock every 10 ms, tn/odometry every 20 ms (at rest at (0, 0, 1.5)), tn/map every 0.5 s.
  void feed() {
    const auto t0 = Clock::now();
    tn_msgs::SimClock c;
    c.rate_factor(1.0);
    tn_msgs::Odometry o;
    o.header().frame_id("world");
    o.child_frame_id("body");
    o.position().z(1.5);
    o.orientation().w(1.0);
    tn_msgs::OccupancyMap m;
    std::uint64_t seq = 0;
    auto last_map = t0 - std::chrono::seconds(1);
    for (int k = 0; !stop_; ++k) {
      const TimeNs now = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count() + s_to_ns(1);
      c.stamp_ns(now);
      (void)pub_clock_->publish(c);
      if (k % 2 == 0) {
        o.header().stamp_ns(now);
        (void)pub_odom_->publish(o);
      }
      if (Clock::now() - last_map >= std::chrono::milliseconds(500)) {
        last_map = Clock::now();
        if (tt::to_msg(free_window(now), ++seq, Eigen::Vector3d(4, 0, 1.5), m).ok()) (void)pub_map_->publish(m);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  /// Independent check of a published plan: decodes, stays r = 0.25 m inside the free window
  /// (-2, -2, 0)..(10, 2, 2.96) m and below 6 m/s (config/vehicle.yaml) at every 10 ms. "" = fine.
  static std::string check_trajectory(const tn_msgs::Trajectory& m) {
    auto t = tt::from_msg(m);
    if (!t) return "plan " + std::to_string(m.plan_id()) + " does not decode: " + t.status().message();
    const Eigen::Vector3d lo(-2 + 0.25, -2 + 0.25, 0.25), hi(10 - 0.25, 2 - 0.25, 2.96 - 0.25);
    for (double at = 0; at <= t->duration(); at += 0.01) {
      const auto st = t->state(at);
      if ((st.p.array() < lo.array()).any() || (st.p.array() > hi.array()).any() || st.v.norm() > 6.0 * 1.01)
        return "plan " + std::to_string(m.plan_id()) +
               " leaves the free window or exceeds v_max at t = " + std::to_string(at);
    }
    return "";
  }

  /// Starts tn-planner; `timeout_s` replaces the planner's timeout, `margin_s` > 0 sets the node's
  /// plan_deadline_margin.
  void start_planner(double delay_s, double timeout_s = 0, double margin_s = 0) {
    const auto node = (dir_ / "planner_node.yaml").string();
    const auto planner = (dir_ / "planner.yaml").string();
    const auto mission = (dir_ / "mission.yaml").string();
    {
      std::ifstream in(tt::testing::repo_path("config/planner_node.yaml"));
      std::stringstream ss;
      ss << in.rdbuf();
      std::ofstream out(node);
      out << ss.str() << "\n";
      if (margin_s > 0) out << "plan_deadline_margin: " << margin_s << "\n";
    }
    {
      std::ifstream in(tt::testing::repo_path("config/planner.yaml"));
      std::stringstream ss;
      ss << in.rdbuf();
      std::string text = ss.str();
      if (timeout_s > 0) {
        const std::string key = "\ntimeout: ";
        const auto at = text.find(key);
        ASSERT_NE(at, std::string::npos) << "config/planner.yaml has no top-level 'timeout:'";
        const auto eol = text.find_first_of(" \n", at + key.size());
        text.replace(at + key.size(), eol - at - key.size(), std::to_string(timeout_s));
      }
      std::ofstream(planner) << text;
    }
    std::ofstream(mission) << "name: wd-test\nid: 7\nwaypoints:\n  - {p: [5.0, 0.0, 1.5]}\n";
    if (delay_s > 0)
      ::setenv("TN_DEBUG_PLAN_DELAY_S", std::to_string(delay_s).c_str(), 1);
    else
      ::unsetenv("TN_DEBUG_PLAN_DELAY_S");
    sock_ = std::make_unique<NotifySocket>((dir_ / "notify.sock").string());
    ASSERT_TRUE(sock_->ok());
    ::setenv("NOTIFY_SOCKET", (dir_ / "notify.sock").c_str(), 1);
    ::setenv("WATCHDOG_USEC", "2000000", 1);
    planner_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{TN_PLANNER, "--config", node, "--planner", planner, "--mission", mission},
        (dir_ / "planner.out").string(), (dir_ / "planner.err").string());
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
    ASSERT_TRUE(planner_->started());
    ASSERT_TRUE(sock_->wait_for("READY=1", 30)) << "no READY=1";
    ready_at_ = Clock::now();
  }

  struct Status {
    Clock::time_point at;
    tn_msgs::PlannerState state;
    std::uint64_t plan_id;
    std::string reason;
  };
  std::vector<Status> statuses() {
    std::lock_guard<std::mutex> lock(mu_);
    return statuses_;
  }
  std::vector<std::uint64_t> trajectories() {
    std::lock_guard<std::mutex> lock(mu_);
    return trajectories_;
  }
  /// Waits until `n` statuses arrived (or timeout); true if they did.
  bool wait_statuses(std::size_t n, double timeout_s) {
    const auto deadline =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
    while (Clock::now() < deadline) {
      if (statuses().size() >= n) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  /// The longest gap between WATCHDOG=1 messages within [from, to] (the ends count as messages).
  double longest_watchdog_gap(Clock::time_point from, Clock::time_point to) {
    auto prev = from;
    double worst = 0;
    for (const auto& t : sock_->times("WATCHDOG=1", from)) {
      if (t > to) break;
      worst = std::max(worst, seconds(t - prev));
      prev = t;
    }
    return std::max(worst, seconds(to - prev));
  }

  std::filesystem::path dir_;
  int domain_ = 0;
  std::unique_ptr<tt::Participant> dp_;
  std::unique_ptr<tt::Publisher<tn_msgs::SimClock>> pub_clock_;
  std::unique_ptr<tt::Publisher<tn_msgs::Odometry>> pub_odom_;
  std::unique_ptr<tt::Publisher<tn_msgs::OccupancyMap>> pub_map_;
  std::unique_ptr<tt::Subscriber<tn_msgs::Trajectory>> sub_traj_;
  std::unique_ptr<tt::Subscriber<tn_msgs::PlannerStatus>> sub_status_;
  std::unique_ptr<tt::Subscriber<tn_msgs::Heartbeat>> sub_hb_;
  std::unique_ptr<NotifySocket> sock_;
  std::unique_ptr<ChildProcess> planner_;
  Clock::time_point ready_at_;
  std::atomic<bool> stop_{false};
  std::thread feeder_;
  std::mutex mu_;
  std::vector<std::uint64_t> trajectories_;
  std::vector<std::string> unsafe_;
  std::vector<Clock::time_point> heartbeats_;
  std::vector<Status> statuses_;
};

TEST_F(PlannerWatchdog, WithoutDelayAVerifiedPlanIsPublished) {
  start_planner(0);
  ASSERT_TRUE(wait_statuses(1, 20)) << "no tn/planner/status within 20 s";
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (trajectories().empty() && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_FALSE(trajectories().empty()) << "no plan published: the setup cannot show that a slow one is not";
  // Every published plan is one the planner reported as succeeded (verified).
  for (std::uint64_t id : trajectories()) {
    bool ok = false;
    for (const auto& s : statuses()) ok |= s.plan_id == id && s.state == tn_msgs::PLANNER_STATE_SUCCEEDED;
    EXPECT_TRUE(ok) << "plan " << id << " published without a succeeded status";
  }
}

TEST_F(PlannerWatchdog, FiveSecondPlanKeepsTheWatchdogFedAndPublishesNothingUnverified) {
  start_planner(5.0);
  // The first step starts once map, odometry and clock are in (well within 3 s) and ends 5 s later.
  ASSERT_TRUE(wait_statuses(1, 25)) << "no tn/planner/status within 25 s";
  const auto first = statuses().front();
  EXPECT_GE(seconds(first.at - ready_at_), 4.5) << "the step did not take the 5 s delay";
  // Through the whole 5 s step the watchdog was fed (WatchdogSec would be 2 s).
  double gap = longest_watchdog_gap(ready_at_, first.at);
  EXPECT_LT(gap, 1.0) << "WATCHDOG=1 stopped for " << gap << " s during a plan within its deadline";
  EXPECT_GE(sock_->times("WATCHDOG=1", ready_at_).size(), 20u);
  // ... and so were its heartbeats (the tracker takes a planner silent for 1 s for a dead one).
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto prev = ready_at_ + std::chrono::milliseconds(1000);  // discovery of the test's reader
    double worst = 0;
    for (const auto& t : heartbeats_)
      if (t > prev && t <= first.at) {
        worst = std::max(worst, seconds(t - prev));
        prev = t;
      }
    worst = std::max(worst, seconds(first.at - prev));
    EXPECT_LT(worst, 1.0) << "tn-planner sent no heartbeat for " << worst << " s during a 5 s plan";
  }
  // Slow steps go on until one is refused for finishing after its start time (the first one
  // from a moving plan): still alive, still fed.
  const auto until = Clock::now() + std::chrono::seconds(30);
  auto refused = [&] {
    for (const auto& s : statuses())
      if (s.state == tn_msgs::PLANNER_STATE_FAILED && s.reason.find("after its start time") != std::string::npos)
        return true;
    return false;
  };
  while (!refused() && Clock::now() < until && planner_->running())
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(refused()) << "no late plan was refused within 30 s";
  EXPECT_TRUE(planner_->running()) << "tn-planner exited";
  gap = longest_watchdog_gap(ready_at_, Clock::now());
  EXPECT_LT(gap, 1.0) << "WATCHDOG=1 stopped for " << gap << " s";
  EXPECT_EQ(planner_->err().find("abandoned"), std::string::npos) << "a step within its deadline was abandoned";
  // Published: only plans the planner reported verified (succeeded), each checked here as well;
  // none of the refused ones.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto st = statuses();
  for (std::uint64_t id : trajectories()) {
    bool ok = false, failed = false;
    for (const auto& s : st) {
      ok |= s.plan_id == id && s.state == tn_msgs::PLANNER_STATE_SUCCEEDED;
      failed |= s.plan_id == id && s.state == tn_msgs::PLANNER_STATE_FAILED;
    }
    EXPECT_TRUE(ok && !failed) << "plan " << id << " published without being reported verified";
  }
  std::lock_guard<std::mutex> lock(mu_);
  EXPECT_TRUE(unsafe_.empty()) << unsafe_.front();
}

TEST_F(PlannerWatchdog, PlanPastItsDeadlineIsAbandonedAndStarvesTheWatchdog) {
  start_planner(5.0, /*timeout_s=*/1.0, /*margin_s=*/1.0);  // deadline 2 s
  ASSERT_TRUE(wait_statuses(1, 25)) << "no tn/planner/status within 25 s";
  const auto first = statuses().front();
  EXPECT_EQ(first.state, tn_msgs::PLANNER_STATE_FAILED);
  EXPECT_EQ(first.reason.rfind("[abandoned]", 0), 0u) << first.reason;
  const std::string err = planner_->err();
  EXPECT_NE(err.find("abandoned: running for"), std::string::npos) << err;
  // The watchdog starved from the deadline (2 s into the step) until the step returned (5 s).
  const double gap = longest_watchdog_gap(ready_at_, first.at);
  EXPECT_GE(gap, 2.5) << "the watchdog kept being fed past the step's deadline";
  EXPECT_LT(gap, 4.5);
  // ... and resumes once the planning thread iterates again.
  const auto after = Clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  EXPECT_FALSE(sock_->times("WATCHDOG=1", after).empty()) << "WATCHDOG=1 did not resume";
  EXPECT_TRUE(trajectories().empty()) << "an abandoned step's plan was published";
}

}  // namespace
}  // namespace tn::ops
