#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/poly.hpp"

namespace tn::traj {
namespace {

std::vector<double> from_roots(const std::vector<double>& roots, double lead) {
  std::vector<double> c = {lead};
  for (double r : roots) {  // multiply by (t − r)
    std::vector<double> n(c.size() + 1, 0.0);
    for (std::size_t k = 0; k < c.size(); ++k) {
      n[k + 1] += c[k];
      n[k] -= r * c[k];
    }
    c = n;
  }
  return c;
}

TEST(Poly, EvalHorner) {
  const std::vector<double> c = {1, -2, 3};
  EXPECT_DOUBLE_EQ(poly::eval(c, 2.0), 1 - 4 + 12);
  EXPECT_EQ(poly::eval(std::vector<double>{}, 2.0), 0.0);
}

TEST(Poly, RealRootsInInterval) {
  std::vector<double> c = from_roots({0.1, 0.5, 0.9, 1.7, -0.3}, 3.0);
  // times (t² + 1): two complex roots that must not be reported
  std::vector<double> q(c.size() + 2, 0.0);
  for (std::size_t k = 0; k < c.size(); ++k) {
    q[k] += c[k];
    q[k + 2] += c[k];
  }
  std::vector<double> out;
  ASSERT_TRUE(poly::real_roots(q, 0.0, 1.0, out));
  ASSERT_EQ(out.size(), 3u);
  EXPECT_NEAR(out[0], 0.1, 1e-12);
  EXPECT_NEAR(out[1], 0.5, 1e-12);
  EXPECT_NEAR(out[2], 0.9, 1e-12);
  ASSERT_TRUE(poly::real_roots(q, 0.4, 2.0, out));
  ASSERT_EQ(out.size(), 3u);
  EXPECT_NEAR(out[2], 1.7, 1e-12);
  // Degree too high is refused, constants have no roots.
  EXPECT_FALSE(poly::real_roots(std::vector<double>(poly::kMaxDegree + 2, 1.0), 0, 1, out));
  EXPECT_TRUE(poly::real_roots(std::vector<double>{2.0, 0.0}, 0, 1, out));
  EXPECT_TRUE(out.empty());
}

TEST(Poly, RandomRootsDegree11) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 5.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> roots;
    for (int i = 0; i < 11; ++i) roots.push_back(u(rng));
    std::sort(roots.begin(), roots.end());
    bool separated = true;
    for (int i = 1; i < 11; ++i) separated = separated && roots[i] - roots[i - 1] > 0.05;
    if (!separated) continue;
    std::vector<double> out;
    const std::vector<double> c = from_roots(roots, -0.5);
    ASSERT_TRUE(poly::real_roots(c, 0.0, 5.0, out));
    ASSERT_EQ(out.size(), roots.size()) << trial;
    for (std::size_t i = 0; i < roots.size(); ++i) {
      // Clustered roots of a monomial-basis polynomial are ill-conditioned (Wilkinson): the rounded
      // coefficients move them by ~1e-5. What the solver owes is a tiny backward error.
      EXPECT_NEAR(out[i], roots[i], 1e-3);
      double scale = 0.0;
      for (std::size_t k = 0; k < c.size(); ++k) scale += std::abs(c[k]) * std::pow(out[i], k);
      EXPECT_LE(std::abs(poly::eval(c, out[i])), 1e-12 * scale) << trial << " root " << i;
    }
  }
}

TEST(Poly, MaxDerivativeNormMatchesDenseSampling) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int trial = 0; trial < 50; ++trial) {
    State a, b;
    a.v = {u(rng), u(rng), u(rng)};
    a.a = {u(rng), u(rng), u(rng)};
    b.p = {5 * u(rng), 5 * u(rng), u(rng)};
    b.v = {u(rng), u(rng), u(rng)};
    b.j = {u(rng), u(rng), u(rng)};
    const Piece p = min_snap_fixed_time(a, b, 1.0 + std::abs(u(rng)));
    for (int d = 1; d <= 3; ++d) {
      double t_at = -1;
      const double m = poly::max_derivative_norm(p, d, &t_at);
      const double mn = poly::min_derivative_norm(p, d);
      double dense = 0.0, dense_min = 1e300;
      for (int i = 0; i <= 20000; ++i) {
        const double n = p.derivative(p.duration * i / 20000.0, d).norm();
        dense = std::max(dense, n);
        dense_min = std::min(dense_min, n);
      }
      EXPECT_GE(m, dense - 1e-12 * (1 + dense));
      EXPECT_LE(m, dense * (1 + 1e-6) + 1e-12);
      EXPECT_LE(mn, dense_min + 1e-12);
      EXPECT_NEAR(p.derivative(t_at, d).norm(), m, 1e-12 * (1 + m));
    }
  }
}

}  // namespace
}  // namespace tn::traj

namespace tn::traj {
namespace {
TEST(Poly, BernsteinBoundIsAnUpperBoundAndTight) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  double worst_ratio = 1.0;
  for (int trial = 0; trial < 100; ++trial) {
    State a, b;
    a.v = {u(rng), u(rng), u(rng)};
    b.p = {5 * u(rng), 5 * u(rng), u(rng)};
    b.v = {u(rng), u(rng), u(rng)};
    const Piece p = min_snap_fixed_time(a, b, 1.0 + std::abs(u(rng)));
    for (int d = 0; d <= 3; ++d) {
      const double exact = d == 0 ? 0.0 : poly::max_derivative_norm(p, d);
      const double bound = poly::max_derivative_norm_bound(p, d);
      double dense = 0.0;
      for (int i = 0; i <= 2000; ++i) dense = std::max(dense, p.derivative(p.duration * i / 2000.0, d).norm());
      EXPECT_GE(bound, dense * (1 - 1e-12));
      if (d > 0) {
        EXPECT_GE(bound, exact * (1 - 1e-12));
        if (d == 1) worst_ratio = std::max(worst_ratio, bound / exact);
        EXPECT_GE(poly::max_derivative_norm_bound(p, d, 1), bound * (1 - 1e-9));  // coarser is looser
      }
    }
  }
  EXPECT_LT(worst_ratio, 1.5);  // a bound, but a tight one
  // Constant velocity: the bound is exact.
  Piece line;
  line.duration = 2.0;
  line.coeffs.col(1) = Eigen::Vector3d(3, 4, 0);
  EXPECT_NEAR(poly::max_derivative_norm_bound(line, 1), 5.0, 1e-9);
}
}  // namespace
}  // namespace tn::traj
