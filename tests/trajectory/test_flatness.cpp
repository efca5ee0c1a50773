#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "tn/core/vehicle.hpp"
#include "tn/trajectory/flatness.hpp"
#include "tn/trajectory/lqmt.hpp"

namespace tn::traj {
namespace {

Eigen::Vector3d vee(const Eigen::Matrix3d& W) {
  return Eigen::Vector3d(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1)) / 2.0;
}

void expect_rotation(const FlatAttitude& att) {
  EXPECT_NEAR((att.R.transpose() * att.R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(att.R.determinant(), 1.0, 1e-12);
  EXPECT_NEAR((att.q.toRotationMatrix() - att.R).norm(), 0.0, 1e-12);
  EXPECT_GE(att.q.w(), 0.0);
}

TEST(Flatness, HoverIsIdentityWithThrustG) {
  const FlatAttitude att = flat_to_attitude(FlatState{});
  EXPECT_NEAR((att.R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-15);
  EXPECT_NEAR(att.q.w(), 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(att.thrust, kGravity);
  EXPECT_EQ(att.body_rate, Eigen::Vector3d::Zero());
}

TEST(Flatness, HoverWithYawIsAPureYawRotation) {
  FlatState s;
  s.yaw = 1.2;
  s.yaw_rate = 0.7;
  const FlatAttitude att = flat_to_attitude(s);
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR((att.R - Rz).norm(), 0.0, 1e-14);
  EXPECT_NEAR((att.body_rate - Eigen::Vector3d(0, 0, 0.7)).norm(), 0.0, 1e-14);
}

TEST(Flatness, ThrustAxisAndMagnitude) {
  FlatState s;
  s.a = Eigen::Vector3d(3.0, -2.0, 1.5);
  s.yaw = -0.4;
  const FlatAttitude att = flat_to_attitude(s);
  expect_rotation(att);
  const Eigen::Vector3d f = s.a + Eigen::Vector3d(0, 0, kGravity);
  EXPECT_NEAR(att.thrust, f.norm(), 1e-12);
  EXPECT_NEAR((att.R.col(2) - f.normalized()).norm(), 0.0, 1e-14);
  EXPECT_NEAR((thrust_axis(s.a) - f.normalized()).norm(), 0.0, 1e-14);
  // x_b lies in the vertical plane of the heading: y_b ⟂ x_c.
  EXPECT_NEAR(att.R.col(1).dot(Eigen::Vector3d(std::cos(s.yaw), std::sin(s.yaw), 0)), 0.0, 1e-14);
  // Forward acceleration pitches the nose down in FLU: body x gets a negative world-z component.
  FlatState fwd;
  fwd.a = Eigen::Vector3d(4, 0, 0);
  EXPECT_LT(flat_to_attitude(fwd).R(2, 0), 0.0);
}

// A smooth test trajectory with large tilt (accelerations of several g) and an explicit yaw law.
Piece wild_piece() {
  State from, to;
  from.v = {1, -2, 0.5};
  from.a = {6, 3, -2};
  from.j = {-20, 15, 8};
  to.p = {4, 3, 1};
  to.v = {-3, 2, 1};
  to.a = {-8, 4, 12};
  to.j = {10, -30, 5};
  return min_snap_fixed_time(from, to, 2.0);
}
double yaw_law(double t) { return 0.3 + 0.8 * t + 0.4 * std::sin(2 * t); }
double yaw_law_rate(double t) { return 0.8 + 0.8 * std::cos(2 * t); }

FlatAttitude attitude_at(const Piece& p, double t) {
  FlatState s;
  s.v = p.velocity(t);
  s.a = p.acceleration(t);
  s.j = p.jerk(t);
  s.yaw = yaw_law(t);
  s.yaw_rate = yaw_law_rate(t);
  return flat_to_attitude(s);
}

TEST(Flatness, BodyRateMatchesFiniteDifferencesOfR) {
  const Piece p = wild_piece();
  const double h = 1e-5;
  double max_rate = 0.0, max_tilt = 0.0;
  for (int i = 1; i < 200; ++i) {
    const double t = p.duration * i / 200.0;
    const FlatAttitude att = attitude_at(p, t);
    expect_rotation(att);
    const Eigen::Matrix3d Rdot = (attitude_at(p, t + h).R - attitude_at(p, t - h).R) / (2 * h);
    const Eigen::Matrix3d W = att.R.transpose() * Rdot;  // ω̂ = Rᵀ Ṙ
    EXPECT_NEAR((W + W.transpose()).norm(), 0.0, 1e-5) << "t = " << t;
    EXPECT_NEAR((vee(W) - att.body_rate).norm(), 0.0, 2e-6 * (1 + att.body_rate.norm())) << "t = " << t;
    max_rate = std::max(max_rate, att.body_rate.norm());
    max_tilt = std::max(max_tilt, std::acos(att.R(2, 2)));
  }
  // The test would be weak on a gentle trajectory: make sure it exercised large rates and tilts.
  EXPECT_GT(max_rate, 3.0);
  EXPECT_GT(max_tilt, 0.5);
}

TEST(Flatness, MellingerYawTermIsOnlyApproximate) {
  // r = ψ̇·(e3·z_b) is Mellinger & Kumar's shortcut; the exact r differs when the body is tilted
  // along the heading while yawing. This guards against "simplifying" back to it.
  FlatState s;
  s.a = {6, 0, 0};   // pitched towards the heading
  s.j = {0, 10, 0};  // and rolling
  s.yaw = 0.0;
  s.yaw_rate = 1.0;
  const FlatAttitude att = flat_to_attitude(s);
  const double mellinger = s.yaw_rate * att.R(2, 2);
  const double h = 1e-6;
  FlatState sp = s, sm = s;
  sp.a += h * s.j;
  sp.yaw += h * s.yaw_rate;
  sm.a -= h * s.j;
  sm.yaw -= h * s.yaw_rate;
  const Eigen::Matrix3d W = att.R.transpose() * (flat_to_attitude(sp).R - flat_to_attitude(sm).R) / (2 * h);
  EXPECT_NEAR(W(1, 0), att.body_rate.z(), 1e-6);
  EXPECT_GT(std::abs(att.body_rate.z() - mellinger), 1e-3);
}

TEST(Flatness, SingularHeadingStaysFinite) {
  FlatState s;
  s.a = {5.0, 0.0, -kGravity};  // thrust horizontal, along the heading x_c = e1
  s.j = {1.0, 2.0, 3.0};
  s.yaw = 0.0;
  s.yaw_rate = 0.5;
  const FlatAttitude att = flat_to_attitude(s);
  expect_rotation(att);
  EXPECT_TRUE(att.body_rate.allFinite());
  EXPECT_NEAR((att.R.col(2) - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
  FlatState ff;  // free fall: no thrust direction
  ff.a = {0, 0, -kGravity};
  const FlatAttitude fa = flat_to_attitude(ff);
  expect_rotation(fa);
  EXPECT_EQ(fa.thrust, 0.0);
}

TEST(Flatness, MapForwardIsFlatToAttitude) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  FlatnessMap map;
  for (int it = 0; it < 50; ++it) {
    FlatState s;
    s.a = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 8.0;
    s.j = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 30.0;
    s.yaw = 3.0 * u(rng);
    s.yaw_rate = 2.0 * u(rng);
    const FlatAttitude ref = flat_to_attitude(s), &got = map.forward(s);
    EXPECT_EQ(got.R, ref.R);
    EXPECT_EQ(got.q.coeffs(), ref.q.coeffs());
    EXPECT_EQ(got.thrust, ref.thrust);
    EXPECT_EQ(got.body_rate, ref.body_rate);
  }
}

// L = g_T·thrust + g_z·z_b + g_ω·ω: FlatnessMap::backward against central differences, at random
// states, a tilted and yawed one, and both sides of the singular heading (thrust along x_c).
TEST(Flatness, MapBackwardMatchesFiniteDifferences) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto rnd = [&](double sc) -> Eigen::Vector3d { return Eigen::Vector3d(u(rng), u(rng), u(rng)) * sc; };
  std::vector<FlatState> states;
  for (int it = 0; it < 20; ++it) {
    FlatState s;
    s.a = rnd(6.0);
    s.j = rnd(20.0);
    s.yaw = 3.0 * u(rng);
    s.yaw_rate = u(rng);
    states.push_back(s);
  }
  FlatState tilted;  // ~35° tilt, heading 50° off the tilt direction
  tilted.a = {5.0, -3.5, 1.0};
  tilted.j = {-4.0, 7.0, 2.0};
  tilted.yaw = 0.9;
  tilted.yaw_rate = -0.6;
  states.push_back(tilted);
  FlatState singular;  // |z_b × x_c| ≈ 1e-7: the y_c chart
  singular.a = {5.0, 5e-7, -kGravity};
  singular.j = {1.0, 2.0, 3.0};
  singular.yaw_rate = 0.5;
  states.push_back(singular);
  for (const FlatState& s : states) {
    const Eigen::Vector3d gz = rnd(1.0), gw = rnd(1.0);
    const double gT = u(rng);
    auto L = [&](const FlatState& x) {
      const FlatAttitude at = flat_to_attitude(x);
      return gT * at.thrust + gz.dot(at.R.col(2)) + gw.dot(at.body_rate);
    };
    FlatnessMap map;
    map.forward(s);
    Eigen::Vector3d ga, gj;
    double gy, gyr;
    map.backward(gT, gz, gw, ga, gj, gy, gyr);
    // Near the singular heading only differences that stay within one chart are meaningful.
    const double h = &s == &states.back() ? 1e-9 : 1e-6, tol = &s == &states.back() ? 1e-4 : 1e-6;
    for (int k = 0; k < 3; ++k) {
      FlatState p = s, m = s;
      p.a[k] += h;
      m.a[k] -= h;
      EXPECT_NEAR(ga[k], (L(p) - L(m)) / (2 * h), tol * (1 + std::abs(ga[k]))) << "a" << k;
      p = s;
      m = s;
      p.j[k] += h;
      m.j[k] -= h;
      EXPECT_NEAR(gj[k], (L(p) - L(m)) / (2 * h), tol * (1 + std::abs(gj[k]))) << "j" << k;
    }
    FlatState p = s, m = s;
    p.yaw += h;
    m.yaw -= h;
    EXPECT_NEAR(gy, (L(p) - L(m)) / (2 * h), tol * (1 + std::abs(gy)));
    p = s;
    m = s;
    p.yaw_rate += h;
    m.yaw_rate -= h;
    EXPECT_NEAR(gyr, (L(p) - L(m)) / (2 * h), tol * (1 + std::abs(gyr)));
  }
}

TEST(Flatness, YawFromVelocity) {
  EXPECT_NEAR(yaw_from_velocity({1, 1, 0}, 0.0), std::numbers::pi / 4, 1e-15);
  EXPECT_NEAR(yaw_from_velocity({-2, 0, 3}, 0.0), std::numbers::pi, 1e-15);
  EXPECT_EQ(yaw_from_velocity({0.05, 0.05, 5}, 0.7), 0.7);  // vertical: hold
  EXPECT_EQ(yaw_from_velocity({0, 0, 0}, -1.0), -1.0);
  EXPECT_EQ(yaw_from_velocity({0.3, 0, 0}, -1.0, 0.5), -1.0);
}

TEST(Flatness, TangentYawAlongTrajectory) {
  // Rest to rest along +y, then a second piece rest to rest along −x.
  State a, b, c;
  b.p = {0, 5, 0};
  c.p = {-5, 5, 0};
  Trajectory traj({min_snap_fixed_time(a, b, 3.0), min_snap_fixed_time(b, c, 3.0)});
  const double pi = std::numbers::pi;
  // At the start (v = 0) it already faces where it is going; mid-flight it faces the tangent.
  EXPECT_NEAR(tangent_yaw(traj, 0.0, 1.0).yaw, pi / 2, 1e-9);
  EXPECT_EQ(tangent_yaw(traj, 0.0, 1.0).yaw_rate, 0.0);
  EXPECT_NEAR(tangent_yaw(traj, 1.5, 1.0).yaw, pi / 2, 1e-9);
  // At the stop between the pieces it holds the heading it arrived with.
  EXPECT_NEAR(tangent_yaw(traj, 3.0, 1.0).yaw, pi / 2, 1e-9);
  EXPECT_NEAR(std::abs(tangent_yaw(traj, 4.5, 1.0).yaw), pi, 1e-9);
  EXPECT_NEAR(std::abs(tangent_yaw(traj, 6.0, 1.0).yaw), pi, 1e-9);
  // A static trajectory keeps the fallback.
  Trajectory still({min_snap_fixed_time(a, a, 1.0)});
  EXPECT_EQ(tangent_yaw(still, 0.5, 0.25).yaw, 0.25);
}

TEST(Flatness, TangentYawRateMatchesFiniteDifferences) {
  State a, b;
  a.v = {2, 0, 0};
  b.p = {3, 4, 1};
  b.v = {0, 3, 0};
  Trajectory traj({min_snap_fixed_time(a, b, 2.0)});
  const double h = 1e-6;
  for (double t = 0.1; t < 1.95; t += 0.1) {
    const YawSample y = tangent_yaw(traj, t, 0.0);
    double d = tangent_yaw(traj, t + h, 0.0).yaw - tangent_yaw(traj, t - h, 0.0).yaw;
    d = std::remainder(d, 2 * std::numbers::pi);
    EXPECT_NEAR(y.yaw_rate, d / (2 * h), 1e-5) << t;
    const FlatState fs = flat_state(traj, t, 0.0);
    EXPECT_EQ(fs.yaw, y.yaw);
    EXPECT_EQ(fs.a, traj.acceleration(t));
  }
}

}  // namespace
}  // namespace tn::traj
