#include "tn/corridor/polytope.hpp"

#include <cmath>
#include <limits>

#include "tn/corridor/lp.hpp"

namespace tn::corridor {

bool Polytope::contains(const Eigen::Vector3d& x, double tol) const {
  for (int i = 0; i < A.rows(); ++i) {
    if (A.row(i).dot(x) > b(i) + tol) return false;
  }
  return true;
}

double Polytope::max_violation(const Eigen::Vector3d& x) const {
  double v = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < A.rows(); ++i) v = std::max(v, A.row(i).dot(x) - b(i));
  return v;
}

Polytope Polytope::shrunk(double d) const {
  Polytope p = *this;
  for (int i = 0; i < A.rows(); ++i) p.b(i) -= d * A.row(i).norm();
  return p;
}

Polytope Polytope::intersected(const Polytope& other) const {
  Polytope p;
  p.A.resize(A.rows() + other.A.rows(), 3);
  p.b.resize(A.rows() + other.A.rows());
  p.A << A, other.A;
  p.b << b, other.b;
  return p;
}

Polytope Polytope::box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  Polytope p;
  p.A.resize(6, 3);
  p.b.resize(6);
  p.A.setZero();
  for (int a = 0; a < 3; ++a) {
    p.A(2 * a, a) = 1;
    p.b(2 * a) = hi[a];
    p.A(2 * a + 1, a) = -1;
    p.b(2 * a + 1) = -lo[a];
  }
  return p;
}

void Polytope::add_plane(const Eigen::Vector3d& n, double c) {
  const double len = n.norm();
  if (!(len > 0)) return;
  const int r = static_cast<int>(A.rows());
  A.conservativeResize(r + 1, 3);
  b.conservativeResize(r + 1);
  A.row(r) = n.transpose() / len;
  b(r) = c / len;
}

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
