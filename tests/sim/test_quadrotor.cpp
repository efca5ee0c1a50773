// Quadrotor rigid-body model: free fall, hover, rate tracking, motor lag, RK4 against the analytic
// constant-thrust climb, input validation.
#include <gtest/gtest.h>

#include <cmath>

#include "tn/core/config.hpp"
#include "tn/sim/quadrotor.hpp"

namespace tn::sim {
namespace {

VehicleConfig vehicle_no_drag() {
  VehicleConfig v;
  v.drag_coeff_per_s = 0.0;
  return v;
}

TEST(Quadrotor, MotorsOffFreeFallsAtG) {
  Quadrotor quad(vehicle_no_drag());
  QuadState s;
  s.p = {0, 0, 100};
  ASSERT_TRUE(quad.set_state(s).ok());
  QuadCommand c;
  c.motors_on = false;
  ASSERT_TRUE(quad.set_command(c).ok());
  const double T = 1.0;
  quad.step(s_to_ns(T));
  // z = z0 − g t²/2, v = −g t.
  const double g_from_v = -quad.state().v.z() / T;
  const double g_from_z = 2.0 * (100.0 - quad.state().p.z()) / (T * T);
  EXPECT_NEAR(g_from_v, kGravity, 1e-3 * kGravity);
  EXPECT_NEAR(g_from_z, kGravity, 1e-3 * kGravity);
  EXPECT_NEAR(quad.state().thrust_mps2, 0.0, 1e-9);
  EXPECT_LT(quad.state().p.head<2>().norm(), 1e-12);
}

TEST(Quadrotor, ZeroThrustCommandFreeFallsWhenThrustMinIsZero) {
  VehicleConfig v = vehicle_no_drag();
  v.thrust_min_mps2 = 0.0;
  Quadrotor quad(v);
  ASSERT_TRUE(quad.set_command(QuadCommand{0.0, Eigen::Vector3d::Zero(), true}).ok());
  quad.step(s_to_ns(0.5));
  // Initial thrust 0 and a zero target: exactly ballistic.
  EXPECT_NEAR(-quad.state().v.z() / 0.5, kGravity, 1e-3 * kGravity);
  EXPECT_NEAR(quad.acceleration().z(), -kGravity, 1e-3 * kGravity);
}

TEST(Quadrotor, ThrustIsClampedToTheVehicleLimits) {
  VehicleConfig v;
  Quadrotor quad(v);
  ASSERT_TRUE(quad.set_command(QuadCommand{0.0, Eigen::Vector3d::Zero(), true}).ok());
  EXPECT_DOUBLE_EQ(quad.thrust_target(), v.thrust_min_mps2);
  ASSERT_TRUE(quad.set_command(QuadCommand{1000.0, Eigen::Vector3d::Zero(), true}).ok());
  EXPECT_DOUBLE_EQ(quad.thrust_target(), v.thrust_max_mps2);
  quad.step(s_to_ns(1.0));
  EXPECT_NEAR(quad.state().thrust_mps2, v.thrust_max_mps2, 1e-6);
}

TEST(Quadrotor, HoverThrustHoldsPosition) {
  Quadrotor quad;  // default vehicle, with drag (at rest drag is zero)
  QuadState s;
  s.p = {1, 2, 3};
  s.thrust_mps2 = kGravity;
  ASSERT_TRUE(quad.set_state(s).ok());
  ASSERT_TRUE(quad.set_command(QuadCommand{kGravity, Eigen::Vector3d::Zero(), true}).ok());
  quad.step(s_to_ns(10.0));
  EXPECT_LT((quad.state().p - s.p).norm(), 1e-9);
  EXPECT_LT(quad.state().v.norm(), 1e-9);
  EXPECT_LT(quad.state().q.angularDistance(Eigen::Quaterniond::Identity()), 1e-12);
}

TEST(Quadrotor, BodyRateCommandIsTrackedAsFirstOrderWithTimeConstantOneOverK) {
  QuadrotorOptions o;
  Quadrotor quad(VehicleConfig{}, o);
  QuadState s;
  s.thrust_mps2 = kGravity;
  ASSERT_TRUE(quad.set_state(s).ok());
  const Eigen::Vector3d wc(1.0, -0.5, 0.3);  // small: no torque saturation
  ASSERT_TRUE(quad.set_command(QuadCommand{kGravity, wc, true}).ok());
  const double tau = 1.0 / o.rate_gain_per_s;
  quad.step(s_to_ns(tau));
  // Not exactly first order once the rates couple (gyroscopic terms are fed forward, so it is).
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(quad.state().w[k], wc[k] * (1 - std::exp(-1.0)), 1e-3 * std::abs(wc[k]));
  quad.step(s_to_ns(0.5));
  EXPECT_LT((quad.state().w - wc).norm(), 1e-4);
  // The attitude integrates the rates: q stays unit.
  EXPECT_NEAR(quad.state().q.norm(), 1.0, 1e-12);
}

TEST(Quadrotor, YawRateSaturatesAtTorqueLimit) {
  QuadrotorOptions o;
  VehicleConfig v;
  Quadrotor quad(v, o);
  ASSERT_TRUE(quad.set_command(QuadCommand{kGravity, Eigen::Vector3d(0, 0, 8.0), true}).ok());
  // J·K·8 = 0.02·20·8 = 3.2 N·m > 0.4 N·m: the loop ramps at τ_max/J = 20 rad/s².
  EXPECT_NEAR(quad.angular_acceleration().z(), o.torque_max_nm.z() / v.inertia_kgm2.z(), 1e-9);
  quad.step(s_to_ns(0.1));
  EXPECT_NEAR(quad.state().w.z(), 0.1 * o.torque_max_nm.z() / v.inertia_kgm2.z(), 1e-6);
}

TEST(Quadrotor, RateCommandIsClampedToTheBodyRateLimit) {
  VehicleConfig v;
  QuadrotorOptions o;
  o.rate_loop = QuadrotorOptions::RateLoop::kFirstOrder;
  Quadrotor quad(v, o);
  ASSERT_TRUE(quad.set_command(QuadCommand{kGravity, Eigen::Vector3d(50, -50, 0), true}).ok());
  EXPECT_DOUBLE_EQ(quad.rate_target().x(), v.body_rate_max_radps);
  EXPECT_DOUBLE_EQ(quad.rate_target().y(), -v.body_rate_max_radps);
  quad.step(s_to_ns(1.0));
  EXPECT_NEAR(quad.state().w.x(), v.body_rate_max_radps, 1e-6);
}

TEST(Quadrotor, FirstOrderRateLoopHasItsTimeConstant) {
  QuadrotorOptions o;
  o.rate_loop = QuadrotorOptions::RateLoop::kFirstOrder;
  o.rate_time_constant_s = 0.04;
  Quadrotor quad(VehicleConfig{}, o);
  ASSERT_TRUE(quad.set_command(QuadCommand{kGravity, Eigen::Vector3d(2, 0, 0), true}).ok());
  quad.step(s_to_ns(0.04));
  EXPECT_NEAR(quad.state().w.x(), 2 * (1 - std::exp(-1.0)), 1e-6);
}

TEST(Quadrotor, MotorLagHasTheConfiguredTimeConstant) {
  VehicleConfig v;
  v.motor_time_constant_s = 0.05;
  Quadrotor quad(v);
  QuadState s;
  s.thrust_mps2 = kGravity;
  ASSERT_TRUE(quad.set_state(s).ok());
  const double T1 = 2 * kGravity;
  ASSERT_TRUE(quad.set_command(QuadCommand{T1, Eigen::Vector3d::Zero(), true}).ok());
  quad.step(s_to_ns(0.05));
  EXPECT_NEAR(quad.state().thrust_mps2, T1 + (kGravity - T1) * std::exp(-1.0), 1e-8);
  quad.step(s_to_ns(0.10));
  EXPECT_NEAR(quad.state().thrust_mps2, T1 + (kGravity - T1) * std::exp(-3.0), 1e-8);
}

TEST(Quadrotor, ZeroMotorTimeConstantAppliesThrustAtOnce) {
  VehicleConfig v = vehicle_no_drag();
  v.motor_time_constant_s = 0.0;
  Quadrotor quad(v);
  ASSERT_TRUE(quad.set_command(QuadCommand{2 * kGravity, Eigen::Vector3d::Zero(), true}).ok());
  quad.step(s_to_ns(1.0));
  EXPECT_NEAR(quad.state().v.z(), kGravity, 1e-9);
  EXPECT_NEAR(quad.state().p.z(), 0.5 * kGravity, 1e-9);
}

// v' = T(t) − g − k v, T(t) = Tc + (T0 − Tc)·e^{−a t}, a = 1/τ_m:
// v = A + B e^{−a t} + C e^{−k t} with A = (Tc − g)/k, B = (T0 − Tc)/(k − a), C = v0 − A − B.
TEST(Quadrotor, Rk4MatchesAnalyticClimbWithLagAndDrag) {
  VehicleConfig v;
  v.drag_coeff_per_s = 0.3;
  v.motor_time_constant_s = 0.03;
  Quadrotor quad(v);
  QuadState s;
  s.p = {0, 0, 1};
  s.v = {0, 0, 0.5};
  s.thrust_mps2 = kGravity;
  ASSERT_TRUE(quad.set_state(s).ok());
  const double Tc = 1.6 * kGravity;
  ASSERT_TRUE(quad.set_command(QuadCommand{Tc, Eigen::Vector3d::Zero(), true}).ok());
  const double k = v.drag_coeff_per_s, a = 1.0 / v.motor_time_constant_s;
  const double A = (Tc - kGravity) / k, B = (kGravity - Tc) / (k - a), C = 0.5 - A - B;
  double t = 0;
  for (int i = 0; i < 20; ++i) {
    quad.step(s_to_ns(0.1));
    t += 0.1;
    const double vz = A + B * std::exp(-a * t) + C * std::exp(-k * t);
    const double z = 1 + A * t + B * (1 - std::exp(-a * t)) / a + C * (1 - std::exp(-k * t)) / k;
    ASSERT_NEAR(quad.state().v.z(), vz, 1e-8) << "t = " << t;
    ASSERT_NEAR(quad.state().p.z(), z, 1e-8) << "t = " << t;
  }
}

TEST(Quadrotor, StepSplitsIntoFixedStepsAndARemainder) {
  Quadrotor a, b;
  ASSERT_TRUE(a.set_command(QuadCommand{12.0, Eigen::Vector3d(0.3, 0.2, 0.1), true}).ok());
  ASSERT_TRUE(b.set_command(QuadCommand{12.0, Eigen::Vector3d(0.3, 0.2, 0.1), true}).ok());
  a.step(2'500'000);  // 2.5 ms = 1 + 1 + 0.5 ms
  b.step(1'000'000);
  b.step(1'000'000);
  b.step(500'000);
  EXPECT_EQ(a.state().p, b.state().p);
  EXPECT_EQ(a.state().q.coeffs(), b.state().q.coeffs());
}

TEST(Quadrotor, TiltedThrustAcceleratesSideways) {
  Quadrotor quad(vehicle_no_drag());
  QuadState s;
  s.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));  // roll right-up: thrust to −y
  s.thrust_mps2 = kGravity / std::cos(0.3);
  ASSERT_TRUE(quad.set_state(s).ok());
  ASSERT_TRUE(quad.set_command(QuadCommand{s.thrust_mps2, Eigen::Vector3d::Zero(), true}).ok());
  const Eigen::Vector3d acc = quad.acceleration();
  EXPECT_NEAR(acc.z(), 0.0, 1e-12);
  EXPECT_NEAR(acc.y(), -kGravity * std::tan(0.3), 1e-12);
}

TEST(Quadrotor, RejectsNonFiniteInputs) {
  Quadrotor quad;
  EXPECT_FALSE(quad.set_command(QuadCommand{NAN, Eigen::Vector3d::Zero(), true}).ok());
  QuadState s;
  s.p.x() = INFINITY;
  EXPECT_FALSE(quad.set_state(s).ok());
  s.p.x() = 0;
  s.q = Eigen::Quaterniond(0, 0, 0, 0);
  EXPECT_FALSE(quad.set_state(s).ok());
  EXPECT_TRUE(quad.state().p.allFinite());
}

TEST(Quadrotor, OptionsLoadAndValidate) {
  auto node = ConfigNode::parse("physics_rate: 2000\nrate_loop: first_order\nrate_time_constant: 0.02\n", "q.yaml");
  ASSERT_TRUE(node.ok());
  QuadrotorOptions o;
  ASSERT_TRUE(o.load(*node).ok());
  EXPECT_EQ(o.step_ns(), 500'000);
  EXPECT_EQ(o.rate_loop, QuadrotorOptions::RateLoop::kFirstOrder);
  auto bad = ConfigNode::parse("physics_rate: 100\n", "q.yaml");
  ASSERT_TRUE(bad.ok());
  QuadrotorOptions o2;
  const Status st = o2.load(*bad);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("physics_rate"), std::string::npos) << st.message();
  QuadrotorOptions slow;
  slow.physics_rate_hz = 100;
  EXPECT_FALSE(Quadrotor::create(VehicleConfig{}, slow).ok());
  EXPECT_TRUE(Quadrotor::create(VehicleConfig{}, QuadrotorOptions{}).ok());
}

}  // namespace
}  // namespace tn::sim
