#include "tn/optim/polytope.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

namespace tn::optim {

Status validate(const HPolytope& p, const std::string& what) {
  if (p.A.rows() == 0) return InvalidArgument(what, ": polytope has no faces");
  if (p.A.rows() != p.b.size())
    return InvalidArgument(what, ": A has ", p.A.rows(), " rows but b has ", p.b.size(), " entries");
  if (!p.A.allFinite() || !p.b.allFinite()) return InvalidArgument(what, ": A or b is not finite");
  for (int i = 0; i < p.faces(); ++i)
    if (p.A.row(i).norm() < 1e-12) return InvalidArgument(what, ": face ", i, " has a zero normal");
  return Status::Ok();
}

HPolytope normalized(const HPolytope& p) {
  HPolytope out = p;
  for (int i = 0; i < p.faces(); ++i) {
    const double n = p.A.row(i).norm();
    out.A.row(i) /= n;
    out.b[i] /= n;
  }
  return out;
}

HPolytope intersection(const HPolytope& p1, const HPolytope& p2) {
  HPolytope out;
  out.A.resize(p1.faces() + p2.faces(), 3);
  out.b.resize(p1.faces() + p2.faces());
  out.A << p1.A, p2.A;
  out.b << p1.b, p2.b;
  return out;
}

double max_violation(const HPolytope& p, const Eigen::Vector3d& x) { return (p.A * x - p.b).maxCoeff(); }

Eigen::Matrix3Xd vertices(const HPolytope& p, double tol) {
  const int f = p.faces();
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

double ellipsoid_support(const Eigen::Vector3d& n, const Eigen::Vector3d& z_b, double r, double h) {
  const double c = n.dot(z_b);
  return std::sqrt(std::max(0.0, r * r * n.squaredNorm() - (r * r - h * h) * c * c));
}

double ellipsoid_violation(const HPolytope& p, const Eigen::Vector3d& pos, const Eigen::Vector3d& z_b, double r,
                           double h) {
  double worst = -1e300;
  for (int i = 0; i < p.faces(); ++i) {
    const Eigen::Vector3d n = p.A.row(i).transpose();
    worst = std::max(worst, ellipsoid_support(n, z_b, r, h) + n.dot(pos) - p.b[i]);
  }
  return worst;
}

}  // namespace tn::optim
