#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <random>

#include "tn/control/qp.hpp"

namespace tn::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::MatrixXd random_spd(int n, std::mt19937& rng, double cond = 100.0) {
  std::normal_distribution<double> N01;
  Eigen::MatrixXd M(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M(i, j) = N01(rng);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(M);
  const Eigen::MatrixXd Q = qr.householderQ();
  Eigen::VectorXd d(n);
  for (int i = 0; i < n; ++i) d[i] = std::pow(cond, static_cast<double>(i) / std::max(1, n - 1));
  return Q * d.asDiagonal() * Q.transpose();
}

// Independent KKT check for box (+ general) constraints. Returns the worst violation.
struct Kkt {
  double stationarity = 0, primal = 0, complementarity = 0, dual_sign = 0;
};
Kkt check_kkt(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
              const Eigen::VectorXd& x, const Eigen::VectorXd& y, const Eigen::MatrixXd* A = nullptr,
              const Eigen::VectorXd* lA = nullptr, const Eigen::VectorXd* uA = nullptr,
              const Eigen::VectorXd* lam = nullptr) {
  Kkt k;
  Eigen::VectorXd r = H * x + g - y;
  if (A) r += A->transpose() * *lam;
  k.stationarity = r.lpNorm<Eigen::Infinity>();
  for (int i = 0; i < x.size(); ++i) {
    k.primal = std::max({k.primal, lb[i] - x[i], x[i] - ub[i]});
    // y > 0 claims the lower bound, y < 0 the upper one.
    if (y[i] > 0) k.complementarity = std::max(k.complementarity, y[i] * (x[i] - lb[i]));
    if (y[i] < 0) k.complementarity = std::max(k.complementarity, -y[i] * (ub[i] - x[i]));
    if (y[i] > 0 && !std::isfinite(lb[i])) k.dual_sign = std::max(k.dual_sign, y[i]);
    if (y[i] < 0 && !std::isfinite(ub[i])) k.dual_sign = std::max(k.dual_sign, -y[i]);
  }
  if (A) {
    const Eigen::VectorXd Ax = *A * x;
    for (int j = 0; j < Ax.size(); ++j) {
      k.primal = std::max({k.primal, (*lA)[j] - Ax[j], Ax[j] - (*uA)[j]});
      const double l = (*lam)[j];
      if (l > 0) k.complementarity = std::max(k.complementarity, l * ((*uA)[j] - Ax[j]));
      if (l < 0) k.complementarity = std::max(k.complementarity, -l * (Ax[j] - (*lA)[j]));
    }
  }
  return k;
}

TEST(Qp, UnconstrainedMatchesCholesky) {
  std::mt19937 rng(1);
  const int n = 30;
  const Eigen::MatrixXd H = random_spd(n, rng);
  Eigen::VectorXd g = Eigen::VectorXd::Random(n);
  const Eigen::VectorXd lb = Eigen::VectorXd::Constant(n, -kInf), ub = Eigen::VectorXd::Constant(n, kInf);
  QpSolver qp(n);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  const QpResult r = qp.solve(H, g, lb, ub, x);
  ASSERT_EQ(r.status, QpStatus::kSolved) << r.message;
  const Eigen::VectorXd xs = H.llt().solve(-g);
  EXPECT_LT((x - xs).lpNorm<Eigen::Infinity>(), 1e-9);
  EXPECT_LE(r.iterations, 1);
}

TEST(Qp, RandomStrictlyConvexWithActiveBoundsMeetsKkt) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  int total_active = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 40 + (trial % 3) * 20;  // 40, 60, 80
    const Eigen::MatrixXd H = random_spd(n, rng, trial % 2 ? 1e4 : 10.0);
    Eigen::VectorXd g(n), lb(n), ub(n);
    for (int i = 0; i < n; ++i) {
      g[i] = 5.0 * U(rng);
      lb[i] = -0.2 - 0.3 * std::abs(U(rng));
      ub[i] = 0.2 + 0.3 * std::abs(U(rng));
      if (i % 7 == 3) lb[i] = -kInf;  // one-sided
      if (i % 11 == 5) ub[i] = kInf;
    }
    QpSolver qp(n);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    const QpResult r = qp.solve(H, g, lb, ub, x);
    ASSERT_EQ(r.status, QpStatus::kSolved) << "trial " << trial << ": " << r.message;
    const Eigen::VectorXd& y = qp.bound_multipliers();
    const Kkt k = check_kkt(H, g, lb, ub, x, y);
    const double scale = 1.0 + g.lpNorm<Eigen::Infinity>();
    EXPECT_LT(k.stationarity, 1e-7 * scale) << trial;
    EXPECT_LE(k.primal, 0.0) << trial;
    EXPECT_LT(k.complementarity, 1e-12) << trial;
    EXPECT_EQ(k.dual_sign, 0.0) << trial;
    // The solver's own residuals agree.
    EXPECT_LT(r.stationarity, 1e-7 * scale);
    EXPECT_LE(r.primal_residual, 0.0);
    for (int i = 0; i < n; ++i) total_active += (x[i] == lb[i] || x[i] == ub[i]);
    // Objective no worse than any of a few feasible perturbations (a second, weak optimality check).
    for (int p = 0; p < 5; ++p) {
      Eigen::VectorXd xp = x + 0.01 * Eigen::VectorXd::Random(n);
      xp = xp.cwiseMax(lb).cwiseMin(ub);
      EXPECT_GE(0.5 * xp.dot(H * xp) + g.dot(xp), r.objective - 1e-12);
    }
  }
  EXPECT_GT(total_active, 500);  // the bounds really were active
}

