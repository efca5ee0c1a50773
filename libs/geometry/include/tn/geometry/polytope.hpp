#pragma once
// The one convex polytope type of threadneedle: H-representation {x | A x <= b}, one outward face
// normal per row of A, offsets in b [m], ENU world frame. tn::corridor builds them (unit rows),
// tn::optim constrains trajectories to them; both take this type, so nothing is converted.
//
//   tn::geometry::Polytope p = tn::geometry::Polytope::box(lo, hi);
//   p.add_plane(n, c);                 // n · x <= c, normalised
//   if (p.contains(x, 1e-9)) ...
//   Eigen::Matrix3Xd v = tn::geometry::vertices(tn::geometry::normalized(p));

#include <Eigen/Core>
#include <string>

#include "tn/core/status.hpp"

namespace tn::geometry {

struct Polytope {
  Eigen::Matrix<double, Eigen::Dynamic, 3> A;  ///< Rows: outward face normals (unit where built by add_plane / box).
  Eigen::VectorXd b;                           ///< Offsets [m]: a_i · x <= b_i inside.

  int num_planes() const { return static_cast<int>(A.rows()); }
  bool empty_description() const { return A.rows() == 0; }
  /// a_i · x <= b_i + tol for every row.
  bool contains(const Eigen::Vector3d& x, double tol = 0) const;
  /// max_i (a_i · x - b_i): negative inside, 0 on the boundary, the distance to the nearest violated
  /// face for unit rows [m]; -inf without rows.
  double max_violation(const Eigen::Vector3d& x) const;
  /// The polytope shrunk by `d` [m]: b_i - d·|a_i| (the points at distance >= d from the boundary).
  Polytope shrunk(double d) const;
  /// Both sets of half-spaces stacked: this ∩ other.
  Polytope intersected(const Polytope& other) const;
  /// An axis-aligned box [lo, hi].
  static Polytope box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);
  /// Appends the half-space n · x <= c (n normalised here; a zero n is ignored).
  void add_plane(const Eigen::Vector3d& n, double c);
};

/// Checks sizes, finiteness and non-zero rows; `what` names the polytope in the message.
Status validate(const Polytope& p, const std::string& what);
/// Scales each row to a unit normal (and its offset alike). Precondition: `validate` passed.
Polytope normalized(const Polytope& p);
/// The vertices of a bounded polytope (3 × n), by intersecting every triple of faces and keeping
/// the feasible points (tolerance `tol` [m]), merged when closer than 1000·`tol`. O(F⁴) worst case,
/// meant for corridors of up to a few dozen faces. Empty for an empty polytope; a degenerate (flat)
/// one gives its few vertices. Precondition: unit rows (`normalized`).
Eigen::Matrix3Xd vertices(const Polytope& p, double tol = 1e-9);

}  // namespace tn::geometry
