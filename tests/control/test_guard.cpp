// Issue 14's tracker pieces: the divergence guard (guard.hpp, and the supervisor's D transition),
// the join (join.hpp), the state predictor (predictor.hpp), the delay estimator (delay.hpp) and
// TrackerCore using them in closed loop with the test plant (quad_model.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <vector>

#include "../common/options_yaml.hpp"
#include "quad_model.hpp"
#include "tn/control/delay.hpp"
#include "tn/control/guard.hpp"
#include "tn/control/join.hpp"
#include "tn/control/predictor.hpp"
#include "tn/control/tracker_core.hpp"
#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/poly.hpp"

namespace tn::control {
namespace {

constexpr TimeNs ms(double x) { return s_to_ns(x * 1e-3); }

traj::State rest(const Eigen::Vector3d& p) {
  traj::State s;
  s.p = p;
  return s;
}

// ------------------------------------------------------------------------------------------------
// DivergenceGuard

TEST(Guard, AGrowingErrorBeyondItsBoundTripsAfterTheConfiguredTime) {
  GuardOptions o;  // 0.4 m, 0.2 s
  DivergenceGuard g(o);
  double first_trip = -1;
  for (int i = 0; i <= 100; ++i) {  // 1 s at 100 Hz, the position error growing 0.3 → 1.3 m
    const double t = i * 0.01;
    const GuardTrip& r = g.update(s_to_ns(t), true, 0.3 + t, 0.2, 0.05);
    if (r.tripped && first_trip < 0) {
      first_trip = t;
      EXPECT_EQ(r.quantity, GuardQuantity::kPosition);
      EXPECT_NEAR(r.value, 0.3 + t, 1e-9);
      EXPECT_DOUBLE_EQ(r.bound, 0.4);
      EXPECT_NEAR(r.duration_s, 0.2, 0.011);
    }
  }
  // Beyond 0.4 m from t = 0.11 s on: trips 0.2 s later.
  EXPECT_NEAR(first_trip, 0.31, 0.011);
}

TEST(Guard, AShrinkingErrorDoesNotTripUnlessFarBeyondItsBound) {
  DivergenceGuard g;
  // An error converging from 1.8 m/s, for 2 s: never.
  for (int i = 0; i <= 200; ++i) {
    const double t = i * 0.01;
    EXPECT_FALSE(g.update(s_to_ns(t), true, 0.3, 1.8 * std::exp(-t), 0.1).tripped) << t;
  }
  // Shrinking but above hard_factor (2) times the bound all along: trips after the time.
  DivergenceGuard h;
  bool tripped = false;
  for (int i = 0; i <= 40 && !tripped; ++i) tripped = h.update(s_to_ns(i * 0.01), true, 1.6 - 0.01 * i, 0, 0).tripped;
  EXPECT_TRUE(tripped);
}

TEST(Guard, NotFollowingNaNAttitudeAndOptions) {
  DivergenceGuard g;
  for (int i = 0; i < 100; ++i) EXPECT_FALSE(g.update(s_to_ns(i * 0.01), false, 5.0, 5.0, 2.0).tripped);
  // A NaN error is the worst: it trips after the time.
  bool tripped = false;
  for (int i = 0; i <= 31 && !tripped; ++i) tripped = g.update(s_to_ns(1 + i * 0.01), true, std::nan(""), 0, 0).tripped;
  EXPECT_TRUE(tripped);
  // Attitude: 50° against the 40° bound, growing.
  DivergenceGuard a;
  GuardTrip last;
  for (int i = 0; i <= 31 && !last.tripped; ++i)
    last = a.update(s_to_ns(i * 0.01), true, 0, 0, (50.0 + i) * M_PI / 180);
  EXPECT_TRUE(last.tripped);
  EXPECT_EQ(last.quantity, GuardQuantity::kAttitude);
  EXPECT_STREQ(to_string(last.quantity), "attitude");
  // The vehicle's own tilt beyond 85° trips after 30 ms, even with no error (a reference it cannot fly).
  DivergenceGuard t;
  GuardTrip tt;
  int cycles = 0;
  for (int i = 0; i < 10 && !tt.tripped; ++i, ++cycles)
    tt = t.update(s_to_ns(i * 0.01), true, 0, 0, 0, 88.0 * M_PI / 180);
  EXPECT_TRUE(tt.tripped);
  EXPECT_EQ(tt.quantity, GuardQuantity::kTilt);
  EXPECT_EQ(cycles, 4);
  EXPECT_FALSE(DivergenceGuard().update(0, true, 0, 0, 0, 80.0 * M_PI / 180).tripped);

  const auto o = tn::test::load_yaml<GuardOptions>("position: 0.8\ntime: 0.5\nresume:\n  position: 0.2\n");
  EXPECT_DOUBLE_EQ(o.position_m, 0.8);
  EXPECT_DOUBLE_EQ(o.time_s, 0.5);
  EXPECT_DOUBLE_EQ(o.resume_position_m, 0.2);
  const Status s = tn::test::load_yaml_status<GuardOptions>("time: 0\n");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("time"), std::string::npos) << s.message();
}

// ------------------------------------------------------------------------------------------------
// Supervisor: D

TEST(SupervisorDiverged, BrakesFromTheStateAndResumesOnlyNearTheVehicle) {
  auto sup = Supervisor::create();
  ASSERT_TRUE(sup.ok());
  const traj::Trajectory t1({traj::min_snap_fixed_time(rest({0, 0, 1}), rest({5, 0, 1}), 3.0)});
  ASSERT_EQ(sup->submit({1, 0, true, t1}, 0), SubmitResult::kAccepted);
  sup->heartbeat(0);
  EXPECT_EQ(sup->update(ms(10), {0, 0, 1}, {0, 0, 0}).mode, Mode::kTracking);
  // A pending plan accepted before the trip is dropped with it.
  ASSERT_EQ(sup->submit({2, ms(500), true, t1}, ms(20)), SubmitResult::kAccepted);
  const Eigen::Vector3d p(1.0, 0.3, 1.2), v(2.0, 0.5, 0.0);
  const SupervisorOutput& d = sup->diverged(ms(30), p, v, Eigen::Vector3d::Zero(), 0.3, 0.5);
  EXPECT_EQ(d.mode, Mode::kBrakeHover);
  EXPECT_EQ(d.reason, Transition::kDiverged);
  EXPECT_STREQ(to_string(d.reason), "tracking error diverged");
  ASSERT_TRUE(d.reference_changed && d.reference);
  EXPECT_LT((d.reference->position(0) - p).norm(), 1e-9);  // the brake starts on the vehicle
  EXPECT_LT((d.reference->velocity(0) - v).norm(), 1e-9);
  EXPECT_FALSE(sup->has_pending());
  EXPECT_TRUE(sup->holding_for_near());
  // Braking on past the old pending plan's start.
  EXPECT_EQ(sup->update(ms(600), p, v).mode, Mode::kBrakeHover);
  // A fresh plan 1 m from the vehicle: dropped at its start, the hover goes on.
  const Eigen::Vector3d at(2.0, 0.5, 1.2);
  const traj::Trajectory far({traj::min_snap_fixed_time(rest(at + Eigen::Vector3d(1, 0, 0)), rest({6, 0, 1}), 3.0)});
  ASSERT_EQ(sup->submit({3, ms(700), true, far}, ms(650)), SubmitResult::kAccepted);
  EXPECT_EQ(sup->update(ms(710), at, Eigen::Vector3d::Zero()).mode, Mode::kBrakeHover);
  EXPECT_EQ(sup->far_rejections(), 1u);
  EXPECT_TRUE(sup->holding_for_near());
  // One that starts at the vehicle (0.1 m off, at rest): promoted.
  const traj::Trajectory near({traj::min_snap_fixed_time(rest(at + Eigen::Vector3d(0.1, 0, 0)), rest({6, 0, 1}), 3.0)});
  ASSERT_EQ(sup->submit({4, ms(800), true, near}, ms(750)), SubmitResult::kAccepted);
  sup->heartbeat(ms(790));
  const SupervisorOutput& r = sup->update(ms(810), at, Eigen::Vector3d::Zero());
  EXPECT_EQ(r.mode, Mode::kTracking);
  EXPECT_EQ(r.reason, Transition::kPromote);
  EXPECT_EQ(r.plan_id, 4u);
  EXPECT_FALSE(sup->holding_for_near());
}

// ------------------------------------------------------------------------------------------------
// join_error_piece

TEST(Join, TheErrorPieceStartsOnTheVehicleEndsOnThePlanAndKeepsItsBounds) {
  JoinOptions o;
  const traj::Trajectory plan({traj::min_snap_fixed_time(rest({0, 0, 1.5}), rest({8, 0, 1.5}), 8.0)});
  const Eigen::Vector3d ep(-0.3, 0.2, 0.1), ev(-2.0, 0.0, 0.5), ea(1.0, 0, 0);
  const traj::Piece e = join_error_piece(ep, ev, ea, plan, 3.0, o);
  EXPECT_GE(e.duration, o.min_time_s);
  EXPECT_LE(e.duration, o.max_time_s);
  EXPECT_LT((e.position(0) - ep).norm(), 1e-9);
  EXPECT_LT((e.velocity(0) - ev).norm(), 1e-9);
  EXPECT_LT((e.acceleration(0) - ea).norm(), 1e-9);
  for (int d = 0; d <= 3; ++d) EXPECT_LT(e.derivative(e.duration, d).norm(), 1e-6) << "derivative " << d;
  EXPECT_LE(traj::poly::max_derivative_norm(e, 2), o.accel_mps2 * 1.001);
  EXPECT_LE(traj::poly::max_derivative_norm(e, 3), o.jerk_mps3 * 1.001);
  // No more than `overshoot` past the plan against the start error's direction.
  for (int i = 0; i <= 100; ++i)
    EXPECT_GT(e.position(e.duration * i / 100).dot(ep.normalized()), -o.overshoot_m - 1e-3);
  // A larger velocity error takes longer; a tiny error the shortest time.
  EXPECT_GT(join_error_piece(ep, 2.0 * ev, ea, plan, 3.0, o).duration, e.duration);
  EXPECT_LT(join_error_piece({0.06, 0, 0}, {0, 0, 0}, {0, 0, 0}, plan, 3.0, o).duration, 0.6);

  auto node = ConfigNode::parse("accel: 6\nmax_time: 0.2\n", "join.yaml");
  ASSERT_TRUE(node.ok());
  const Status s = JoinOptions{}.load(*node);  // max_time below min_time
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("max_time"), std::string::npos) << s.message();
}

