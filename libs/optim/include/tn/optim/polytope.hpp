#pragma once
// The optimiser's view of the one polytope type (tn/geometry/polytope.hpp: {x | A x ≤ b}, built by
// tn::corridor and passed here as it is): the body-ellipsoid support distance of eq. (6) and the
// violation of a whole polytope by the body. Normalisation, intersection and vertex enumeration
// (for the V-representation that keeps waypoints inside overlaps) are tn::geometry's.

#include <Eigen/Core>

#include "tn/geometry/polytope.hpp"

namespace tn::optim {

using geometry::Polytope;

/// Support distance of the body ellipsoid E = {R diag(r, r, h) u + p : ‖u‖ ≤ 1} along unit normal n:
/// max_{x∈E} n·(x − p) = √(r² − (r² − h²)(n·z_b)²), z_b the body z axis (eq. (6) for one face;
/// the two body x/y half-axes are equal, so yaw does not enter).
double ellipsoid_support(const Eigen::Vector3d& n, const Eigen::Vector3d& z_b, double r, double h);

/// max over faces of [support + n·p − b]: ≤ 0 iff the body ellipsoid lies inside (unit rows).
double ellipsoid_violation(const Polytope& p, const Eigen::Vector3d& pos, const Eigen::Vector3d& z_b, double r,
                           double h);

}  // namespace tn::optim