TEST(Qp, WarmStartTakesFewIterations) {
  std::mt19937 rng(3);
  const int n = 80;
  const Eigen::MatrixXd H = random_spd(n, rng, 100.0);
  Eigen::VectorXd g = 3.0 * Eigen::VectorXd::Random(n);
  const Eigen::VectorXd lb = Eigen::VectorXd::Constant(n, -0.3), ub = Eigen::VectorXd::Constant(n, 0.3);
  QpSolver qp(n);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  const QpResult cold = qp.solve(H, g, lb, ub, x);
  ASSERT_EQ(cold.status, QpStatus::kSolved);
  g += 0.01 * Eigen::VectorXd::Random(n);
  const QpResult warm = qp.solve(H, g, lb, ub, x);
  ASSERT_EQ(warm.status, QpStatus::kSolved);
  EXPECT_LE(warm.iterations, 3);
  EXPECT_LT(warm.iterations, cold.iterations);
}

TEST(Qp, DegenerateCases) {
  QpSolver qp(4);
  // Fixed variables (lb = ub) and a weakly active bound: the unconstrained optimum of x1 lies on its
  // bound (gradient 0 there).
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(4, 4);
  Eigen::VectorXd g(4), lb(4), ub(4);
  g << -1.0, -2.0, 0.5, 0.0;
  lb << -1.0, 0.3, 0.2, -kInf;
  ub << 1.0, 0.3, 1.0, kInf;  // x1 fixed at 0.3, x2's optimum −0.5 clipped to 0.2
  Eigen::VectorXd x = Eigen::VectorXd::Zero(4);
  QpResult r = qp.solve(H, g, lb, ub, x);
  ASSERT_EQ(r.status, QpStatus::kSolved) << r.message;
  EXPECT_NEAR(x[0], 1.0, 1e-12);  // weakly active: optimum exactly on the upper bound, y = 0
  EXPECT_EQ(x[1], 0.3);
  EXPECT_EQ(x[2], 0.2);
  EXPECT_NEAR(x[3], 0.0, 1e-12);
  EXPECT_NEAR(qp.bound_multipliers()[1], 0.3 - 2.0, 1e-12);  // fixed: y = gradient
  EXPECT_NEAR(qp.bound_multipliers()[2], 0.2 + 0.5, 1e-12);  // lower bound active: y > 0
  EXPECT_NEAR(qp.bound_multipliers()[0], 0.0, 1e-12);

  // Positive semi-definite H (an LP direction) bounded by the box.
  H.setZero();
  H(0, 0) = 2.0;
  g << -2.0, 1.0, -1.0, 0.0;
  lb << -5, -1, -1, -1;
  ub << 5, 1, 1, 1;
  x.setZero();
  r = qp.solve(H, g, lb, ub, x);
  ASSERT_EQ(r.status, QpStatus::kSolved) << r.message;
  EXPECT_NEAR(x[0], 1.0, 1e-9);
  EXPECT_EQ(x[1], -1.0);
  EXPECT_EQ(x[2], 1.0);

  // Unbounded below: reported, not looped on.
  lb[2] = -kInf;
  ub[2] = kInf;
  x.setZero();
  r = qp.solve(H, g, lb, ub, x);
  EXPECT_EQ(r.status, QpStatus::kNonConvex);

  // Zero-size problem.
  QpSolver empty;
  Eigen::VectorXd x0;
  r = empty.solve(Eigen::MatrixXd(0, 0), Eigen::VectorXd(0), Eigen::VectorXd(0), Eigen::VectorXd(0), x0);
  EXPECT_EQ(r.status, QpStatus::kSolved);
}