// ------------------------------------------------------------------------------------------------
// StatePredictor

TEST(Predictor, WithoutCommandsItHoldsTheHeightAndFliesOn) {
  const VehicleConfig veh;
  StatePredictor pr(veh, 0.05);
  const Eigen::Vector3d p(1, 2, 3), v(2, -1, 0);
  const PredictedState s = pr.predict(p, v, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), 0, ms(50));
  EXPECT_FALSE(s.thrust_known);
  // Level at hover thrust: only the drag acts (k v).
  const Eigen::Vector3d expect = p + v * (1 - std::exp(-veh.drag_coeff_per_s * 0.05)) / veh.drag_coeff_per_s;
  EXPECT_LT((s.p - expect).norm(), 1e-6);
  EXPECT_NEAR(s.thrust_mps2, kGravity, 1e-9);
  // Not asked to predict: unchanged.
  const PredictedState same = pr.predict(p, v, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), ms(5), 0);
  EXPECT_EQ(same.p, p);
}

TEST(Predictor, MatchesThePlantFlyingTheRecordedCommands) {
  const VehicleConfig veh;  // τ = 30 ms; the plant's rates follow at once, so the predictor's τ_ω = 0
  StatePredictor pr(veh, 0.0);
  testing::Plant plant(veh.motor_time_constant_s, veh.drag_coeff_per_s);
  plant.state().p = {0, 0, 1};
  plant.state().v = {1, 0, 0};
  // 0.3 s of commands every 10 ms (thrust steps and rolling/pitching rates), applied as recorded.
  std::vector<std::pair<double, Eigen::Vector3d>> cmds;
  for (int i = 0; i < 30; ++i) {
    const double T = 12.0 + 3.0 * std::sin(0.5 * i);
    const Eigen::Vector3d w(0.8 * std::sin(0.3 * i), -0.5, 0.1);
    pr.record(ms(10.0 * i), T, w);
    cmds.emplace_back(T, w);
    if (i < 25) plant.step(T, w, 0.01);
  }
  const TimeNs t = ms(250);
  // From the plant's state at 0.25 s (its thrust unknown to the predictor: reconstructed from the
  // commands), predicted 50 ms on; the plant flies the same commands.
  const testing::PlantState at = plant.state();
  const PredictedState s = pr.predict(at.p, at.v, at.q, cmds[25].second, t, t + ms(50));
  for (int i = 25; i < 30; ++i) plant.step(cmds[i].first, cmds[i].second, 0.01);
  EXPECT_TRUE(s.thrust_known);
  EXPECT_LT((s.p - plant.state().p).norm(), 2e-4) << s.p.transpose() << " vs " << plant.state().p.transpose();
  EXPECT_LT((s.v - plant.state().v).norm(), 5e-3);
  EXPECT_LT(s.q.angularDistance(plant.state().q), 1e-3);
  EXPECT_NEAR(s.thrust_mps2, plant.state().thrust, 0.05);
}

