#pragma once
// Convex polytopes in H-representation {x | A x ≤ b} as the optimiser takes them (the corridor
// library's `tn::corridor::Polytope` converts trivially: same A and b), and the few operations the
// optimiser needs: normalisation, intersection, vertex enumeration (for the V-representation that
// keeps waypoints inside overlaps), and the body-ellipsoid support distance of eq. (6).

#include <Eigen/Core>
#include <string>

#include "tn/core/status.hpp"

namespace tn::optim {

struct HPolytope {
  Eigen::Matrix<double, Eigen::Dynamic, 3> A;  ///< One face normal per row (outward).
  Eigen::VectorXd b;                           ///< Offsets [m]: A x ≤ b inside.

  int faces() const { return static_cast<int>(A.rows()); }
};

/// From any `{A, b}` polytope type (e.g. `tn::corridor::Polytope`) without depending on its library.
template <typename P>
HPolytope to_hpolytope(const P& p) {
  return HPolytope{p.A, p.b};
}

/// Checks sizes, finiteness and non-zero rows; `what` names the polytope in the message.
Status validate(const HPolytope& p, const std::string& what);
/// Scales each row to a unit normal (and its offset alike). Precondition: `validate` passed.
HPolytope normalized(const HPolytope& p);
/// Both sets of faces stacked: P₁ ∩ P₂.
HPolytope intersection(const HPolytope& p1, const HPolytope& p2);
/// max_i (A_i x − b_i): ≤ 0 inside, the distance to the nearest violated face for unit rows.
double max_violation(const HPolytope& p, const Eigen::Vector3d& x);

/// The vertices of a bounded polytope (3 × n), by intersecting every triple of faces and keeping
/// the feasible points (tolerance `tol` [m]), merged when closer than `tol`. O(F⁴) worst case,
/// meant for corridors of up to a few dozen faces. Returns an empty matrix for an empty polytope;
/// a degenerate (flat) one gives its few vertices. Precondition: unit rows (`normalized`).
Eigen::Matrix3Xd vertices(const HPolytope& p, double tol = 1e-9);

/// Support distance of the body ellipsoid E = {R diag(r, r, h) u + p : ‖u‖ ≤ 1} along unit normal n:
/// max_{x∈E} n·(x − p) = √(r² − (r² − h²)(n·z_b)²), z_b the body z axis (eq. (6) for one face;
/// the two body x/y half-axes are equal, so yaw does not enter).
double ellipsoid_support(const Eigen::Vector3d& n, const Eigen::Vector3d& z_b, double r, double h);

/// max over faces of [support + n·p − b]: ≤ 0 iff the body ellipsoid lies inside (unit rows).
double ellipsoid_violation(const HPolytope& p, const Eigen::Vector3d& pos, const Eigen::Vector3d& z_b, double r,
                           double h);

}  // namespace tn::optim
