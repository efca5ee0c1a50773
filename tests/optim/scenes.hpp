#pragma once
// Test and benchmark scenes for libs/optim: axis-aligned boxes, the 45°-tilted slot in a wall, and a
// bent corridor of ten boxes.

#include <Eigen/Geometry>
#include <Eigen/StdVector>
#include <vector>

#include "tn/optim/optimizer.hpp"

namespace tn::optim::test {

inline Polytope box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  Polytope p;
  p.A.resize(6, 3);
  p.b.resize(6);
  p.A << Eigen::Matrix3d::Identity(), -Eigen::Matrix3d::Identity();
  p.b << hi, -lo;
  return p;
}

/// The slot: a 0.40 m × 0.80 m rectangular hole, long axis tilted 45° in the y-z plane, in a wall
/// x ∈ [−0.05, 0.05] (0.1 m thick); room y ∈ [−2, 2], z ∈ [0, 3]; slot centre (0, 0, 1.5).
struct SlotScene {
  Eigen::Vector3d centre{0.0, 0.0, 1.5};
  Eigen::Vector3d long_axis = Eigen::Vector3d(0.0, 1.0, 1.0).normalized();
  Eigen::Vector3d narrow_axis = Eigen::Vector3d(0.0, -1.0, 1.0).normalized();
  double half_length = 0.40, half_width = 0.20, wall_half_thickness = 0.05;
  double slot_corridor_half_depth = 0.6;

  /// Before the wall, through the slot (a box aligned with it), after the wall.
  std::vector<Polytope> corridors() const {
    std::vector<Polytope> c;
    c.push_back(box({-3.0, -2.0, 0.3}, {-wall_half_thickness, 2.0, 2.8}));
    Polytope s;
    s.A.resize(6, 3);
    s.b.resize(6);
    const Eigen::Vector3d ex = Eigen::Vector3d::UnitX();
    s.A.row(0) = long_axis.transpose();
    s.A.row(1) = -long_axis.transpose();
    s.A.row(2) = narrow_axis.transpose();
    s.A.row(3) = -narrow_axis.transpose();
    s.A.row(4) = ex.transpose();
    s.A.row(5) = -ex.transpose();
    s.b << long_axis.dot(centre) + half_length, -long_axis.dot(centre) + half_length,
        narrow_axis.dot(centre) + half_width, -narrow_axis.dot(centre) + half_width, slot_corridor_half_depth,
        slot_corridor_half_depth;
    c.push_back(s);
    c.push_back(box({wall_half_thickness, -2.0, 0.3}, {3.0, 2.0, 2.8}));
    return c;
  }

  /// Points on the wall's faces and mid-plane, on a `step` grid, except inside the slot.
  std::vector<Eigen::Vector3d> wall_cloud(double step = 0.01) const {
    std::vector<Eigen::Vector3d> pts;
    for (double x : {-wall_half_thickness, 0.0, wall_half_thickness})
      for (double y = -2.0; y <= 2.0 + 1e-9; y += step)
        for (double z = 0.0; z <= 3.0 + 1e-9; z += step) {
          const Eigen::Vector3d d = Eigen::Vector3d(x, y, z) - centre;
          if (std::abs(d.dot(long_axis)) < half_length && std::abs(d.dot(narrow_axis)) < half_width) continue;
          pts.emplace_back(x, y, z);
        }
    // The slot's four side walls (through the wall's thickness).
    for (double x = -wall_half_thickness; x <= wall_half_thickness + 1e-9; x += step) {
      for (double s = -half_length; s <= half_length + 1e-9; s += step)
        for (double sg : {-1.0, 1.0})
          pts.push_back(centre + x * Eigen::Vector3d::UnitX() + s * long_axis + sg * half_width * narrow_axis);
      for (double s = -half_width; s <= half_width + 1e-9; s += step)
        for (double sg : {-1.0, 1.0})
          pts.push_back(centre + x * Eigen::Vector3d::UnitX() + sg * half_length * long_axis + s * narrow_axis);
    }
    return pts;
  }

  OptimProblem problem(traj::PieceKind kind) const {
    OptimProblem p;
    p.head.p = Eigen::Vector3d(-1.5, 0.0, 1.5);
    p.tail.p = Eigen::Vector3d(1.5, 0.0, 1.5);
    p.corridors = corridors();
    p.kind = kind;
    p.radius = 0.25;
    p.half_height = 0.08;
    p.v_max = 6.0;
    p.a_max = 20.0;
    p.j_max = 100.0;
    p.thrust_min = 0.5 * kGravity;
    p.thrust_max = 3.0 * kGravity;
    p.body_rate_max = 8.0;
    if (kind == traj::PieceKind::kR3)  // the caller shrinks the corridors by the sphere radius
      for (auto& c : p.corridors) {
        c = normalized(c);
        c.b.array() -= p.radius;
      }
    return p;
  }
};

/// Ten overlapping boxes along a bent path (5 along x, then 5 along y, climbing), for R3.
inline OptimProblem bent_corridor_problem() {
  OptimProblem p;
  p.kind = traj::PieceKind::kR3;
  std::vector<Eigen::Vector3d> centres;
  for (int i = 0; i < 5; ++i) centres.emplace_back(1.2 * i, 0.0, 1.5);
  for (int i = 1; i <= 5; ++i) centres.emplace_back(4.8, 1.2 * i, 1.5 + 0.2 * i);
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const Eigen::Vector3d he = i < 5 ? Eigen::Vector3d(0.9, 0.6, 0.5) : Eigen::Vector3d(0.6, 0.9, 0.5);
    p.corridors.push_back(box(centres[i] - he, centres[i] + he));
  }
  p.head.p = centres.front();
  p.tail.p = centres.back();
  return p;
}

/// True when the body ellipsoid at (p, z_b) contains x.
inline bool ellipsoid_contains(const Eigen::Vector3d& p, const Eigen::Vector3d& z_b, double r, double h,
                               const Eigen::Vector3d& x) {
  const Eigen::Vector3d d = x - p;
  const double along = d.dot(z_b);
  const double across2 = (d - along * z_b).squaredNorm();
  return along * along / (h * h) + across2 / (r * r) < 1.0;
}

}  // namespace tn::optim::test