// ------------------------------------------------------------------------------------------------
// DelayEstimator

TEST(Delay, ExtrapolatesTheClockAndAddsTheMeasuredDelays) {
  DelayOptions o;  // extrapolation ≤ 0.1 s wall, latency 0.5 ms
  DelayEstimator d(o);
  const TimeNs sys0 = s_to_ns(1000.0);
  // A sample at sim 5 s sent at sys0, received 0.2 ms later; rate 0.5.
  d.clock_sample(s_to_ns(5.0), sys0, sys0 + ms(0.2), 0.5);
  EXPECT_EQ(d.now(sys0 + ms(0.2)), s_to_ns(5.0) + ms(0.1));
  // Received promptly and no newer one for 40 ms of wall: the simulator stalled, not us: at most
  // transit + allowance (20.2 ms wall, 10.1 ms sim).
  EXPECT_EQ(d.now(sys0 + ms(40)), s_to_ns(5.0) + ms(10.1));
  // A sample that reached us 60 ms late (our DDS thread starved): 30 ms of sim since it was sent.
  d.clock_sample(s_to_ns(5.01), sys0 + ms(20), sys0 + ms(80), 0.5);
  EXPECT_EQ(d.now(sys0 + ms(80)), s_to_ns(5.01) + ms(30));
  // At most 0.1 s of wall (50 ms sim), and never backwards.
  d.clock_sample(s_to_ns(5.02), sys0 + ms(40), sys0 + ms(400), 0.5);
  EXPECT_EQ(d.now(sys0 + ms(500)), s_to_ns(5.02) + ms(50));
  d.clock_sample(s_to_ns(5.03), sys0 + ms(60), sys0 + ms(60.2), 0.5);
  EXPECT_EQ(d.now(sys0 + ms(60.2)), s_to_ns(5.02) + ms(50));
  // Application time: + rate·(compute + transport) + latency.
  d.cycle_done(0.0004);
  EXPECT_NEAR(ns_to_s(d.apply_at(s_to_ns(6.0)) - s_to_ns(6.0)), 0.5 * (0.0004 + 0.0002) + 0.0005, 1e-7);
  // Paused: no extrapolation.
  DelayEstimator p(o);
  p.clock_sample(s_to_ns(1.0), sys0, sys0, 0.0);
  EXPECT_EQ(p.now(sys0 + ms(80)), s_to_ns(1.0));
}

