#include "tn/optim/polytope.hpp"

#include <algorithm>
#include <cmath>

namespace tn::optim {

double ellipsoid_support(const Eigen::Vector3d& n, const Eigen::Vector3d& z_b, double r, double h) {
  const double c = n.dot(z_b);
  return std::sqrt(std::max(0.0, r * r * n.squaredNorm() - (r * r - h * h) * c * c));
}

double ellipsoid_violation(const Polytope& p, const Eigen::Vector3d& pos, const Eigen::Vector3d& z_b, double r,
                           double h) {
  double worst = -1e300;
  for (int i = 0; i < p.num_planes(); ++i) {
    const Eigen::Vector3d n = p.A.row(i).transpose();
    worst = std::max(worst, ellipsoid_support(n, z_b, r, h) + n.dot(pos) - p.b[i]);
  }
  return worst;
}

}  // namespace tn::optim
