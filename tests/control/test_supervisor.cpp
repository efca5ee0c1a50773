#include <gtest/gtest.h>

#include "../common/options_yaml.hpp"
#include "tn/control/supervisor.hpp"
#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/poly.hpp"

namespace tn::control {
namespace {

constexpr TimeNs kS = kNsPerSec;
const Eigen::Vector3d kZero = Eigen::Vector3d::Zero();

// A verified rest-to-rest plan of `dur` seconds starting at `start`.
PlannedTrajectory plan(std::uint64_t id, TimeNs start, double dur, bool verified = true) {
  traj::State a, b;
  a.p = {0, 0, 1};
  b.p = {2, 0, 1};
  PlannedTrajectory p;
  p.plan_id = id;
  p.start_time = start;
  p.verified = verified;
  p.traj = traj::Trajectory({traj::min_snap_fixed_time(a, b, dur)});
  return p;
}

SupervisorOptions opts() {
  SupervisorOptions o;
  o.horizon_s = 0.4;
  o.heartbeat_timeout_s = 0.5;
  o.brake_decel_mps2 = 4.0;
  return o;
}

Supervisor make() {
  auto s = Supervisor::create(opts());
  EXPECT_TRUE(s.ok());
  return std::move(*s);
}

TEST(Supervisor, InitialWithoutTrajectoryBrakesToHover) {  // I
  Supervisor s = make();
  const Eigen::Vector3d p(1, 2, 3), v(1, 0, 0);
  const SupervisorOutput& o = s.update(10 * kS, p, v);
  EXPECT_EQ(o.mode, Mode::kBrakeHover);
  EXPECT_EQ(o.reason, Transition::kInitial);
  ASSERT_NE(o.reference, nullptr);
  EXPECT_TRUE(o.reference_changed);
  EXPECT_EQ(o.reference_start, 10 * kS);
  EXPECT_LT((o.reference->position(0) - p).norm(), 1e-12);
  EXPECT_LT((o.reference->velocity(0) - v).norm(), 1e-12);
  // Stays there, reference unchanged, without a trajectory.
  const SupervisorOutput& o2 = s.update(11 * kS, p, v);
  EXPECT_EQ(o2.mode, Mode::kBrakeHover);
  EXPECT_EQ(o2.reason, Transition::kNone);
  EXPECT_FALSE(o2.reference_changed);
}

TEST(Supervisor, BrakePieceEndsAtRestWithinTheDecelerationLimit) {
  const SupervisorOptions o = opts();
  for (const Eigen::Vector3d& v : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(5, 0, 0), Eigen::Vector3d(-3, 4, 1)}) {
    const traj::Piece b = Supervisor::brake_piece({0, 0, 1}, v, kZero, o);
    EXPECT_LT((b.velocity(0) - v).norm(), 1e-9);
    EXPECT_LT(b.velocity(b.duration).norm(), 1e-9);
    EXPECT_LT(b.acceleration(b.duration).norm(), 1e-9);
    EXPECT_LE(traj::poly::max_derivative_norm(b, 2), o.brake_decel_mps2 * 1.0001);
    EXPECT_GE(b.duration, o.brake_min_time_s);
  }
}

TEST(Supervisor, RejectsUnverifiedMalformedStaleAndExpired) {
  Supervisor s = make();
  EXPECT_EQ(s.submit(plan(1, 0, 2.0, false), 0), SubmitResult::kRejectedUnverified);
  PlannedTrajectory empty = plan(2, 0, 2.0);
  empty.traj = traj::Trajectory{};
  EXPECT_EQ(s.submit(empty, 0), SubmitResult::kRejectedMalformed);
  PlannedTrajectory nan = plan(2, 0, 2.0);
  nan.traj.pieces()[0].coeffs(0, 3) = std::nan("");
  EXPECT_EQ(s.submit(nan, 0), SubmitResult::kRejectedMalformed);
  PlannedTrajectory neg = plan(2, 0, 2.0);
  neg.traj.pieces()[0].duration = -1;
  EXPECT_EQ(s.submit(neg, 0), SubmitResult::kRejectedMalformed);
  EXPECT_EQ(s.submit(plan(5, 0, 2.0), 0), SubmitResult::kAccepted);
  EXPECT_EQ(s.submit(plan(5, 0, 2.0), 0), SubmitResult::kRejectedStale);
  EXPECT_EQ(s.submit(plan(4, 0, 2.0), 0), SubmitResult::kRejectedStale);
  EXPECT_EQ(s.submit(plan(6, 0, 2.0), 3 * kS), SubmitResult::kRejectedExpired);
  // Nothing unverified is ever tracked.
  Supervisor s2 = make();
  EXPECT_NE(s2.submit(plan(1, 0, 5.0, false), 0), SubmitResult::kAccepted);
  EXPECT_EQ(s2.update(0, kZero, kZero).mode, Mode::kBrakeHover);
}

TEST(Supervisor, PromoteToTrackingAtStartTime) {  // P from BRAKE_HOVER, pending until its start
  Supervisor s = make();
  s.update(0, kZero, kZero);
  ASSERT_EQ(s.submit(plan(1, 1 * kS, 3.0), 0), SubmitResult::kAccepted);
  s.heartbeat(kS / 2);
  EXPECT_EQ(s.update(kS / 2, kZero, kZero).mode, Mode::kBrakeHover);  // not started yet
  EXPECT_TRUE(s.has_pending());
  s.heartbeat(kS);
  const SupervisorOutput& o = s.update(kS, kZero, kZero);
  EXPECT_EQ(o.mode, Mode::kTracking);
  EXPECT_EQ(o.reason, Transition::kPromote);
  EXPECT_TRUE(o.reference_changed);
  EXPECT_EQ(o.plan_id, 1u);
  EXPECT_EQ(o.reference_start, kS);
  EXPECT_FALSE(s.has_pending());
}

TEST(Supervisor, CoverageLossFollowsToStopThenBrakes) {  // C, then E from FOLLOW_TO_STOP
  Supervisor s = make();
  ASSERT_EQ(s.submit(plan(1, 0, 2.0), 0), SubmitResult::kAccepted);
  TimeNs t = 0;
  for (; t < 16 * kS / 10; t += kS / 100) {  // heartbeats keep coming
    s.heartbeat(t);
    ASSERT_EQ(s.update(t, kZero, kZero).mode, Mode::kTracking) << t;
  }
  s.heartbeat(t);
  const SupervisorOutput& o = s.update(t + kS / 100, kZero, kZero);  // 2.0 − 1.61 < 0.4
  EXPECT_EQ(o.mode, Mode::kFollowToStop);
  EXPECT_EQ(o.reason, Transition::kCoverage);
  EXPECT_FALSE(o.reference_changed);  // still the same plan
  EXPECT_EQ(s.update(19 * kS / 10, kZero, kZero).mode, Mode::kFollowToStop);
  const Eigen::Vector3d p_end(2, 0, 1);
  const SupervisorOutput& e = s.update(2 * kS, p_end, kZero);
  EXPECT_EQ(e.mode, Mode::kBrakeHover);
  EXPECT_EQ(e.reason, Transition::kEnded);
  EXPECT_TRUE(e.reference_changed);
  EXPECT_LT((e.reference->position(e.reference->duration()) - p_end).norm(), 1e-9);  // hover in place
}

TEST(Supervisor, HeartbeatTimeoutFollowsToStopAndDoesNotResumeOnHeartbeat) {  // H
  Supervisor s = make();
  ASSERT_EQ(s.submit(plan(1, 0, 5.0), 0), SubmitResult::kAccepted);  // counts as a heartbeat at 0
  EXPECT_EQ(s.update(kS / 10, kZero, kZero).mode, Mode::kTracking);
  EXPECT_EQ(s.update(kS / 2, kZero, kZero).mode, Mode::kTracking);  // exactly at the timeout: fresh
  const SupervisorOutput& o = s.update(kS / 2 + 1, kZero, kZero);
  EXPECT_EQ(o.mode, Mode::kFollowToStop);
  EXPECT_EQ(o.reason, Transition::kHeartbeat);
  s.heartbeat(kS);  // the planner is back, but the old plan is not resumed
  EXPECT_EQ(s.update(kS, kZero, kZero).mode, Mode::kFollowToStop);
  // A fresh verified trajectory resumes tracking (P from FOLLOW_TO_STOP).
  ASSERT_EQ(s.submit(plan(2, kS, 3.0), kS), SubmitResult::kAccepted);
  const SupervisorOutput& r = s.update(kS + kS / 100, kZero, kZero);
  EXPECT_EQ(r.mode, Mode::kTracking);
  EXPECT_EQ(r.reason, Transition::kPromote);
  EXPECT_EQ(r.plan_id, 2u);
}

TEST(Supervisor, TrackingEndsDirectlyWhenUpdatesStop) {  // E from TRACKING
  Supervisor s = make();
  ASSERT_EQ(s.submit(plan(1, 0, 1.0), 0), SubmitResult::kAccepted);
  EXPECT_EQ(s.update(0, kZero, kZero).mode, Mode::kTracking);
  s.heartbeat(2 * kS);
  const SupervisorOutput& o = s.update(2 * kS, Eigen::Vector3d(2, 0, 1), Eigen::Vector3d(0.5, 0, 0));
  EXPECT_EQ(o.mode, Mode::kBrakeHover);
  EXPECT_EQ(o.reason, Transition::kEnded);
  EXPECT_LT((o.reference->velocity(0) - Eigen::Vector3d(0.5, 0, 0)).norm(), 1e-9);  // brakes from the state
}

TEST(Supervisor, ShortFreshPlanIsFollowedToStop) {  // P → FOLLOW_TO_STOP
  Supervisor s = make();
  s.update(0, kZero, kZero);
  ASSERT_EQ(s.submit(plan(1, 0, 0.3), 0), SubmitResult::kAccepted);  // shorter than the horizon
  const SupervisorOutput& o = s.update(0, kZero, kZero);
  EXPECT_EQ(o.mode, Mode::kFollowToStop);
  EXPECT_EQ(o.reason, Transition::kPromote);
  EXPECT_TRUE(o.reference_changed);
}

TEST(Supervisor, PromoteWithStaleHeartbeatFollowsToStop) {
  Supervisor s = make();
  ASSERT_EQ(s.submit(plan(1, 2 * kS, 5.0), 0), SubmitResult::kAccepted);  // heartbeat at 0 only
  const SupervisorOutput& o = s.update(2 * kS, kZero, kZero);             // starts 2 s later: planner silent
  EXPECT_EQ(o.mode, Mode::kFollowToStop);
  EXPECT_EQ(o.reason, Transition::kPromote);
}

TEST(Supervisor, NewerPlanReplacesActiveWhileTracking) {  // P from TRACKING
  Supervisor s = make();
  ASSERT_EQ(s.submit(plan(1, 0, 5.0), 0), SubmitResult::kAccepted);
  EXPECT_EQ(s.update(0, kZero, kZero).plan_id, 1u);
  ASSERT_EQ(s.submit(plan(2, kS / 10, 5.0), kS / 20), SubmitResult::kAccepted);
  const SupervisorOutput& o = s.update(kS / 10, kZero, kZero);
  EXPECT_EQ(o.mode, Mode::kTracking);
  EXPECT_EQ(o.reason, Transition::kPromote);
  EXPECT_EQ(o.plan_id, 2u);
  EXPECT_EQ(o.reference_start, kS / 10);
}

TEST(Supervisor, PendingPlanThatEndedBeforePromotionBrakes) {
  Supervisor s = make();
  ASSERT_EQ(s.submit(plan(1, 0, 1.0), 0), SubmitResult::kAccepted);
  const SupervisorOutput& o = s.update(3 * kS, kZero, kZero);
  EXPECT_EQ(o.mode, Mode::kBrakeHover);
  EXPECT_EQ(o.reason, Transition::kEnded);
}

TEST(SupervisorOptions, LoadAndValidate) {
  const auto o = tn::test::load_yaml<SupervisorOptions>("horizon: 0.3\nheartbeat_timeout: 1.0\nbrake:\n  decel: 3\n");
  EXPECT_DOUBLE_EQ(o.horizon_s, 0.3);
  EXPECT_DOUBLE_EQ(o.heartbeat_timeout_s, 1.0);
  EXPECT_DOUBLE_EQ(o.brake_decel_mps2, 3.0);
  EXPECT_FALSE(tn::test::load_yaml_status<SupervisorOptions>("heartbeat_timeout: 0\n").ok());
  SupervisorOptions neg;
  neg.brake_decel_mps2 = -1;
  EXPECT_FALSE(Supervisor::create(neg).ok());
}

}  // namespace
}  // namespace tn::control
