#include <gtest/gtest.h>

#include "tn/optim/lbfgs.hpp"

namespace tn::optim {
namespace {

TEST(Lbfgs, Rosenbrock) {
  const int n = 10;
  auto f = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    double v = 0.0;
    g.setZero();
    for (int i = 0; i + 1 < x.size(); ++i) {
      const double a = x[i + 1] - x[i] * x[i], b = 1.0 - x[i];
      v += 100 * a * a + b * b;
      g[i] += -400 * a * x[i] - 2 * b;
      g[i + 1] += 200 * a;
    }
    return v;
  };
  Eigen::VectorXd x = Eigen::VectorXd::Constant(n, -1.2);
  Lbfgs s;
  s.reserve(n, 8);
  LbfgsParams p;
  p.max_iterations = 2000;
  p.g_tol = 1e-10;
  p.rel_cost_tol = 0;
  const auto r = s.minimize(f, x, p);
  EXPECT_TRUE(r.converged()) << to_string(r.status);
  EXPECT_LT((x - Eigen::VectorXd::Ones(n)).norm(), 1e-6);
}

TEST(Lbfgs, NonsmoothPiecewiseQuadraticConverges) {
  // f = Σ |x_i| + 0.5 (x − 1)ᵀ D (x − 1) with kinks: weak Wolfe bisection must still make progress.
  auto f = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    double v = 0.0;
    for (int i = 0; i < x.size(); ++i) {
      const double d = 1.0 + i;
      v += 0.1 * std::abs(x[i]) + 0.5 * d * (x[i] - 1) * (x[i] - 1);
      g[i] = 0.1 * (x[i] >= 0 ? 1.0 : -1.0) + d * (x[i] - 1);
    }
    return v;
  };
  Eigen::VectorXd x = Eigen::VectorXd::Constant(5, -3.0);
  Lbfgs s;
  LbfgsParams p;
  p.rel_cost_tol = 1e-12;
  const auto r = s.minimize(f, x, p);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(x[i], 1.0 - 0.1 / (1.0 + i), 1e-5);
  EXPECT_GT(r.iterations, 0);
}

TEST(Lbfgs, ReportsNonFiniteStart) {
  auto f = [](const Eigen::VectorXd&, Eigen::VectorXd& g) {
    g.setZero();
    return std::numeric_limits<double>::quiet_NaN();
  };
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  Lbfgs s;
  EXPECT_EQ(s.minimize(f, x, {}).status, LbfgsStatus::kNotFinite);
}

}  // namespace
}  // namespace tn::optim
