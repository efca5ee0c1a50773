#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "tn/optim/flatness.hpp"
#include "tn/trajectory/flatness.hpp"

namespace tn::optim {
namespace {

Eigen::Vector3d rnd(std::mt19937& rng, double s) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return Eigen::Vector3d(u(rng), u(rng), u(rng)) * s;
}

/// The trajectory library's attitude with yaw along the velocity tangent (exact ψ̇).
traj::FlatAttitude tangent_attitude(const Eigen::Vector3d& v, const Eigen::Vector3d& a, const Eigen::Vector3d& j) {
  traj::FlatState s;
  s.v = v;
  s.a = a;
  s.j = j;
  s.yaw = std::atan2(v.y(), v.x());
  s.yaw_rate = yaw_rate_from_velocity(v, a, 0.0);
  return traj::flat_to_attitude(s);
}

/// Central differences of f(v, a, j) in each of the nine inputs.
template <class F>
void central_differences(F f, const Eigen::Vector3d& v, const Eigen::Vector3d& a, const Eigen::Vector3d& j, double h,
                         Eigen::Vector3d& dv, Eigen::Vector3d& da, Eigen::Vector3d& dj) {
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(k) * h;
    dv[k] = (f(v + e, a, j) - f(v - e, a, j)) / (2 * h);
    da[k] = (f(v, a + e, j) - f(v, a - e, j)) / (2 * h);
    dj[k] = (f(v, a, j + e) - f(v, a, j - e)) / (2 * h);
  }
}

void expect_gradient(const RateNormSq& r, const Eigen::Vector3d& dv, const Eigen::Vector3d& da,
                     const Eigen::Vector3d& dj, double tol) {
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(r.grad_v[k], dv[k], tol * (1 + std::abs(dv[k]))) << "v" << k;
    EXPECT_NEAR(r.grad_a[k], da[k], tol * (1 + std::abs(da[k]))) << "a" << k;
    EXPECT_NEAR(r.grad_j[k], dj[k], tol * (1 + std::abs(dj[k]))) << "j" << k;
  }
}

TEST(Flatness, RateNormIsDifferentiable) {
  std::mt19937 rng(9);
  const double eps = 0.3;
  for (int it = 0; it < 30; ++it) {
    Eigen::Vector3d v = rnd(rng, 3.0), a = rnd(rng, 6.0), j = rnd(rng, 20.0);
    if (it == 0) v.setZero();  // hover: must stay finite
    if (it == 1) v = Eigen::Vector3d(0, 0, 1.0);
    const RateNormSq r = body_rate_sq(v, a, j, eps);
    ASSERT_TRUE(r.grad_v.allFinite() && r.grad_a.allFinite() && r.grad_j.allFinite());
    Eigen::Vector3d dv, da, dj;
    central_differences([&](const Eigen::Vector3d& vv, const Eigen::Vector3d& aa,
                            const Eigen::Vector3d& jj) { return body_rate_sq(vv, aa, jj, eps).value; },
                        v, a, j, 1e-6, dv, da, dj);
    expect_gradient(r, dv, da, dj, 1e-5);
    // Tilt rate only: ω_x² + ω_y² = ‖ż_b‖², with its own gradients (none in v).
    const RateNormSq t = body_rate_sq(v, a, j, eps, kGravity, true, false);
    EXPECT_NEAR(t.value, tangent_attitude(v, a, j).body_rate.head<2>().squaredNorm(), 1e-9 * (1 + t.value));
    central_differences(
        [&](const Eigen::Vector3d& vv, const Eigen::Vector3d& aa, const Eigen::Vector3d& jj) {
          return body_rate_sq(vv, aa, jj, eps, kGravity, false, false).value;
        },
        v, a, j, 1e-6, dv, da, dj);
    expect_gradient(t, dv, da, dj, 1e-5);
    EXPECT_EQ(t.grad_v, Eigen::Vector3d::Zero());
  }
}