// ------------------------------------------------------------------------------------------------
// TrackerCore in closed loop with the test plant, commands delayed.

struct CoreLoop {
  VehicleConfig veh;
  TrackerCore core;
  testing::Plant plant;
  double delay_s;  // odometry → command taking effect
  std::deque<std::pair<TimeNs, std::pair<double, Eigen::Vector3d>>> pending;
  double thrust = kGravity;
  Eigen::Vector3d rates = Eigen::Vector3d::Zero();

  CoreLoop(const TrackerOptions& o, double delay, double thrust_gain = 1.0)
      : core(std::move(*TrackerCore::create(VehicleConfig{}, o))),
        plant(veh.motor_time_constant_s, veh.drag_coeff_per_s, thrust_gain),
        delay_s(delay) {}

  /// One 10 ms cycle at `now`; the odometry is the plant's state at `now`, the command acts at
  /// now + delay (told to the tracker when `tell`).
  const TrackerOutput& cycle(TimeNs now, bool tell = true) {
    OdometryInput in;
    in.stamp = now;
    in.p = plant.state().p;
    in.v = plant.state().v;
    in.q = plant.state().q;
    core.set_odometry(in);
    // The IMU: the body rates and the specific force (thrust and drag) of the plant.
    const Eigen::Matrix3d R = plant.state().q.toRotationMatrix();
    core.set_imu(
        now, rates,
        Eigen::Vector3d(0, 0, plant.state().thrust) - veh.drag_coeff_per_s * (R.transpose() * plant.state().v));
    const TrackerOutput& out = core.step(now, tell ? now + s_to_ns(delay_s) : now);
    if (out.valid) pending.push_back({now + s_to_ns(delay_s), {out.thrust_mps2, out.body_rate_radps}});
    for (int k = 0; k < 10; ++k) {  // 1 ms plant steps, the commands taking effect when due
      const TimeNs t = now + ms(k);
      while (!pending.empty() && pending.front().first <= t) {
        thrust = pending.front().second.first;
        rates = pending.front().second.second;
        pending.pop_front();
      }
      plant.step(thrust, rates, 0.001);
    }
    return out;
  }
};

TEST(TrackerDelay, PredictingOverTheDelayTracksWhereTheRawSampleDiverges) {
  // 80 ms from odometry to the command taking effect (eight cycles: a starved tracker).
  const traj::Trajectory tr({traj::min_snap_fixed_time(rest({0, 0, 1.5}), rest({4, 1, 1.5}), 3.0)});
  double rms[2] = {0, 0};
  std::uint64_t late[2] = {0, 0};
  for (int predict = 0; predict < 2; ++predict) {
    TrackerOptions o;
    o.predict_odometry = predict != 0;
    CoreLoop L(o, 0.08);
    L.plant.state().p = {0, 0, 1.5};
    ASSERT_EQ(L.core.submit({1, ms(100), true, tr}, 0), SubmitResult::kAccepted);
    double se = 0;
    int n = 0;
    for (int i = 0; i < 400; ++i) {
      const TimeNs now = ms(10.0 * i);
      L.core.planner_heartbeat(now);
      L.cycle(now, predict != 0);
      const double t = std::clamp(ns_to_s(now) + 0.01 - 0.1, 0.0, tr.duration());  // the plant is at the cycle's end
      if (ns_to_s(now) > 0.1) {
        se += (L.plant.state().p - tr.position(t)).squaredNorm();
        ++n;
      }
    }
    rms[predict] = std::sqrt(se / n);
    late[predict] = L.core.stats().late_cycles;
    if (predict) {
      EXPECT_NEAR(L.core.stats().prediction_max_s, 0.08, 1e-6);
      EXPECT_EQ(L.core.output().apply_at - L.core.output().stamp, ms(80));
    }
  }
  std::printf("80 ms delay: tracking RMS %.4f m predicted, %.4f m on the raw sample\n", rms[1], rms[0]);
  EXPECT_LT(rms[1], 0.01);
  EXPECT_GT(rms[0], 0.2);    // acting on the stale state it diverges (at 30 ms: 1 mm, at 60 ms: 4.5 cm)
  EXPECT_EQ(late[1], 400u);  // every cycle predicted 80 ms > late_threshold (20 ms): counted
  EXPECT_EQ(late[0], 0u);    // not told of the delay: nothing to count
}

