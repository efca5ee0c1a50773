#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <vector>

#include "../common/options_yaml.hpp"
#include "quad_model.hpp"
#include "tn/control/mpc.hpp"
#include "tn/trajectory/flatness.hpp"
#include "tn/trajectory/lqmt.hpp"

namespace tn::control {
namespace {

using traj::Piece;
using traj::State;
using traj::Trajectory;

Trajectory hover_at(const Eigen::Vector3d& p, double T) {
  Piece piece;
  piece.duration = T;
  piece.coeffs.col(0) = p;
  return Trajectory({piece});
}

State rest(const Eigen::Vector3d& p) {
  State s;
  s.p = p;
  return s;
}

// Aggressive: rest → a "tilted gap" at (2.5, 0, 1.5) crossed at 4 m/s with 12 m/s² lateral
// acceleration (thrust tilted atan(12/9.81) ≈ 51° in roll) → rest.
Trajectory gap_trajectory(double* t_gap) {
  State gap;
  gap.p = {2.5, 0.0, 1.5};
  gap.v = {4.0, 0.0, 0.0};
  gap.a = {0.0, 12.0, 0.0};
  const double T1 = 1.3, T2 = 1.3;
  *t_gap = T1;
  return Trajectory({traj::min_snap_fixed_time(rest({0, 0, 1.5}), gap, T1),
                     traj::min_snap_fixed_time(gap, rest({5.0, 0.6, 1.5}), T2)});
}

struct RunStats {
  double rms_all = 0, rms_phase = 0, max_err = 0, final_err = 0;
  double max_tilt_deg = 0;
  bool within_bounds = true;
  int qp_failures = 0;
  int max_qp_iterations = 0;
};

// Closed loop at 100 Hz: plant (RK4, 1 ms, thrust lag, drag) ← MPC. Errors sampled at every cycle
// over [0, T_traj + tail]; the "phase" statistic covers |t − t_phase| ≤ half_width.
RunStats run(const Trajectory& tr, const VehicleConfig& veh, const MpcOptions& mo, const Eigen::Vector3d& p0_offset,
             double tail_s, double t_phase = -1, double half_width = 0.3, double skip_s = 0.0,
             const VehicleConfig* plant_vehicle = nullptr, double thrust_gain = 1.0) {
  auto mpc = Mpc::create(veh, mo);
  EXPECT_TRUE(mpc.ok()) << mpc.status().to_string();
  const VehicleConfig& pv = plant_vehicle ? *plant_vehicle : veh;
  testing::Plant plant(pv.motor_time_constant_s, pv.drag_coeff_per_s, thrust_gain);
  plant.state().p = tr.position(0) + p0_offset;
  const TimeNs t_start = 1'000'000'000;
  mpc->set_reference(tr, t_start, 0.0);
  {  // start on the reference attitude and thrust (as after a take-off)
    const ReferencePoint r0 = mpc->reference_at(t_start);
    plant.state().q = Eigen::Quaterniond(r0.R);
    plant.state().thrust = r0.thrust;
    plant.state().v = r0.v;
  }
  RunStats st;
  double sum = 0, sum_phase = 0;
  int n = 0, n_phase = 0;
  const double period = 0.01;
  const int steps = static_cast<int>((tr.duration() + tail_s) / period);
  for (int i = 0; i < steps; ++i) {
    const TimeNs now = t_start + s_to_ns(i * period);
    VehicleState vs;
    vs.p = plant.state().p;
    vs.v = plant.state().v;
    vs.q = plant.state().q;
    const MpcCommand cmd = mpc->compute(vs, now);
    EXPECT_TRUE(cmd.valid);
    if (cmd.qp.status != QpStatus::kSolved) ++st.qp_failures;
    st.max_qp_iterations = std::max(st.max_qp_iterations, cmd.qp.iterations);
    if (cmd.thrust_mps2 < veh.thrust_min_mps2 || cmd.thrust_mps2 > veh.thrust_max_mps2 ||
        cmd.body_rate_radps.lpNorm<Eigen::Infinity>() > veh.body_rate_max_radps || !std::isfinite(cmd.thrust_mps2))
      st.within_bounds = false;
    const double t = i * period;
    const double e = (plant.state().p - tr.position(std::min(t, tr.duration()))).norm();
    if (t >= skip_s) {
      sum += e * e;
      ++n;
      st.max_err = std::max(st.max_err, e);
    }
    if (t_phase >= 0 && std::abs(t - t_phase) <= half_width) {
      sum_phase += e * e;
      ++n_phase;
    }
    const double tilt = std::acos(std::clamp(plant.state().q.toRotationMatrix()(2, 2), -1.0, 1.0)) * 180 / M_PI;
    st.max_tilt_deg = std::max(st.max_tilt_deg, tilt);
    st.final_err = e;
    if (std::getenv("TN_TRACE") && i % 10 == 0)
      std::printf("t %.2f err %.3f thrust %.2f w %.2f %.2f %.2f tilt %.1f qp %s/%d\n", t, e, cmd.thrust_mps2,
                  cmd.body_rate_radps.x(), cmd.body_rate_radps.y(), cmd.body_rate_radps.z(), tilt,
                  to_string(cmd.qp.status), cmd.qp.iterations);
    plant.step(cmd.thrust_mps2, cmd.body_rate_radps, period);
  }
  st.rms_all = std::sqrt(sum / std::max(n, 1));
  st.rms_phase = n_phase ? std::sqrt(sum_phase / n_phase) : 0.0;
  return st;
}

const VehicleConfig kVehicle{};  // τ = 30 ms, drag 0.1/s, thrust [0.5g, 3g], |ω| ≤ 8 rad/s

TEST(MpcClosedLoop, Hover) {
  const RunStats st = run(hover_at({1, 2, 1.5}, 3.0), kVehicle, {}, Eigen::Vector3d::Zero(), 0.5);
  EXPECT_LT(st.rms_all, 1e-3);
  EXPECT_TRUE(st.within_bounds);
  EXPECT_EQ(st.qp_failures, 0);
}

TEST(MpcClosedLoop, RestToRest5mIn2p5s) {
  const Trajectory tr({traj::min_snap_fixed_time(rest({0, 0, 1.5}), rest({5, 0, 1.5}), 2.5)});
  const RunStats st = run(tr, kVehicle, {}, Eigen::Vector3d::Zero(), 0.5);
  RecordProperty("rms_mm", static_cast<int>(st.rms_all * 1000));
  EXPECT_LT(st.rms_all, 0.05);
  EXPECT_LT(st.max_err, 0.08);
  EXPECT_LT(st.final_err, 0.02);
  EXPECT_TRUE(st.within_bounds);
  EXPECT_EQ(st.qp_failures, 0);
  std::printf("rest-to-rest: rms %.4f m, max %.4f m, final %.4f m, max qp it %d\n", st.rms_all, st.max_err,
              st.final_err, st.max_qp_iterations);
}

TEST(MpcClosedLoop, AggressiveTiltedGap) {
  double t_gap = 0;
  const Trajectory tr = gap_trajectory(&t_gap);
  // The reference itself: ≥ 45° roll at the gap, within the actuator limits with a margin.
  double max_tilt = 0, max_rate = 0, max_thrust = 0;
  for (double t = 0; t <= tr.duration(); t += 0.005) {
    traj::FlatState fs = traj::flat_state(tr, t, 0.0);
    const traj::FlatAttitude att = traj::flat_to_attitude(fs);
    max_tilt = std::max(max_tilt, std::acos(att.R(2, 2)) * 180 / M_PI);
    max_rate = std::max(max_rate, att.body_rate.lpNorm<Eigen::Infinity>());
    max_thrust = std::max(max_thrust, att.thrust);
  }
  ASSERT_GE(max_tilt, 45.0);
  ASSERT_LE(max_tilt, 60.0);
  ASSERT_LT(max_rate, 0.9 * kVehicle.body_rate_max_radps);
  ASSERT_LT(max_thrust, kVehicle.thrust_max_mps2);
  const RunStats st = run(tr, kVehicle, {}, Eigen::Vector3d::Zero(), 0.5, t_gap, 0.3);
  std::printf("gap: ref tilt %.1f deg rate %.2f rad/s; rms %.4f m, phase rms %.4f m, max %.4f m, tilt %.1f deg\n",
              max_tilt, max_rate, st.rms_all, st.rms_phase, st.max_err, st.max_tilt_deg);
  EXPECT_LT(st.rms_all, 0.05);
  EXPECT_LT(st.rms_phase, 0.05);
  EXPECT_GE(st.max_tilt_deg, 45.0);
  EXPECT_TRUE(st.within_bounds);
  EXPECT_EQ(st.qp_failures, 0);
}

TEST(MpcClosedLoop, InitialErrorOfHalfAMetreConverges) {
  const Eigen::Vector3d off = Eigen::Vector3d(0.3, -0.3, 0.2575).normalized() * 0.5;
  const RunStats st = run(hover_at({0, 0, 1.5}, 3.0), kVehicle, {}, off, 0.0);
  EXPECT_LT(st.final_err, 0.01);
  EXPECT_LT(st.max_err, 0.55);  // no overshoot beyond the initial error
  EXPECT_TRUE(st.within_bounds);
  EXPECT_EQ(st.qp_failures, 0);
}

TEST(MpcClosedLoop, LargeErrorConvergesWithoutFlipping) {
  // 3.6 m off: the capped error keeps the linear model's demands sane (uncapped it flips to 145°).
  const RunStats st = run(hover_at({0, 0, 3.0}, 5.0), kVehicle, {}, Eigen::Vector3d(3.0, 0, -2.0), 0.0);
  EXPECT_TRUE(st.within_bounds);
  EXPECT_LT(st.max_tilt_deg, 60.0);
  EXPECT_LT(st.final_err, 0.01);
}

TEST(MpcClosedLoop, ModelMismatchStillTracks) {
  // Plant: 45 ms lag instead of 30, drag 0.25 instead of 0.1, 5% less thrust than commanded. No
  // integral action in the MPC, so a small steady offset remains; still within 5 cm here (≈ 2 cm measured).
  VehicleConfig plant = kVehicle;
  plant.motor_time_constant_s = 0.045;
  plant.drag_coeff_per_s = 0.25;
  double t_gap = 0;
  const Trajectory tr = gap_trajectory(&t_gap);
  const RunStats st = run(tr, kVehicle, {}, Eigen::Vector3d::Zero(), 0.5, t_gap, 0.3, 0.0, &plant, 0.95);
  std::printf("mismatch gap: rms %.4f m, phase rms %.4f m, max %.4f m\n", st.rms_all, st.rms_phase, st.max_err);
  EXPECT_LT(st.rms_all, 0.05);
  EXPECT_LT(st.rms_phase, 0.05);
  EXPECT_TRUE(st.within_bounds);
  const Trajectory r2r({traj::min_snap_fixed_time(rest({0, 0, 1.5}), rest({5, 0, 1.5}), 2.5)});
  const RunStats s2 = run(r2r, kVehicle, {}, Eigen::Vector3d::Zero(), 0.5, -1, 0.3, 0.0, &plant, 0.95);
  std::printf("mismatch rest-to-rest: rms %.4f m, max %.4f m, final %.4f m\n", s2.rms_all, s2.max_err, s2.final_err);
  EXPECT_LT(s2.rms_all, 0.05);
}

TEST(Mpc, WithoutReferenceCommandsHoverThrust) {
  auto mpc = Mpc::create(kVehicle);
  ASSERT_TRUE(mpc.ok());
  const MpcCommand c = mpc->compute(VehicleState{}, 0);
  EXPECT_FALSE(c.valid);
  EXPECT_DOUBLE_EQ(c.thrust_mps2, kGravity);
  EXPECT_EQ(c.body_rate_radps, Eigen::Vector3d::Zero());
}

TEST(Mpc, ReferenceIsTheFlatnessFeedForward) {
  MpcOptions mo;
  mo.model_drag = false;
  mo.model_thrust_lag = false;
  auto mpc = Mpc::create(kVehicle, mo);
  ASSERT_TRUE(mpc.ok());
  const Trajectory tr({traj::min_snap_fixed_time(rest({0, 0, 1}), rest({3, 1, 2}), 2.0)});
  mpc->set_reference(tr, 0, 0.0);
  const ReferencePoint r = mpc->reference_at(s_to_ns(0.7));
  traj::FlatState fs;
  fs.v = tr.velocity(0.7);
  fs.a = tr.acceleration(0.7);
  fs.j = tr.jerk(0.7);
  fs.yaw = std::atan2(fs.v.y(), fs.v.x());
  fs.yaw_rate = (fs.v.x() * fs.a.y() - fs.v.y() * fs.a.x()) / fs.v.head<2>().squaredNorm();
  const traj::FlatAttitude att = traj::flat_to_attitude(fs);
  EXPECT_LT((r.R - att.R).norm(), 1e-12);
  EXPECT_NEAR(r.thrust, att.thrust, 1e-12);
  EXPECT_LT((r.body_rate - att.body_rate).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(r.thrust_cmd, r.thrust);  // no lag modelled → no lead
  // After the end: at rest at the end point.
  const ReferencePoint e = mpc->reference_at(s_to_ns(5.0));
  EXPECT_LT((e.p - Eigen::Vector3d(3, 1, 2)).norm(), 1e-12);
  EXPECT_EQ(e.v, Eigen::Vector3d::Zero());
  EXPECT_NEAR(e.thrust, kGravity, 1e-12);
}

TEST(Mpc, TimeGoingBackwardsOrJumpingIsHarmless) {
  auto mpc = Mpc::create(kVehicle);
  ASSERT_TRUE(mpc.ok());
  const Trajectory tr({traj::min_snap_fixed_time(rest({0, 0, 1}), rest({3, 1, 2}), 2.0)});
  mpc->set_reference(tr, 0, 0.0);
  VehicleState s;
  s.p = {0, 0, 1};
  for (const TimeNs t : {TimeNs{500'000'000}, TimeNs{100'000'000}, TimeNs{-400'000'000}, TimeNs{90'000'000'000}}) {
    const MpcCommand c = mpc->compute(s, t);
    EXPECT_TRUE(c.valid);
    EXPECT_TRUE(std::isfinite(c.thrust_mps2));
    EXPECT_TRUE(c.body_rate_radps.allFinite());
    EXPECT_EQ(c.qp.status, QpStatus::kSolved);
  }
}

TEST(Mpc, So3LogExpRoundTrip) {
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(0.1, -0.2, 0.3), Eigen::Vector3d(1e-10, 0, 0),
                                   Eigen::Vector3d(0, 3.1, 0), Eigen::Vector3d(2.0, 1.0, -1.5)}) {
    EXPECT_LT((so3_log(so3_exp(w)) - w).norm(), 1e-9) << w.transpose();
  }
}

TEST(MpcOptions, LoadAndValidate) {
  const auto o = tn::test::load_yaml<MpcOptions>(
      "horizon: 25\ndt: 0.015\nweights:\n  position: [100, 100, 200]\n  thrust: 0.2\n"
      "yaw:\n  mode: constant\nqp:\n  max_iterations: 30\n",
      "mpc.yaml");
  EXPECT_EQ(o.horizon, 25);
  EXPECT_DOUBLE_EQ(o.dt_s, 0.015);
  EXPECT_DOUBLE_EQ(o.w_position.z(), 200.0);
  EXPECT_DOUBLE_EQ(o.w_thrust, 0.2);
  EXPECT_EQ(o.yaw_mode, YawMode::kConstant);
  EXPECT_EQ(o.qp_max_iterations, 30);

  const Status s = tn::test::load_yaml_status<MpcOptions>("dt: 0.5\n", "mpc.yaml");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("dt"), std::string::npos) << s.message();
  const Status unknown = tn::test::load_yaml_status<MpcOptions>("horizon: 20\nhorizn: 3\n", "mpc.yaml");
  EXPECT_NE(unknown.message().find("horizn"), std::string::npos) << unknown.message();
  EXPECT_FALSE(tn::test::load_yaml_status<MpcOptions>("yaw:\n  mode: spin\n", "mpc.yaml").ok());

  MpcOptions neg;
  neg.w_body_rate.y() = 0.0;
  const auto m = Mpc::create(kVehicle, neg);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("body_rate"), std::string::npos);
}

}  // namespace
}  // namespace tn::control
