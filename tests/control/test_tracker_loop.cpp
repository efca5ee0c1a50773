// Supervisor + MPC + test plant in one loop, as tn-tracker will run them (without DDS).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "quad_model.hpp"
#include "tn/control/mpc.hpp"
#include "tn/control/supervisor.hpp"
#include "tn/trajectory/lqmt.hpp"

namespace tn::control {
namespace {

traj::State rest(const Eigen::Vector3d& p) {
  traj::State s;
  s.p = p;
  return s;
}

struct Loop {
  VehicleConfig veh{};
  Mpc mpc = std::move(*Mpc::create(veh));
  Supervisor sup = std::move(*Supervisor::create());
  testing::Plant plant{veh.motor_time_constant_s, veh.drag_coeff_per_s};
  std::vector<Mode> modes;
  bool in_bounds = true;

  // One 100 Hz cycle at time `now`.
  void cycle(TimeNs now) {
    const Eigen::Vector3d a_ref = mpc.has_reference()
                                      ? Eigen::Vector3d(mpc.reference_at(now).R.col(2) * mpc.reference_at(now).thrust -
                                                        Eigen::Vector3d(0, 0, kGravity))
                                      : Eigen::Vector3d::Zero();
    const SupervisorOutput& o = sup.update(now, plant.state().p, plant.state().v, a_ref);
    if (o.reference_changed) mpc.set_reference(*o.reference, o.reference_start, 0.0);
    if (modes.empty() || modes.back() != o.mode) modes.push_back(o.mode);
    VehicleState s;
    s.p = plant.state().p;
    s.v = plant.state().v;
    s.q = plant.state().q;
    const MpcCommand c = mpc.compute(s, now);
    if (!c.valid || c.thrust_mps2 < veh.thrust_min_mps2 || c.thrust_mps2 > veh.thrust_max_mps2 ||
        c.body_rate_radps.lpNorm<Eigen::Infinity>() > veh.body_rate_max_radps)
      in_bounds = false;
    plant.step(c.thrust_mps2, c.body_rate_radps, 0.01);
  }
};

TEST(TrackerLoop, ReplanThenPlannerSilentFollowsToStopAndHovers) {
  Loop L;
  L.plant.state().p = {0, 0, 1.5};
  const TimeNs s = kNsPerSec;
  // Plan 1: 5 m along x in 2.5 s. Plan 2 (at 1.0 s): from plan 1's state at 1.2 s to (4, 2, 2), 2 s.
  const traj::Trajectory t1({traj::min_snap_fixed_time(rest({0, 0, 1.5}), rest({5, 0, 1.5}), 2.5)});
  PlannedTrajectory p1{1, 0, true, t1};
  const traj::Trajectory t2({traj::min_snap_fixed_time(t1.state(1.2), rest({4, 2, 2}), 2.0)});
  PlannedTrajectory p2{2, s_to_ns(1.2), true, t2};
  double err2 = 0;
  int n = 0;
  for (int i = 0; i < 500; ++i) {
    const TimeNs now = i * s / 100;
    if (i == 0) {
      ASSERT_EQ(L.sup.submit(p1, now), SubmitResult::kAccepted);
    }
    if (i == 100) {
      ASSERT_EQ(L.sup.submit(p2, now), SubmitResult::kAccepted);
    }
    if (now <= s_to_ns(1.5)) L.sup.heartbeat(now);  // then the planner falls silent
    L.cycle(now);
    const double t = i * 0.01;
    const Eigen::Vector3d ref = t < 1.2 ? t1.position(t) : t2.position(std::min(t - 1.2, 2.0));
    err2 += (L.plant.state().p - ref).squaredNorm();
    ++n;
  }
  const std::vector<Mode> expect{Mode::kTracking, Mode::kFollowToStop, Mode::kBrakeHover};
  EXPECT_EQ(L.modes, expect);
  EXPECT_TRUE(L.in_bounds);
  EXPECT_LT(std::sqrt(err2 / n), 0.05);
  EXPECT_LT((L.plant.state().p - Eigen::Vector3d(4, 2, 2)).norm(), 0.02);  // hovering at plan 2's end
  EXPECT_LT(L.plant.state().v.norm(), 0.02);
}

TEST(TrackerLoop, NoTrajectoryWhileMovingBrakesWithinTheLimit) {
  Loop L;
  L.plant.state().p = {0, 0, 2};
  L.plant.state().v = {3, -1, 0};  // e.g. the tracker restarted in flight
  double max_acc = 0;
  Eigen::Vector3d v_prev = L.plant.state().v;
  for (int i = 0; i < 400; ++i) {
    L.cycle(i * kNsPerSec / 100);
    const Eigen::Vector3d v = L.plant.state().v;
    if (i > 10) max_acc = std::max(max_acc, ((v - v_prev) / 0.01).head<2>().norm());
    v_prev = v;
  }
  ASSERT_EQ(L.modes.size(), 1u);
  EXPECT_EQ(L.modes[0], Mode::kBrakeHover);
  EXPECT_TRUE(L.in_bounds);
  EXPECT_LT(L.plant.state().v.norm(), 0.02);
  // Horizontal deceleration follows the braking reference (4 m/s² peak) with some tracking slack.
  EXPECT_LT(max_acc, 1.5 * SupervisorOptions{}.brake_decel_mps2);
  // Stopped about where a 3.16 m/s stop at ≤ 4 m/s² ends (p + v·T/2), not back at the start.
  EXPECT_GT(L.plant.state().p.x(), 1.0);
}

}  // namespace
}  // namespace tn::control