TEST(Qp, InfeasibleAndInvalidInputAreReported) {
  QpSolver qp(3);
  const Eigen::MatrixXd H = Eigen::MatrixXd::Identity(3, 3);
  const Eigen::VectorXd g = Eigen::VectorXd::Ones(3);
  Eigen::VectorXd lb = Eigen::VectorXd::Zero(3), ub = Eigen::VectorXd::Ones(3);
  lb[1] = 2.0;  // lb > ub
  Eigen::VectorXd x = Eigen::VectorXd::Constant(3, 0.5);
  QpResult r = qp.solve(H, g, lb, ub, x);
  EXPECT_EQ(r.status, QpStatus::kInfeasible);
  EXPECT_NEAR(r.primal_residual, 1.0, 1e-12);
  EXPECT_EQ(x, Eigen::VectorXd::Constant(3, 0.5));  // untouched
  lb[1] = 0.0;
  r = qp.solve(H, Eigen::VectorXd::Ones(2), lb, ub, x);
  EXPECT_EQ(r.status, QpStatus::kInvalidInput);
  Eigen::VectorXd gnan = g;
  gnan[0] = std::nan("");
  r = qp.solve(H, gnan, lb, ub, x);
  EXPECT_EQ(r.status, QpStatus::kInvalidInput);
  // General constraints with lA > uA.
  Eigen::MatrixXd A = Eigen::MatrixXd::Ones(1, 3);
  Eigen::VectorXd lA(1), uA(1);
  lA << 1.0;
  uA << 0.0;
  r = qp.solve(H, g, lb, ub, A, lA, uA, x);
  EXPECT_EQ(r.status, QpStatus::kInfeasible);
  // Box-consistent but jointly infeasible: x ∈ [0, 1]³ and Σx ≥ 5 — not solved.
  lA << 5.0;
  uA << kInf;
  r = qp.solve(H, g, lb, ub, A, lA, uA, x);
  EXPECT_NE(r.status, QpStatus::kSolved);
  EXPECT_GT(r.primal_residual, 1.0);
}

TEST(Qp, GeneralConstraintsKnownSolution) {
  // min ½|x − (1, 1)|² s.t. x0 + x1 ≤ 1, x ∈ [0, 10]² → x = (0.5, 0.5), λ = 0.5 (upper side).
  QpSolver qp(2, 1);
  const Eigen::MatrixXd H = Eigen::MatrixXd::Identity(2, 2);
  const Eigen::VectorXd g = -Eigen::VectorXd::Ones(2);
  const Eigen::VectorXd lb = Eigen::VectorXd::Zero(2), ub = Eigen::VectorXd::Constant(2, 10);
  const Eigen::MatrixXd A = Eigen::MatrixXd::Ones(1, 2);
  Eigen::VectorXd lA(1), uA(1);
  lA << -kInf;
  uA << 1.0;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  const QpResult r = qp.solve(H, g, lb, ub, A, lA, uA, x);
  ASSERT_EQ(r.status, QpStatus::kSolved) << r.message;
  EXPECT_NEAR(x[0], 0.5, 1e-7);
  EXPECT_NEAR(x[1], 0.5, 1e-7);
  EXPECT_NEAR(qp.constraint_multipliers()[0], 0.5, 1e-6);
  EXPECT_GE(r.outer_iterations, 1);
}

TEST(Qp, RandomGeneralConstraintsMeetKkt) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 20, m = 8;
    const Eigen::MatrixXd H = random_spd(n, rng, 50.0);
    const Eigen::VectorXd g = 4.0 * Eigen::VectorXd::Random(n);
    const Eigen::VectorXd lb = Eigen::VectorXd::Constant(n, -1.0), ub = Eigen::VectorXd::Constant(n, 1.0);
    Eigen::MatrixXd A = Eigen::MatrixXd::Random(m, n);
    A.row(m - 1) = A.row(m - 2);  // a duplicated (degenerate) row
    Eigen::VectorXd lA = Eigen::VectorXd::Constant(m, -0.5), uA = Eigen::VectorXd::Constant(m, 0.5);
    QpSolver qp(n, m);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    const QpResult r = qp.solve(H, g, lb, ub, A, lA, uA, x);
    ASSERT_EQ(r.status, QpStatus::kSolved) << trial << ": " << r.message;
    const Eigen::VectorXd lam = qp.constraint_multipliers();
    const Kkt k = check_kkt(H, g, lb, ub, x, qp.bound_multipliers(), &A, &lA, &uA, &lam);
    EXPECT_LT(k.stationarity, 1e-6) << trial;
    EXPECT_LT(k.primal, 1e-7) << trial;
    EXPECT_LT(k.complementarity, 1e-6) << trial;
    EXPECT_EQ(k.dual_sign, 0.0) << trial;
  }
}

}  // namespace
}  // namespace tn::control
