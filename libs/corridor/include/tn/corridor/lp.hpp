#pragma once
// A small linear-program solver for d <= 4 variables: Seidel's randomized incremental algorithm
// (R. Seidel, "Small-dimensional linear programming and convex hulls made easy", 1991), with the
// recursion onto a violated constraint's hyperplane done in an orthonormal basis of that plane.
// Expected O(d! m) time for m constraints. The constraint order is shuffled with a fixed seed, so
// results are deterministic. To keep every sub-problem bounded the solver adds the box
// |x_j| <= bound; an optimum on that box is reported as kUnbounded.

#include <Eigen/Core>
#include <cstdint>

namespace tn::corridor {

enum class LpStatus { kOptimal, kInfeasible, kUnbounded };
const char* to_string(LpStatus s);

struct LpResult {
  LpStatus status = LpStatus::kInfeasible;
  Eigen::VectorXd x;  ///< The optimum (kOptimal), or the point on the bounding box (kUnbounded).
  double value = 0;   ///< c · x.
};

struct LpOptions {
  double bound = 1e4;           ///< Box |x_j| <= bound added to keep sub-problems bounded (> 0).
  double feas_tol = 1e-9;       ///< A constraint counts as violated when a·x > b + feas_tol·(1 + |b|).
  std::uint64_t seed = 0x5eed;  ///< Shuffle seed (fixed: deterministic results).
};

/// Maximise c · x subject to A x <= b. 1 <= c.size() <= 4, A.cols() == c.size(), A.rows() == b.size().
/// Rows with a zero normal are checked (0 <= b) and otherwise ignored.
LpResult solve_lp(const Eigen::VectorXd& c, const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                  const LpOptions& options = {});

}  // namespace tn::corridor
