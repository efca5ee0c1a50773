#pragma once
// Convex polytopes in H-representation {x | A x <= b} with unit-norm rows, and their Chebyshev
// balls (largest inscribed ball) via a small exact-in-structure LP (see lp.hpp).

#include <Eigen/Core>

namespace tn::corridor {

struct Polytope {
  Eigen::Matrix<double, Eigen::Dynamic, 3> A;  ///< Rows: outward unit normals.
  Eigen::VectorXd b;                           ///< Offsets [m]: a_i · x <= b_i.

  int num_planes() const { return static_cast<int>(A.rows()); }
  bool empty_description() const { return A.rows() == 0; }
  /// a_i · x <= b_i + tol for every row.
  bool contains(const Eigen::Vector3d& x, double tol = 0) const;
  /// max_i (a_i · x - b_i): negative inside, 0 on the boundary [m] for unit rows.
  double max_violation(const Eigen::Vector3d& x) const;
  /// The polytope shrunk by `d` [m]: b_i - d·|a_i| (the points at distance >= d from the boundary).
  Polytope shrunk(double d) const;
  /// Both sets of half-spaces stacked.
  Polytope intersected(const Polytope& other) const;
  /// An axis-aligned box [lo, hi].
  static Polytope box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);
  /// Appends the half-space n · x <= c (n normalised here; a zero n is ignored).
  void add_plane(const Eigen::Vector3d& n, double c);
};

struct ChebyshevBall {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  /// Radius of the largest ball inside [m]. <= 0: no interior (empty or flat; negative is how far
  /// the most violated half-space is from admitting a point). +inf if unbounded.
  double radius = 0;
  bool bounded = true;  ///< False if the inscribed ball can grow without limit (radius = +inf).
  bool has_interior() const { return radius > 0; }
};

/// The Chebyshev centre: maximise r s.t. a_i · c + r·|a_i| <= b_i (a 4-variable LP). A polytope
/// without rows is unbounded. Deterministic.
ChebyshevBall chebyshev_center(const Polytope& p);

/// The radius of the largest ball inside a ∩ b [m] (<= 0 if the intersection has no interior).
double overlap_ball_radius(const Polytope& a, const Polytope& b);

}  // namespace tn::corridor