TEST(Flatness, YawRateIsTheTangentRate) {
  // Far from hover the regularised rate approaches d/dt atan2(v_y, v_x).
  const Eigen::Vector3d v(5.0, 2.0, 0.3), a(-1.0, 3.0, 0.0);
  const double exact = (v.x() * a.y() - v.y() * a.x()) / (v.x() * v.x() + v.y() * v.y());
  EXPECT_NEAR(yaw_rate_from_velocity(v, a, 0.01), exact, 1e-5);
  EXPECT_DOUBLE_EQ(yaw_rate_from_velocity(Eigen::Vector3d::Zero(), a, 0.3), 0.0);
}

// The optimiser's attitude quantities are the trajectory library's (one convention, Mellinger's x_c
// chart): its thrust axis z_b = (a + g e3)/|a + g e3| (the SE(3) corridor's body axis) is R e3 of
// traj::flat_to_attitude, its ‖ω‖² is that map's with yaw along the velocity (ε → 0; with ε the ω_z
// damped by exactly |z_b × v_h|² / (|z_b × v_h|² + ε²)), and its gradient is the finite-difference
// gradient of ‖ω‖² of traj::flat_to_attitude. Cases: level, tilted and yawed, strongly tilted
// across the heading, climbing, and thrust nearly along the heading.
TEST(Flatness, OptimiserAgreesWithTrajectoryAttitude) {
  struct Case {
    Eigen::Vector3d v, a, j;
  };
  const std::vector<Case> cases = {
      {{1.0, 0.5, 0.0}, {0.0, 0.0, 0.5}, {3.0, -2.0, 1.0}},     // level, yaw 27°
      {{2.0, 2.5, 0.3}, {3.0, -2.0, 1.0}, {-5.0, 8.0, 2.0}},    // tilted ~20°, yaw 51°
      {{-1.5, 2.0, 0.0}, {6.0, 4.0, -3.0}, {10.0, -6.0, 4.0}},  // tilted ~45°, yaw 127°
      {{0.5, -3.0, 1.5}, {-4.0, 2.0, 6.0}, {7.0, 3.0, -9.0}},   // climbing, yaw −80°
      {{3.0, 0.2, 0.0}, {12.0, 1.0, -7.0}, {2.0, 5.0, 1.0}},    // thrust 75° off vertical, near x_c
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(testing::Message() << "v " << c.v.transpose() << " a " << c.a.transpose());
    const traj::FlatAttitude ref = tangent_attitude(c.v, c.a, c.j);
    const Eigen::Vector3d z = c.a + kGravity * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(z.norm(), ref.thrust, 1e-12);
    EXPECT_LT((z.normalized() - ref.R.col(2)).norm(), 1e-12);
    EXPECT_NEAR((ref.q * Eigen::Vector3d::UnitZ() - z.normalized()).norm(), 0.0, 1e-12);
    const double tiny = 1e-7;
    EXPECT_NEAR(body_rate_sq(c.v, c.a, c.j, tiny).value, ref.body_rate.squaredNorm(),
                1e-9 * (1 + ref.body_rate.squaredNorm()));
    EXPECT_NEAR(body_rate_sq(c.v, c.a, c.j, tiny, kGravity, false, false).value, ref.body_rate.head<2>().squaredNorm(),
                1e-9 * (1 + ref.body_rate.squaredNorm()));
    const double eps = 0.3, n2 = ref.R.col(2).cross(Eigen::Vector3d(c.v.x(), c.v.y(), 0)).squaredNorm();
    const double wz = ref.body_rate.z() * n2 / (n2 + eps * eps);
    EXPECT_NEAR(body_rate_sq(c.v, c.a, c.j, eps).value, ref.body_rate.head<2>().squaredNorm() + wz * wz,
                1e-9 * (1 + ref.body_rate.squaredNorm()));
    // Gradient: the optimiser's analytic one against differences of the trajectory library's map.
    const RateNormSq r = body_rate_sq(c.v, c.a, c.j, tiny);
    Eigen::Vector3d dv, da, dj;
    central_differences([](const Eigen::Vector3d& vv, const Eigen::Vector3d& aa,
                           const Eigen::Vector3d& jj) { return tangent_attitude(vv, aa, jj).body_rate.squaredNorm(); },
                        c.v, c.a, c.j, 1e-6, dv, da, dj);
    expect_gradient(r, dv, da, dj, 1e-5);
  }
}

}  // namespace
}  // namespace tn::optim