// A stalled tracker (0.4 s without a command: a starved process) while the flight controller
// braked the vehicle to a stop: the plan went on at 2 m/s. On the next cycle the tracker joins the
// same plan again from the vehicle; without that it would hand the MPC the whole error.
TEST(TrackerDelay, AfterAStallTheSamePlanIsJoinedAgain) {
  const traj::Trajectory tr({traj::min_snap_fixed_time(rest({0, 0, 1.5}), rest({10, 0, 1.5}), 8.0)});
  for (const bool rejoin : {true, false}) {
    TrackerOptions o;
    o.mpc.max_attitude_error_rad = M_PI;
    if (!rejoin) o.join.after_gap_s = 10.0;
    CoreLoop L(o, 0.002);
    L.plant.state().p = {0, 0, 1.5};
    ASSERT_EQ(L.core.submit({1, 0, true, tr}, 0), SubmitResult::kAccepted);
    double max_tilt = 0, max_err_after = 0;
    TimeNs now = 0;
    for (int i = 0; i < 600; ++i, now += ms(10)) {
      L.core.planner_heartbeat(now);
      if (i >= 300 && i < 340) {  // stalled; the flight controller stops the vehicle, level
        L.plant.state().v.setZero();
        L.plant.state().q.setIdentity();
        L.plant.state().thrust = kGravity;
        L.thrust = kGravity;
        L.rates.setZero();
        L.pending.clear();
        L.plant.step(kGravity, Eigen::Vector3d::Zero(), 0.01);
        continue;
      }
      L.cycle(now);
      max_tilt =
          std::max(max_tilt, std::acos(std::clamp(L.plant.state().q.toRotationMatrix()(2, 2), -1.0, 1.0)) * 180 / M_PI);
      if (i > 500)
        max_err_after = std::max(max_err_after, (L.plant.state().p - tr.position(ns_to_s(now) + 0.01)).norm());
    }
    std::printf(
        "stall of 0.4 s at 2 m/s, %s: joins after a gap %llu, max tilt %.0f deg, error 1.6 s later %.3f m, "
        "guard trips %llu\n",
        rejoin ? "joined again" : "not joined", static_cast<unsigned long long>(L.core.stats().joins_after_gap),
        max_tilt, max_err_after, static_cast<unsigned long long>(L.core.stats().guard_trips));
    if (rejoin) {
      EXPECT_EQ(L.core.stats().joins_after_gap, 1u);
      EXPECT_EQ(L.core.stats().guard_trips, 0u);
      EXPECT_LT(max_tilt, 55.0);
      EXPECT_LT(max_err_after, 0.03);
      EXPECT_EQ(L.core.output().mode, Mode::kTracking);
    } else {
      EXPECT_EQ(L.core.stats().joins_after_gap, 0u);
      EXPECT_GT(max_tilt, 60.0);  // the whole error handed to the MPC
    }
  }
}

