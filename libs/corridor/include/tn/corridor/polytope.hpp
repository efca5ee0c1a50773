#pragma once
// Chebyshev balls (largest inscribed ball) of convex polytopes {x | A x <= b} with unit-norm rows,
// via a small exact-in-structure LP (see lp.hpp). The polytope type is tn::geometry's.

#include <Eigen/Core>

#include "tn/geometry/polytope.hpp"

namespace tn::corridor {

/// The one polytope type (tn/geometry/polytope.hpp): corridors are built as, and handed to the
/// optimiser as, `tn::geometry::Polytope`.
using geometry::Polytope;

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
