#pragma once
// Small real-polynomial helpers shared by LQMT and the verifier: evaluation, real roots on an
// interval (companion-matrix eigenvalues, Newton-polished) and exact extrema of the norm of a
// piece's derivative. No heap allocation (degree ≤ kMaxDegree).

#include <span>
#include <vector>

#include "tn/trajectory/trajectory.hpp"

namespace tn::traj::poly {

inline constexpr int kMaxDegree = 16;

/// Σ c[k]·t^k (Horner). Empty `c` gives 0.
double eval(std::span<const double> c, double t);

/// Real roots of Σ c[k]·t^k inside [lo, hi] (lo < hi), sorted ascending, written to `out` (cleared
/// first). Near-double roots may be reported once or twice; spurious extra roots are possible within
/// ~1e-9·(hi − lo) of a true near-real root, never missed simple real roots away from clusters.
/// Coefficients of degree above kMaxDegree are an error: nothing is written and false is returned.
/// An identically zero polynomial has no roots reported (returns true).
bool real_roots(std::span<const double> c, double lo, double hi, std::vector<double>& out);

/// Coefficients (c[k] multiplies t^k, k = 0..7−d) of axis `axis` of the d-th derivative of `piece`.
/// Returns the number of coefficients written into `out` (8 − d, or 0 for d > 7).
int derivative_coeffs(const Piece& piece, int axis, int d, double* out);

/// Exact maximum of |p^(d)(t)| over t ∈ [0, duration] (d = 1 velocity, 2 acceleration, 3 jerk),
/// from the roots of d/dt |p^(d)|² and the end points. `offset` is added to the vector before taking
/// the norm (e.g. g·e3 for thrust = |a + g e3|). `t_at` receives the arg-max (local time) if non-null.
double max_derivative_norm(const Piece& piece, int d, double* t_at = nullptr,
                           const Eigen::Vector3d& offset = Eigen::Vector3d::Zero());
/// Same for the minimum (used for the thrust lower bound).
double min_derivative_norm(const Piece& piece, int d, double* t_at = nullptr,
                           const Eigen::Vector3d& offset = Eigen::Vector3d::Zero());

/// A cheap upper bound on max over the piece of |p^(d)(t)| (d = 0..7): the largest norm of the
/// Bernstein control points of p^(d) on each of `subdivisions` equal sub-intervals (the curve lies
/// in their convex hull). Never below the true maximum (up to round-off); the excess shrinks
/// quadratically with the number of sub-intervals (a few percent at 4 on typical pieces).
double max_derivative_norm_bound(const Piece& piece, int d, int subdivisions = 4);

/// Times (local, sorted, in [0, duration], end points included) at which |p^(d) + offset|² is
/// stationary: the candidates for its extrema. Writes to `out` (cleared first).
void norm_critical_times(const Piece& piece, int d, const Eigen::Vector3d& offset, std::vector<double>& out);

}  // namespace tn::traj::poly