TEST(TrackerGuard, ThrustLossTripsTheGuardBrakesToAHoverAndResumesOnlyNear) {
  TrackerOptions o;
  CoreLoop L(o, 0.002);
  L.plant.state().p = {0, 0, 1.5};
  // 8 m along x, climbing 1 m, in 5 s; at 1.5 s the motors lose 70 % of their thrust (3 g → 0.9 g
  // at most): the vehicle sinks below its plan, the error growing; at 2.5 s they recover.
  const traj::Trajectory plan({traj::min_snap_fixed_time(rest({0, 0, 1.5}), rest({8, 0, 2.5}), 5.0)});
  ASSERT_EQ(L.core.submit({1, ms(50), true, plan}, 0), SubmitResult::kAccepted);
  double t_trip = -1, v_at_trip = 0, max_accel_after = 0, max_err_before = 0;
  Eigen::Vector3d p_at_trip = Eigen::Vector3d::Zero(), v_prev = Eigen::Vector3d::Zero();
  TimeNs now = 0;
  for (int i = 0; i < 700; ++i, now += ms(10)) {
    if (i == 150) L.plant.set_thrust_gain(0.3);
    if (i == 250) L.plant.set_thrust_gain(1.0);
    L.core.planner_heartbeat(now);
    const TrackerOutput& out = L.cycle(now);
    ASSERT_TRUE(out.valid);
    if (t_trip < 0 && i < 150) max_err_before = std::max(max_err_before, out.position_error_m.norm());
    if (t_trip > 0 && i > 280)  // the brake, thrust back
      max_accel_after = std::max(max_accel_after, (L.plant.state().v - v_prev).norm() / 0.01);
    v_prev = L.plant.state().v;
    if (out.guard_tripped) {
      EXPECT_LT(t_trip, 0) << "tripped twice";
      t_trip = ns_to_s(now);
      v_at_trip = L.plant.state().v.norm();
      p_at_trip = L.plant.state().p;
      EXPECT_EQ(out.mode, Mode::kBrakeHover);
      EXPECT_EQ(out.reason, Transition::kDiverged);
    }
  }
  std::printf(
      "thrust loss at 1.5 s: guard tripped at %.2f s (%.2f m/s, %.2f m below the plan): %s; then at rest "
      "%.3f m/s at (%.2f %.2f %.2f)\n",
      t_trip, v_at_trip, plan.position(std::min(t_trip - 0.05, 5.0)).z() - p_at_trip.z(), L.core.guard_reason(),
      L.plant.state().v.norm(), L.plant.state().p.x(), L.plant.state().p.y(), L.plant.state().p.z());
  EXPECT_LT(max_err_before, 0.05);  // tracking fine before the loss
  ASSERT_GT(t_trip, 1.5);
  EXPECT_LT(t_trip, 3.0);
  EXPECT_EQ(L.core.stats().guard_trips, 1u);
  EXPECT_NE(std::strstr(L.core.guard_reason(), "error"), nullptr);
  // Braked to a hover: at rest, stopped where a brake from the trip's speed at the configured
  // deceleration ends (not on along the plan), within the brake's limit once the thrust is back.
  EXPECT_EQ(L.core.output().mode, Mode::kBrakeHover);
  EXPECT_LT(L.plant.state().v.norm(), 0.05);
  // (The brake's 7th-order profile covers v²/decel, twice a constant deceleration's, plus its ramp.)
  EXPECT_LT((L.plant.state().p - p_at_trip).head<2>().norm(),
            1.5 * v_at_trip * v_at_trip / o.supervisor.brake_decel_mps2 + 0.3);
  EXPECT_LT(max_accel_after, 1.5 * o.supervisor.brake_decel_mps2);
  // A fresh plan starting 1 m from the vehicle: dropped, the hover goes on.
  const Eigen::Vector3d here = L.plant.state().p;
  const traj::Trajectory far({traj::min_snap_fixed_time(rest(here + Eigen::Vector3d(0, 1, 0)), rest(here), 2.0)});
  ASSERT_EQ(L.core.submit({2, now + ms(20), true, far}, now), SubmitResult::kAccepted);
  for (int i = 0; i < 50; ++i, now += ms(10)) {
    L.core.planner_heartbeat(now);
    L.cycle(now);
  }
  EXPECT_EQ(L.core.output().mode, Mode::kBrakeHover);
  EXPECT_EQ(L.core.stats().far_rejections, 1u);
  EXPECT_LT((L.plant.state().p - here).norm(), 0.05);
  // One from where the vehicle is: tracked.
  const Eigen::Vector3d goal = here + Eigen::Vector3d(1, 0, 0);
  const traj::Trajectory near({traj::min_snap_fixed_time(rest(here), rest(goal), 2.0)});
  ASSERT_EQ(L.core.submit({3, now + ms(20), true, near}, now), SubmitResult::kAccepted);
  for (int i = 0; i < 300; ++i, now += ms(10)) {
    L.core.planner_heartbeat(now);
    L.cycle(now);
    if (i == 100) {
      EXPECT_EQ(L.core.output().mode, Mode::kTracking);
    }
  }
  EXPECT_LT((L.plant.state().p - goal).norm(), 0.03);
  EXPECT_EQ(L.core.stats().guard_trips, 1u);
}

