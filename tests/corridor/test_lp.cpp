// The small LP solver against brute-force vertex enumeration on random LPs in 1..4 dimensions.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "tn/corridor/lp.hpp"

namespace tn::corridor {
namespace {

struct Brute {
  bool feasible = false;
  double value = -1e300;
};

// Enumerates every d-subset of rows (the solver's box rows included), solves for the vertex and
// keeps the best feasible one. A bounded non-empty polytope has an optimal vertex.
Brute brute_force(const Eigen::VectorXd& c, const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  const int d = static_cast<int>(c.size()), m = static_cast<int>(A.rows());
  Brute best;
  std::vector<int> idx(d);
  std::function<void(int, int)> rec = [&](int start, int depth) {
    if (depth == d) {
      Eigen::MatrixXd M(d, d);
      Eigen::VectorXd r(d);
      for (int i = 0; i < d; ++i) {
        M.row(i) = A.row(idx[i]);
        r(i) = b(idx[i]);
      }
      Eigen::FullPivLU<Eigen::MatrixXd> lu(M);
      if (lu.rank() < d) return;
      const Eigen::VectorXd x = lu.solve(r);
      if (((A * x - b).array() > 1e-7).any()) return;
      best.feasible = true;
      best.value = std::max(best.value, c.dot(x));
      return;
    }
    for (int i = start; i < m; ++i) {
      idx[depth] = i;
      rec(i + 1, depth + 1);
    }
  };
  rec(0, 0);
  return best;
}

TEST(Lp, MatchesBruteForceOnRandomBoundedLps) {
  std::mt19937 rng(31337);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u01(0, 1);
  int optimal = 0, infeasible = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    const int d = 1 + trial % 4;
    const int m = 2 + static_cast<int>(u01(rng) * 9);
    // m random constraints plus the box |x_j| <= 5 (so every LP is bounded).
    Eigen::MatrixXd A(m + 2 * d, d);
    Eigen::VectorXd b(m + 2 * d);
    Eigen::VectorXd x0(d);
    for (int j = 0; j < d; ++j) x0(j) = 2 * n01(rng);
    const bool make_feasible = trial % 3 != 0;
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < d; ++j) A(i, j) = n01(rng);
      b(i) = make_feasible ? A.row(i).dot(x0) + u01(rng) : n01(rng);
    }
    for (int j = 0; j < d; ++j) {
      A.row(m + 2 * j).setZero();
      A(m + 2 * j, j) = 1;
      b(m + 2 * j) = 5;
      A.row(m + 2 * j + 1).setZero();
      A(m + 2 * j + 1, j) = -1;
      b(m + 2 * j + 1) = 5;
    }
    Eigen::VectorXd c(d);
    for (int j = 0; j < d; ++j) c(j) = n01(rng);
    const LpResult r = solve_lp(c, A, b);
    const Brute ref = brute_force(c, A, b);
    if (!ref.feasible) {
      EXPECT_EQ(r.status, LpStatus::kInfeasible) << "trial " << trial;
      ++infeasible;
      continue;
    }
    ASSERT_EQ(r.status, LpStatus::kOptimal) << "trial " << trial << " d " << d;
    EXPECT_NEAR(r.value, ref.value, 1e-6 * (1 + std::abs(ref.value))) << "trial " << trial;
    EXPECT_LE((A * r.x - b).maxCoeff(), 1e-7) << "trial " << trial;
    EXPECT_NEAR(c.dot(r.x), r.value, 1e-9);
    ++optimal;
  }
  EXPECT_GT(optimal, 800);
  EXPECT_GT(infeasible, 50);
}

TEST(Lp, IsDeterministic) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n01(0, 1);
  Eigen::MatrixXd A(30, 4);
  Eigen::VectorXd b(30), c(4);
  for (int i = 0; i < 30; ++i) {
    for (int j = 0; j < 4; ++j) A(i, j) = n01(rng);
    b(i) = 1 + std::abs(n01(rng));
  }
  c << 0.3, -0.2, 0.5, 1.0;
  const LpResult r1 = solve_lp(c, A, b), r2 = solve_lp(c, A, b);
  ASSERT_EQ(r1.status, LpStatus::kOptimal);
  EXPECT_EQ(r1.x, r2.x);
}

TEST(Lp, UnboundedAndDegenerateInput) {
  // max x s.t. y <= 1: unbounded.
  Eigen::MatrixXd A(1, 2);
  A << 0, 1;
  Eigen::VectorXd b(1);
  b << 1;
  EXPECT_EQ(solve_lp(Eigen::Vector2d(1, 0), A, b).status, LpStatus::kUnbounded);
  // max y s.t. y <= 1 (x free, flat objective in x): optimal 1.
  const LpResult r = solve_lp(Eigen::Vector2d(0, 1), A, b);
  EXPECT_EQ(r.status, LpStatus::kOptimal);
  EXPECT_NEAR(r.value, 1, 1e-12);
  // A zero row with negative offset: infeasible. With positive offset: ignored.
  Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(1, 2);
  Eigen::VectorXd neg(1), pos(1);
  neg << -1;
  pos << 1;
  EXPECT_EQ(solve_lp(Eigen::Vector2d(0, 1), Z, neg).status, LpStatus::kInfeasible);
  EXPECT_NE(solve_lp(Eigen::Vector2d(0, 1), Z, pos).status, LpStatus::kInfeasible);
  // Bad dimensions.
  EXPECT_EQ(solve_lp(Eigen::VectorXd::Zero(5), Eigen::MatrixXd::Zero(1, 5), pos).status, LpStatus::kInfeasible);
}

}  // namespace
}  // namespace tn::corridor
