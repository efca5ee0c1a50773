#include "tn/geometry/polytope.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace tn::geometry {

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

Status validate(const Polytope& p, const std::string& what) {
  if (p.A.rows() == 0) return InvalidArgument(what, ": polytope has no faces");
  if (p.A.rows() != p.b.size())
    return InvalidArgument(what, ": A has ", p.A.rows(), " rows but b has ", p.b.size(), " entries");
  if (!p.A.allFinite() || !p.b.allFinite()) return InvalidArgument(what, ": A or b is not finite");
  for (int i = 0; i < p.num_planes(); ++i)
    if (p.A.row(i).norm() < 1e-12) return InvalidArgument(what, ": face ", i, " has a zero normal");
  return Status::Ok();
}

Polytope normalized(const Polytope& p) {
  Polytope out = p;
  for (int i = 0; i < p.num_planes(); ++i) {
    const double n = p.A.row(i).norm();
    out.A.row(i) /= n;
    out.b[i] /= n;
  }
  return out;
}

Eigen::Matrix3Xd vertices(const Polytope& p, double tol) {
  const int f = p.num_planes();
  std::vector<Eigen::Vector3d> found;
  for (int i = 0; i < f; ++i) {
    const Eigen::Vector3d ni = p.A.row(i).transpose();
    for (int j = i + 1; j < f; ++j) {
      const Eigen::Vector3d nj = p.A.row(j).transpose();
      const Eigen::Vector3d nij = ni.cross(nj);
      if (nij.squaredNorm() < 1e-20) continue;  // parallel faces
      for (int k = j + 1; k < f; ++k) {
        const Eigen::Vector3d nk = p.A.row(k).transpose();
        const double det = nk.dot(nij);
        if (std::abs(det) < 1e-10) continue;
        // Cramer: x = (b_i (n_j × n_k) + b_j (n_k × n_i) + b_k (n_i × n_j)) / det.
        const Eigen::Vector3d x = (p.b[i] * nj.cross(nk) + p.b[j] * nk.cross(ni) + p.b[k] * nij) / det;
        bool inside = true;
        for (int m = 0; m < f && inside; ++m) inside = p.A.row(m).dot(x) <= p.b[m] + tol;
        if (!inside) continue;
        bool dup = false;
        for (const auto& v : found)
          if ((v - x).squaredNorm() < tol * tol * 1e6) {  // merge within 1000·tol
            dup = true;
            break;
          }
        if (!dup) found.push_back(x);
      }
    }
  }
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(found.size()));
  for (std::size_t i = 0; i < found.size(); ++i) out.col(static_cast<Eigen::Index>(i)) = found[i];
  return out;
}

}  // namespace tn::geometry
