#include "tn/corridor/polytope.hpp"

#include <cmath>
#include <limits>

#include "tn/corridor/lp.hpp"

namespace tn::corridor {

ChebyshevBall chebyshev_center(const Polytope& p) {
  ChebyshevBall ball;
  const int m = static_cast<int>(p.A.rows());
  if (m == 0) {
    ball.radius = std::numeric_limits<double>::infinity();
    ball.bounded = false;
    return ball;
  }
  // Variables (c, r): maximise r s.t. a_i·c + r·|a_i| <= b_i.
  Eigen::MatrixXd A(m, 4);
  A.leftCols<3>() = p.A;
  A.col(3) = p.A.rowwise().norm();
  Eigen::VectorXd c = Eigen::Vector4d(0, 0, 0, 1);
  LpOptions o;
  const LpResult r = solve_lp(c, A, p.b, o);
  if (r.status == LpStatus::kInfeasible) {  // only when even r = -bound is not enough
    ball.radius = -std::numeric_limits<double>::infinity();
    return ball;
  }
  ball.center = r.x.head<3>();
  if (r.status == LpStatus::kUnbounded || r.x(3) >= o.bound * (1 - 1e-9)) {
    ball.radius = std::numeric_limits<double>::infinity();
    ball.bounded = false;
    return ball;
  }
  ball.radius = r.x(3);
  return ball;
}

double overlap_ball_radius(const Polytope& a, const Polytope& b) { return chebyshev_center(a.intersected(b)).radius; }

}  // namespace tn::corridor