/// Throws a hovering vehicle: velocity v, tilted so that its thrust gives acceleration a; reports
/// where the guard tripped and how far the vehicle went from there until it stopped.
struct Throw {
  double t_trip = -1, v_trip = 0, after_trip = 0, max_dist = 0, min_z = 1e9, end_speed = 0;
  std::uint64_t trips = 0;
};
Throw throw_vehicle(const Eigen::Vector3d& v, const Eigen::Vector3d& a) {
  TrackerOptions o;
  CoreLoop L(o, 0.002);
  L.plant.state().p = {0, 0, 1.5};
  const traj::Trajectory plan({traj::min_snap_fixed_time(rest({0, 0, 1.5}), rest({0.5, 0, 1.5}), 20.0)});
  EXPECT_EQ(L.core.submit({1, ms(20), true, plan}, 0), SubmitResult::kAccepted);
  TimeNs now = 0;
  for (int i = 0; i < 100; ++i, now += ms(10)) {
    L.core.planner_heartbeat(now);
    L.cycle(now);
  }
  const Eigen::Vector3d f = a + Eigen::Vector3d(0, 0, kGravity);
  L.plant.state().v = v;
  L.plant.state().q = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), f.normalized());
  L.plant.state().thrust = f.norm();
  L.thrust = f.norm();
  const Eigen::Vector3d p0 = L.plant.state().p;
  Throw r;
  Eigen::Vector3d p_trip = Eigen::Vector3d::Zero();
  const TimeNs t_throw = now;
  for (int i = 0; i < 400; ++i, now += ms(10)) {
    L.core.planner_heartbeat(now);
    const TrackerOutput& out = L.cycle(now);
    if (out.guard_tripped && r.t_trip < 0) {
      r.t_trip = ns_to_s(now - t_throw);
      r.v_trip = L.plant.state().v.norm();
      p_trip = L.plant.state().p;
    }
    if (r.t_trip >= 0) r.after_trip = std::max(r.after_trip, (L.plant.state().p - p_trip).norm());
    r.min_z = std::min(r.min_z, L.plant.state().p.z());
    r.max_dist = std::max(r.max_dist, (L.plant.state().p - p0).norm());
  }
  r.end_speed = L.plant.state().v.norm();
  r.trips = L.core.stats().guard_trips;
  std::printf(
      "thrown at %.1f m/s with a (%.1f %.1f %.1f) m/s^2: guard tripped %.2f s later at %.2f m/s (%s); "
      "%.2f m from there to the stop, %.2f m from the throw; min z %.2f m\n",
      v.norm(), a.x(), a.y(), a.z(), r.t_trip, r.v_trip, L.core.guard_reason(), r.after_trip, r.max_dist, r.min_z);
  return r;
}

// A vehicle thrown off its plan at speed and tilted ~80 deg — a batch flight under CPU load: the
// guard tripped at v (1.0, 2.0, -0.9) m/s with a (7.0, 12.3, -7.4) m/s^2, the brake (4 m/s^2 peak,
// its acceleration ramped out first) let it fly on at 4.4 m/s into a side wall 2 m away. The brake
// after a divergence stops it within the constant-deceleration distance of brake.diverged_decel
// (the 7th-order stop averages about half its peak) from where the guard tripped, right side up.
TEST(TrackerGuard, ABrakeFromAFastTiltedStateStopsWithinTheBrakeDistance) {
  const SupervisorOptions so;
  // Accelerating along v (the batch flight's state), and being braked hard by the MPC already.
  for (const auto& [v, a] : {std::pair{Eigen::Vector3d(1.0, 2.0, -0.9), Eigen::Vector3d(7.0, 12.3, -7.4)},
                             std::pair{Eigen::Vector3d(1.0, 2.0, -0.9), Eigen::Vector3d(-3.0, 12.3, -7.4)}}) {
    const Throw r = throw_vehicle(v, a);
    ASSERT_GT(r.t_trip, 0);
    EXPECT_LT(r.t_trip, 0.5);
    EXPECT_EQ(r.trips, 1u);
    EXPECT_LT(r.end_speed, 0.1);
    EXPECT_LT(r.after_trip, r.v_trip * r.v_trip / so.diverged_decel_mps2 + 0.1);
    EXPECT_LT(r.max_dist, 2.5);
    EXPECT_GT(r.min_z, 1.0);
  }
}

