// The daemons' cores in one process (no DDS, deterministic): free fall with the motors off, the
// driver's command failsafe, hover hold and tracking a 2 m rest-to-rest move in closed loop.
#include <gtest/gtest.h>

#include <cmath>

#include "closed_loop.hpp"
#include "tn/core/config.hpp"
#include "tn/trajectory/lqmt.hpp"

namespace tn::itest {
namespace {

traj::State rest(const Eigen::Vector3d& p) {
  traj::State s;
  s.p = p;
  return s;
}

/// Least-squares slope of y over x.
double slope(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sx += x[i];
    sy += y[i];
    sxx += x[i] * x[i];
    sxy += x[i] * y[i];
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

TEST(DriverCore, MotorsOffFreeFallsAtG) {
  const VehicleConfig veh;
  auto driver = sim::DriverCore::create(veh, quiet_driver_options({0, 0, 30}), {});
  ASSERT_TRUE(driver.ok()) << driver.status().to_string();
  sim::DriverCommand off;
  off.mode = sim::DriverCommand::Mode::kDisarmed;
  off.thrust_mps2 = 0;
  driver->command(off);
  LoopSink sink(nullptr);
  run_loop(*driver, nullptr, sink, 1.5);
  // d/dt (v_z + k·z) = −g exactly under linear drag k once the thrust has decayed (τ = 30 ms).
  std::vector<double> t, y;
  for (const auto& s : sink.truth)
    if (ns_to_s(s.t) >= 0.3) {
      t.push_back(ns_to_s(s.t));
      y.push_back(s.s.v.z() + veh.drag_coeff_per_s * s.s.p.z());
    }
  ASSERT_GT(t.size(), 100u);
  EXPECT_NEAR(slope(t, y), -kGravity, 0.001 * kGravity);
  EXPECT_LT(sink.truth.back().s.p.head<2>().norm(), 1e-9);  // no thrust, no torque: straight down
  // Even after a timeout a stopped motor stays stopped.
  EXPECT_EQ(driver->command_state(), sim::CommandState::kLive);
}

TEST(DriverCore, StaleCommandLevelsAtHoverThenDescends) {
  const VehicleConfig veh;
  sim::DriverOptions o = quiet_driver_options({0, 0, 5});
  auto driver = sim::DriverCore::create(veh, o, {});
  ASSERT_TRUE(driver.ok());
  sim::DriverCommand tilt;  // a roll-rate command that stops arriving
  tilt.thrust_mps2 = kGravity;
  tilt.body_rates_radps = {0.5, 0, 0};
  driver->command(tilt);
  LoopSink sink(nullptr);
  run_loop(*driver, nullptr, sink, 0.05);
  EXPECT_EQ(driver->command_state(), sim::CommandState::kLive);
  run_loop(*driver, nullptr, sink, 0.1);
  EXPECT_EQ(driver->command_state(), sim::CommandState::kStaleHover);
  run_loop(*driver, nullptr, sink, 0.45);
  EXPECT_EQ(driver->command_state(), sim::CommandState::kStaleHover);
  // Levelled during the hover hold (the small drift the tilt caused needs only a slight lean).
  const Eigen::Vector3d zb = driver->simulator().state().q * Eigen::Vector3d::UnitZ();
  EXPECT_GT(zb.z(), std::cos(0.05));
  run_loop(*driver, nullptr, sink, 0.1);
  EXPECT_EQ(driver->command_state(), sim::CommandState::kStaleDescend);
  EXPECT_EQ(driver->stats().stale_episodes, 1u);
  // Then a controlled descent at land_speed, not a drop.
  run_loop(*driver, nullptr, sink, 2.5);
  EXPECT_NEAR(driver->simulator().state().v.z(), -o.failsafe.land_speed_mps, 0.05);
  EXPECT_LT(driver->simulator().state().v.head<2>().norm(), 0.05);
}

// Commands stop while the vehicle flies at ~4 m/s: the failsafe brakes it to a hover within the
// bound on its acceleration, then descends at land_speed.
TEST(DriverCore, StaleCommandAtSpeedBrakesToAHover) {
  const VehicleConfig veh;
  sim::DriverOptions o = quiet_driver_options({0, 0, 5});
  o.failsafe.hover_hold_s = 3.0;
  auto driver = sim::DriverCore::create(veh, o, {});
  ASSERT_TRUE(driver.ok());
  LoopSink sink(nullptr);
  sim::DriverCommand c;
  c.thrust_mps2 = kGravity / std::cos(0.3);
  for (int i = 0; i < 30; ++i) {  // pitch forward to 0.3 rad in 0.5 s, then hold it for 1 s
    c.body_rates_radps = {0, i < 10 ? 0.6 : 0.0, 0};
    driver->command(c);
    run_loop(*driver, nullptr, sink, 0.05);
  }
  const double v0 = driver->simulator().state().v.x();
  ASSERT_GT(v0, 3.0);
  const Eigen::Vector3d p0 = driver->simulator().state().p;
  double max_accel = 0;
  Eigen::Vector3d v_prev = driver->simulator().state().v;
  for (int i = 0; i < 60; ++i) {  // 3 s of no commands
    run_loop(*driver, nullptr, sink, 0.05);
    const Eigen::Vector3d v = driver->simulator().state().v;
    max_accel = std::max(max_accel, (v - v_prev).head<2>().norm() / 0.05);
    v_prev = v;
  }
  EXPECT_EQ(driver->command_state(), sim::CommandState::kStaleHover);
  EXPECT_LT(driver->simulator().state().v.norm(), 0.1) << "braked to a hover";
  // Stopping distance: v0²/(2 a_max) plus what the attitude needs to turn; no wild overshoot.
  const double travelled = driver->simulator().state().p.x() - p0.x();
  EXPECT_GT(travelled, 0.0);
  EXPECT_LT(travelled, v0 * v0 / (2 * o.failsafe.brake_accel_max_mps2) + v0 * 0.6);
  EXPECT_LT(max_accel, o.failsafe.brake_accel_max_mps2 * 1.5);
  EXPECT_NEAR(driver->simulator().state().p.z(), p0.z(), 0.3) << "holds its height while braking";
  run_loop(*driver, nullptr, sink, 3.0);
  EXPECT_EQ(driver->command_state(), sim::CommandState::kStaleDescend);
  EXPECT_NEAR(driver->simulator().state().v.z(), -o.failsafe.land_speed_mps, 0.05);
}

TEST(DriverCore, OptionsFromYamlRejectUnknownKeysAndReplay) {
  auto root =
      ConfigNode::parse("rate_factor: 0.5\nstart:\n  position: [1, 2, 3]\nfailsafe:\n  hover_hold: 0.2\n", "t.yaml");
  ASSERT_TRUE(root.ok());
  sim::DriverOptions o;
  ASSERT_TRUE(o.load(*root).ok());
  EXPECT_TRUE(root->finish().ok());
  EXPECT_DOUBLE_EQ(o.rate_factor, 0.5);
  EXPECT_DOUBLE_EQ(o.start_position.z(), 3);
  EXPECT_DOUBLE_EQ(o.failsafe.hover_hold_s, 0.2);
  auto bad = ConfigNode::parse("rate_factor: 0\n", "t.yaml");
  sim::DriverOptions o2;
  EXPECT_FALSE(o2.load(*bad).ok());
  auto replay = ConfigNode::parse("backend: replay\n", "t.yaml");
  const Status s = sim::DriverOptions{}.load(*replay);
  EXPECT_FALSE(s.ok());
  // A replay backend without its recording is an error naming the key.
  EXPECT_NE(s.message().find("replay.file"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("t.yaml:1"), std::string::npos) << s.message();
  auto unknown = ConfigNode::parse("rate_factr: 0.5\n", "t.yaml");
  sim::DriverOptions o3;
  ASSERT_TRUE(o3.load(*unknown).ok());
  EXPECT_FALSE(unknown->finish().ok());
}

TEST(TrackerCore, OptionsFromYaml) {
  auto root = ConfigNode::parse("rate: 50\nmpc:\n  horizon: 10\n  dt: 0.03\nrealtime:\n  enabled: true\n", "t.yaml");
  ASSERT_TRUE(root.ok());
  control::TrackerOptions o;
  ASSERT_TRUE(o.load(*root).ok());
  EXPECT_TRUE(root->finish().ok());
  EXPECT_DOUBLE_EQ(o.supervisor.horizon_s, 10 * 0.03);  // follows the MPC horizon
  EXPECT_TRUE(o.realtime.enabled);
  EXPECT_EQ(o.realtime.priority, 80);
  auto bad = ConfigNode::parse("rate: 5\n", "t.yaml");
  control::TrackerOptions o2;
  EXPECT_FALSE(o2.load(*bad).ok());
}

TEST(TrackerCore, NoOdometryNoCommand) {
  const VehicleConfig veh;
  auto tracker = control::TrackerCore::create(veh, {});
  ASSERT_TRUE(tracker.ok());
  EXPECT_FALSE(tracker->step(0).valid);
  control::OdometryInput o;
  o.p = {0, 0, 1};
  tracker->set_odometry(o);
  EXPECT_TRUE(tracker->step(s_to_ns(0.01)).valid);
  EXPECT_FALSE(tracker->step(s_to_ns(0.2)).valid);  // 0.2 s old > odometry_timeout 0.05 s
  EXPECT_EQ(tracker->stats().no_odometry, 2u);
}

TEST(ClosedLoop, HoldsHoverWithoutTrajectory) {
  const VehicleConfig veh;
  auto driver = sim::DriverCore::create(veh, quiet_driver_options({0, 0, 1}), {});
  auto tracker = control::TrackerCore::create(veh, {});
  ASSERT_TRUE(driver.ok() && tracker.ok());
  LoopSink sink(&*tracker);
  run_loop(*driver, &*tracker, sink, 3.5);
  double max_dz = 0, max_dxy = 0;
  for (const auto& s : sink.truth) {
    max_dz = std::max(max_dz, std::abs(s.s.p.z() - 1.0));
    max_dxy = std::max(max_dxy, s.s.p.head<2>().norm());
  }
  EXPECT_LT(max_dz, 0.05);
  EXPECT_LT(max_dxy, 0.05);
  EXPECT_EQ(tracker->output().mode, control::Mode::kBrakeHover);
  EXPECT_EQ(driver->command_state(), sim::CommandState::kLive);
}

TEST(ClosedLoop, TracksTwoMetreMove) {
  const VehicleConfig veh;
  const Eigen::Vector3d a(0, 0, 1), b(1.8, 0.8, 1.2);
  auto driver = sim::DriverCore::create(veh, quiet_driver_options(a), {});
  auto tracker = control::TrackerCore::create(veh, {});
  ASSERT_TRUE(driver.ok() && tracker.ok());
  LoopSink sink(&*tracker);
  run_loop(*driver, &*tracker, sink, 0.5);
  const double T = 3.0;
  const TimeNs t0 = s_to_ns(0.8);
  const traj::Trajectory ref({traj::min_snap_fixed_time(rest(a), rest(b), T)});
  ASSERT_EQ(tracker->submit({1, t0, true, ref}, driver->now()), control::SubmitResult::kAccepted);
  // A second, unverified one is refused.
  EXPECT_EQ(tracker->submit({2, t0, false, ref}, driver->now()), control::SubmitResult::kRejectedUnverified);
  for (int i = 0; i < 45; ++i) {  // 4.5 s with planner heartbeats at 10 Hz
    tracker->planner_heartbeat(driver->now());
    run_loop(*driver, &*tracker, sink, 0.1);
  }
  double se = 0;
  int n = 0;
  for (const auto& s : sink.truth) {
    const double t = ns_to_s(s.t - t0);
    if (t < 0 || t > T + 1.0) continue;
    se += (s.s.p - ref.position(std::min(t, T))).squaredNorm();
    ++n;
  }
  const double rms = std::sqrt(se / n);
  std::printf("closed-loop tracking RMS %.4f m over %d samples, end error %.4f m\n", rms, n,
              (sink.truth.back().s.p - b).norm());
  EXPECT_LT(rms, 0.05);
  EXPECT_LT((sink.truth.back().s.p - b).norm(), 0.03);
  EXPECT_LT(sink.truth.back().s.v.norm(), 0.05);
  EXPECT_EQ(tracker->stats().trajectories_accepted, 1u);
  EXPECT_EQ(tracker->output().mode, control::Mode::kBrakeHover);  // trajectory ended: hold its end
}

}  // namespace
}  // namespace tn::itest
