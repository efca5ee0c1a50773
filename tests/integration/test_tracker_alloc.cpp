// TrackerCore::step does not allocate in steady state (hover and tracking): global operator new is
// counted in this binary. The closed loop is in-process (DriverCore as the plant).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "../common/count_allocations.hpp"
#include "closed_loop.hpp"
#include "tn/trajectory/lqmt.hpp"

namespace tn::itest {
namespace {

TEST(TrackerNoAllocation, StepInHoverAndTracking) {
  const VehicleConfig veh;
  auto driver = sim::DriverCore::create(veh, quiet_driver_options({0, 0, 1}), {});
  auto tracker = control::TrackerCore::create(veh, {});
  ASSERT_TRUE(driver.ok() && tracker.ok());
  LoopSink sink(&*tracker);
  run_loop(*driver, &*tracker, sink, 0.3);  // warm-up in hover
  traj::State a, b;
  a.p = {0, 0, 1};
  b.p = {2, 0, 1};
  const traj::Trajectory ref({traj::min_snap_fixed_time(a, b, 3.0)});
  ASSERT_EQ(tracker->submit({1, driver->now() + s_to_ns(0.2), true, ref}, driver->now()),
            control::SubmitResult::kAccepted);
  run_loop(*driver, &*tracker, sink, 0.5);  // promotion and the MPC's new reference happen here

  // Now count only the tracker's steps (the plant runs between them, uncounted).
  long counted = 0;
  int steps = 0;
  for (int i = 0; i < 300; ++i) {  // 3 s: tracking, the end of the trajectory, then hover
    tracker->planner_heartbeat(driver->now());
    const long before = tn::test::allocations.load();
    const control::TrackerOutput& out = tracker->step(driver->now());
    counted += tn::test::allocations.load() - before;
    ++steps;
    ASSERT_TRUE(out.valid);
    sim::DriverCommand c;
    c.thrust_mps2 = out.thrust_mps2;
    c.body_rates_radps = out.body_rate_radps;
    driver->command(c);
    for (int k = 0; k < 10; ++k) driver->step(sink);
  }
  EXPECT_EQ(counted, 0) << "allocations in " << steps << " steps";
  EXPECT_EQ(tracker->output().mode, control::Mode::kBrakeHover);
  void* probe = ::operator new(32);  // the counter works
  ::operator delete(probe);
  EXPECT_GT(tn::test::allocations.load(), 0);
}

// The issue-14 paths: commands for 3 ms later (the predictor), a plan joined from 0.4 m off it, the
// same plan joined again after 0.4 s without a command, and the divergence guard tripping on a plan
// the vehicle cannot fly (the brake with its ramp) — none allocates.
TEST(TrackerNoAllocation, JoinGapGuardAndPrediction) {
  const VehicleConfig veh;
  auto driver = sim::DriverCore::create(veh, quiet_driver_options({0, 0, 2}), {});
  auto tracker = control::TrackerCore::create(veh, {});
  ASSERT_TRUE(driver.ok() && tracker.ok());
  LoopSink sink(&*tracker);
  run_loop(*driver, &*tracker, sink, 0.3);  // warm-up in hover
  long counted = 0;
  auto steps = [&](int n, bool command = true) {
    for (int i = 0; i < n; ++i) {
      tracker->planner_heartbeat(driver->now());
      if (command) {
        const long before = tn::test::allocations.load();
        const control::TrackerOutput& out = tracker->step(driver->now(), driver->now() + s_to_ns(0.003));
        counted += tn::test::allocations.load() - before;
        if (out.valid) {
          sim::DriverCommand c;
          c.thrust_mps2 = out.thrust_mps2;
          c.body_rates_radps = out.body_rate_radps;
          driver->command(c);
        }
      }
      for (int k = 0; k < 10; ++k) driver->step(sink);
    }
  };
  traj::State a, b;
  a.p = {0.4, 0, 2};  // 0.4 m from the vehicle: joined
  b.p = {4, 0, 2};
  const traj::Trajectory ref({traj::min_snap_fixed_time(a, b, 4.0)});
  ASSERT_EQ(tracker->submit({1, driver->now() + s_to_ns(0.05), true, ref}, driver->now()),
            control::SubmitResult::kAccepted);
  steps(150);
  EXPECT_EQ(tracker->stats().joins, 1u);
  steps(40, false);  // 0.4 s without a command (the driver's failsafe brakes)
  steps(100);
  EXPECT_EQ(tracker->stats().joins_after_gap, 1u);
  traj::State u0, u1;
  u0.p = sink.truth.back().s.p;
  u1.p = u0.p + Eigen::Vector3d(0, 0, 4);
  const traj::Trajectory wild({traj::min_snap_fixed_time(u0, u1, 0.8)});  // 36 m/s² up: not flyable
  ASSERT_EQ(tracker->submit({2, driver->now() + s_to_ns(0.02), true, wild}, driver->now()),
            control::SubmitResult::kAccepted);
  steps(200);
  EXPECT_EQ(tracker->stats().guard_trips, 1u);
  EXPECT_EQ(tracker->output().mode, control::Mode::kBrakeHover);
  EXPECT_EQ(counted, 0) << "allocations in the counted steps";
}

}  // namespace
}  // namespace tn::itest
