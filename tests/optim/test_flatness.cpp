#include <gtest/gtest.h>

#include <random>

#include "tn/optim/flatness.hpp"

#if __has_include("tn/trajectory/flatness.hpp")
#include "tn/trajectory/flatness.hpp"
#define TN_HAVE_TRAJ_FLATNESS 1
#endif

namespace tn::optim {
namespace {

Eigen::Vector3d rnd(std::mt19937& rng, double s) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return Eigen::Vector3d(u(rng), u(rng), u(rng)) * s;
}

TEST(Flatness, ThrustAxisAndAttitude) {
  std::mt19937 rng(1);
  FlatnessMap fm;
  for (int it = 0; it < 50; ++it) {
    const Eigen::Vector3d a = rnd(rng, 8.0), j = rnd(rng, 20.0);
    const double yaw = rnd(rng, 3.0).x();
    FlatOutput o;
    fm.forward(a, j, yaw, 0.3, o);
    const Eigen::Vector3d z = a + kGravity * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(o.thrust, z.norm(), 1e-12);
    EXPECT_LT((o.q.toRotationMatrix().col(2) - z.normalized()).norm(), 1e-12);
    EXPECT_NEAR(o.q.norm(), 1.0, 1e-12);
  }
}

TEST(Flatness, BodyRatesMatchAttitudeDerivative) {
  // Along a smooth trajectory, ω̂ = Rᵀ Ṙ must equal the forward map's body rates.
  FlatnessMap fm;
  auto acc = [](double t) { return Eigen::Vector3d(3 * std::sin(1.3 * t), 2 * std::cos(0.7 * t), 1.5 * std::sin(t)); };
  auto jerk = [](double t) {
    return Eigen::Vector3d(3 * 1.3 * std::cos(1.3 * t), -2 * 0.7 * std::sin(0.7 * t), 1.5 * std::cos(t));
  };
  auto yaw = [](double t) { return 0.4 * t + 0.2 * std::sin(2 * t); };
  auto yaw_rate = [](double t) { return 0.4 + 0.4 * std::cos(2 * t); };
  for (double t : {0.1, 0.7, 1.9, 3.3}) {
    FlatOutput o, op, om;
    fm.forward(acc(t), jerk(t), yaw(t), yaw_rate(t), o);
    const double h = 1e-6;
    fm.forward(acc(t + h), jerk(t + h), yaw(t + h), yaw_rate(t + h), op);
    fm.forward(acc(t - h), jerk(t - h), yaw(t - h), yaw_rate(t - h), om);
    const Eigen::Matrix3d R = o.q.toRotationMatrix();
    const Eigen::Matrix3d Rd = (op.q.toRotationMatrix() - om.q.toRotationMatrix()) / (2 * h);
    const Eigen::Matrix3d W = R.transpose() * Rd;
    const Eigen::Vector3d w(W(2, 1), W(0, 2), W(1, 0));
    EXPECT_LT((w - o.omega).norm(), 1e-6) << "t = " << t << " fd " << w.transpose() << " map " << o.omega.transpose();
  }
}

TEST(Flatness, BackwardMatchesFiniteDifferences) {
  std::mt19937 rng(5);
  FlatnessMap fm;
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector3d a = rnd(rng, 6.0), j = rnd(rng, 20.0), gzb = rnd(rng, 1.0), gw = rnd(rng, 1.0);
    const double yaw = rnd(rng, 3.0).x(), yr = rnd(rng, 1.0).x(), gf = rnd(rng, 1.0).x();
    auto L = [&](const Eigen::Vector3d& aa, const Eigen::Vector3d& jj, double y, double ydot) {
      FlatnessMap m;
      FlatOutput o;
      m.forward(aa, jj, y, ydot, o);
      return gf * o.thrust + gzb.dot(o.z_b) + gw.dot(o.omega);
    };
    FlatOutput o;
    fm.forward(a, j, yaw, yr, o);
    Eigen::Vector3d ga, gj;
    double gy, gyr;
    fm.backward(gf, gzb, gw, ga, gj, gy, gyr);
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e[k] = h;
      EXPECT_NEAR(ga[k], (L(a + e, j, yaw, yr) - L(a - e, j, yaw, yr)) / (2 * h), 1e-6 * (1 + std::abs(ga[k])));
      EXPECT_NEAR(gj[k], (L(a, j + e, yaw, yr) - L(a, j - e, yaw, yr)) / (2 * h), 1e-6 * (1 + std::abs(gj[k])));
    }
    EXPECT_NEAR(gy, (L(a, j, yaw + h, yr) - L(a, j, yaw - h, yr)) / (2 * h), 1e-6);
    EXPECT_NEAR(gyr, (L(a, j, yaw, yr + h) - L(a, j, yaw, yr - h)) / (2 * h), 1e-6);
  }
}