// The restarted tracker of Faults.TrackerKilledAndRestarted: the vehicle still accelerating hard
// along the plan it had joined (its acceleration error at the 12 m/s^2 clamp) when the planner's
// off_plan replan came, which starts at a = 0. Short pieces exceed the jerk bound, long ones the
// tilt; the fallback was the longest, 4 s, which took the reference 6 m / 5.8 m/s past the plan
// (the vehicle, tracking it within 4 cm, flew into the ceiling at 7.8 m/s).
TEST(Join, ALargeAccelerationErrorDoesNotCarryTheReferenceAway) {
  JoinOptions o;
  traj::State a, b;
  a.p = {2.24, 0.97, 1.54};
  a.v = {2.0, -0.25, 0.6};
  b.p = {4.68, 0.36, 2.52};
  const traj::Trajectory plan({traj::min_snap_fixed_time(a, b, 1.3)});
  const Eigen::Vector3d ep(0.04, 0, 0), ev(0.86, 0, 0), ea(12, 0, 0);
  const traj::Piece e = join_error_piece(ep, ev, ea, plan, 0.0, o);
  double peak_p = 0, peak_v = 0;
  for (int i = 0; i <= 200; ++i) {
    const double t = e.duration * i / 200;
    peak_p = std::max(peak_p, e.position(t).norm());
    peak_v = std::max(peak_v, e.velocity(t).norm());
  }
  std::printf(
      "acceleration error 12 m/s^2: join over %.2f s starting at %.1f m/s^2, the reference up to %.2f m / "
      "%.2f m/s off the plan\n",
      e.duration, e.acceleration(0).norm(), peak_p, peak_v);
  EXPECT_LT(peak_p, 0.5);  // the 4 s piece: 5.96 m
  EXPECT_LT(peak_v, 1.5);  // 5.81 m/s
  EXPECT_LT((e.position(0) - ep).norm(), 1e-9);
  EXPECT_LT((e.velocity(0) - ev).norm(), 1e-9);
  // The acceleration error is carried in part (along it, no more), the bounds kept.
  EXPECT_LT(e.acceleration(0).cross(ea).norm(), 1e-6);
  EXPECT_LE(e.acceleration(0).dot(ea), ea.squaredNorm() + 1e-9);
  EXPECT_GE(e.acceleration(0).dot(ea), 0.0);
  EXPECT_LE(traj::poly::max_derivative_norm(e, 2), o.accel_mps2 * 1.001);
  EXPECT_LE(traj::poly::max_derivative_norm(e, 3), o.jerk_mps3 * 1.001);
  // A small acceleration error is carried whole (the join of the other tests).
  const traj::Piece small = join_error_piece(ep, ev, Eigen::Vector3d(1, 0, 0), plan, 0.0, o);
  EXPECT_LT((small.acceleration(0) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-9);

  auto node = ConfigNode::parse("accel_stray: 0\n", "join.yaml");
  ASSERT_TRUE(node.ok());
  const Status s = JoinOptions{}.load(*node);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("accel_stray"), std::string::npos) << s.message();
}

// The same in closed loop: the vehicle flies a plan that climbs 0.8 m over 3 m, accelerating at up
// to ~12 m/s^2; at some point on it a replan from the vehicle's position comes that starts at a = 0
// and (like a plan from a slightly old state) 0.86 m/s slower. Whenever it comes, the vehicle stays
// near the replan (before the fix, with the replan 0.3-0.5 s in: up to 6.2 m off it and up to
// z = 3.7 m, where both plans stay below 2.3 m).
TEST(TrackerJoin, AReplanAtZeroAccelerationWhileTheVehicleAcceleratesHardKeepsItNear) {
  traj::State s0, s1;
  s0.p = {0, 0, 1.5};
  s1.p = {3, 0, 2.3};
  const traj::Trajectory first({traj::min_snap_fixed_time(s0, s1, 1.4)});
  for (const double t_switch : {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8}) {
    CoreLoop L(TrackerOptions{}, 0.002);
    L.plant.state().p = s0.p;
    ASSERT_EQ(L.core.submit({1, 0, true, first}, 0), SubmitResult::kAccepted);
    traj::Trajectory second;
    double max_off = 0, max_z = 0;
    TimeNs now = 0;
    for (int i = 0; i < 400; ++i, now += ms(10)) {
      L.core.planner_heartbeat(now);
      if (second.empty() && ns_to_s(now) >= t_switch - 1e-9) {
        traj::State from;
        from.p = L.plant.state().p;
        from.v = L.plant.state().v - Eigen::Vector3d(0.86, 0, 0);
        second = traj::Trajectory({traj::min_snap_fixed_time(from, s1, 1.3)});
        ASSERT_EQ(L.core.submit({2, now, true, second}, now), SubmitResult::kAccepted);
      }
      L.cycle(now);
      if (!second.empty()) {
        const double t = std::clamp(ns_to_s(now) + 0.01 - t_switch, 0.0, second.duration());
        max_off = std::max(max_off, (L.plant.state().p - second.position(t)).norm());
        max_z = std::max(max_z, L.plant.state().p.z());
      }
    }
    std::printf("replan at %.1f s: joined over %.2f s, the vehicle up to %.2f m off the replan, z up to %.2f m\n",
                t_switch, L.core.stats().last_join_time_s, max_off, max_z);
    EXPECT_EQ(L.core.stats().joins, 1u) << t_switch;
    EXPECT_LT(max_off, 0.6) << t_switch;
    EXPECT_LT(max_z, 2.5) << t_switch;
    EXPECT_EQ(L.core.stats().guard_trips, 0u) << t_switch;
  }
}

}  // namespace
}  // namespace tn::control