TEST(Flatness, RateNormConsistentAndDifferentiable) {
  std::mt19937 rng(9);
  const double eps = 0.3;
  for (int it = 0; it < 30; ++it) {
    Eigen::Vector3d v = rnd(rng, 3.0), a = rnd(rng, 6.0), j = rnd(rng, 20.0);
    if (it == 0) v.setZero();  // hover: must stay finite
    if (it == 1) v = Eigen::Vector3d(0, 0, 1.0);
    FlatnessMap fm;
    FlatOutput o;
    fm.forward(a, j, yaw_from_velocity(v), yaw_rate_from_velocity(v, a, eps), o);
    const RateNormSq r = body_rate_sq(v, a, j, eps);
    EXPECT_NEAR(r.value, o.omega.squaredNorm(), 1e-9 * (1 + r.value));
    ASSERT_TRUE(r.grad_v.allFinite() && r.grad_a.allFinite() && r.grad_j.allFinite());
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e[k] = h;
      const double dv = (body_rate_sq(v + e, a, j, eps).value - body_rate_sq(v - e, a, j, eps).value) / (2 * h);
      const double da = (body_rate_sq(v, a + e, j, eps).value - body_rate_sq(v, a - e, j, eps).value) / (2 * h);
      const double dj = (body_rate_sq(v, a, j + e, eps).value - body_rate_sq(v, a, j - e, eps).value) / (2 * h);
      EXPECT_NEAR(r.grad_v[k], dv, 1e-5 * (1 + std::abs(dv)));
      EXPECT_NEAR(r.grad_a[k], da, 1e-5 * (1 + std::abs(da)));
      EXPECT_NEAR(r.grad_j[k], dj, 1e-5 * (1 + std::abs(dj)));
    }
    // Tilt rate only: ω₁² + ω₂² = ‖ż_b‖², with its own gradients.
    const RateNormSq t = body_rate_sq(v, a, j, eps, kGravity, true, false);
    EXPECT_NEAR(t.value, o.omega.head<2>().squaredNorm(), 1e-9 * (1 + t.value));
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e[k] = h;
      const double da = (body_rate_sq(v, a + e, j, eps, kGravity, false, false).value -
                         body_rate_sq(v, a - e, j, eps, kGravity, false, false).value) / (2 * h);
      const double dj = (body_rate_sq(v, a, j + e, eps, kGravity, false, false).value -
                         body_rate_sq(v, a, j - e, eps, kGravity, false, false).value) / (2 * h);
      EXPECT_NEAR(t.grad_a[k], da, 1e-5 * (1 + std::abs(da)));
      EXPECT_NEAR(t.grad_j[k], dj, 1e-5 * (1 + std::abs(dj)));
      EXPECT_EQ(t.grad_v[k], 0.0);
    }
  }
}

TEST(Flatness, YawRateIsTheTangentRate) {
  // Far from hover the regularised rate approaches d/dt atan2(v_y, v_x).
  const Eigen::Vector3d v(5.0, 2.0, 0.3), a(-1.0, 3.0, 0.0);
  const double exact = (v.x() * a.y() - v.y() * a.x()) / (v.x() * v.x() + v.y() * v.y());
  EXPECT_NEAR(yaw_rate_from_velocity(v, a, 0.01), exact, 1e-5);
  EXPECT_DOUBLE_EQ(yaw_rate_from_velocity(Eigen::Vector3d::Zero(), a, 0.3), 0.0);
}

#ifdef TN_HAVE_TRAJ_FLATNESS
// libs/trajectory's forward map (Mellinger's x_c construction) and ours (Hopf fibration) must agree on
// everything that does not depend on how yaw is parametrised: thrust, the thrust axis z_b = R e3, the
// tilt rate ‖ż_b‖ = √(ω_x² + ω_y²) (any FLU convention), and, at zero tilt, the whole attitude and ω.
// They legitimately differ in R's heading and in ω_z once the body is tilted (different charts of
// SO(3) over the same z_b): the optimiser only uses the convention-free ‖ż_b‖ and an ω_z bound.
TEST(Flatness, AgreesWithTrajectoryLibrary) {
  std::mt19937 rng(21);
  FlatnessMap fm;
  for (int it = 0; it < 200; ++it) {
    traj::FlatState s;
    s.v = rnd(rng, 4.0);
    s.a = rnd(rng, 8.0);
    s.j = rnd(rng, 30.0);
    s.yaw = rnd(rng, 3.0).x();
    s.yaw_rate = rnd(rng, 2.0).x();
    const traj::FlatAttitude ref = traj::flat_to_attitude(s);
    FlatOutput o;
    fm.forward(s.a, s.j, s.yaw, s.yaw_rate, o);
    EXPECT_NEAR(o.thrust, ref.thrust, 1e-9);
    EXPECT_LT((o.z_b - ref.R.col(2)).norm(), 1e-9);
    EXPECT_LT((o.q.toRotationMatrix().col(2) - ref.R.col(2)).norm(), 1e-9);
    EXPECT_NEAR(o.omega.head<2>().norm(), ref.body_rate.head<2>().norm(), 1e-9 * (1 + o.omega.norm()));
  }
  // Level attitude (a = 0 horizontal-free), any yaw: identical R and ω.
  for (int it = 0; it < 20; ++it) {
    traj::FlatState s;
    s.a = Eigen::Vector3d(0, 0, rnd(rng, 3.0).z());
    s.j = rnd(rng, 10.0);
    s.yaw = rnd(rng, 3.0).x();
    s.yaw_rate = rnd(rng, 2.0).x();
    const traj::FlatAttitude ref = traj::flat_to_attitude(s);
    FlatOutput o;
    fm.forward(s.a, s.j, s.yaw, s.yaw_rate, o);
    EXPECT_LT((o.q.toRotationMatrix() - ref.R).norm(), 1e-9);
    EXPECT_LT((o.omega - ref.body_rate).norm(), 1e-9 * (1 + o.omega.norm()));
  }
}
#endif

}  // namespace
}  // namespace tn::optim
