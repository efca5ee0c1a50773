#pragma once
// Linear-quadratic minimum-time (LQMT) single-piece trajectories, after Mueller, Hehn & D'Andrea,
// "A computationally efficient motion primitive for quadrocopter trajectory generation" (T-RO 2015),
// here for snap (s = 4, a 7th-order polynomial per axis):
//
//   minimise  J(T) = Σ_axis ∫₀ᵀ (d⁴p/dt⁴)² dt + ρ·T
//   subject to full states (p, v, a, j) fixed at t = 0 and t = T.
//
// For a fixed T the minimiser is the unique 7th-order polynomial meeting the 8 boundary conditions
// (the Euler–Lagrange equation is p⁽⁸⁾ = 0). In normalised time τ = t/T its snap cost is
// T⁻⁷·uᵀHu with u = (p₀, v₀T, a₀T², j₀T³, p₁, v₁T, a₁T², j₁T³) and H a constant 8×8 matrix, so
//   J(T) = ρ·T + Σ_{k=0..6} P_k·T^(k−7)      (closed form, P_k ≥ 0-weighted sums of boundary products)
// and dJ/dT = 0  ⇔  ρ·T⁸ + Σ_k (k−7)·P_k·T^k = 0, a degree-8 polynomial whose positive real roots are
// found from companion-matrix eigenvalues (tn::traj::poly::real_roots) and compared by J.

#include <array>

#include "tn/core/status.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::traj {

struct LqmtOptions {
  /// Time weight ρ [m²/s⁸] (J has units of snap²·s = m²/s⁷). Larger ⇒ faster. With the default a
  /// rest-to-rest move of D metres takes T* = (7·100800·D²/ρ)^(1/8): 20 m in ≈ 6.4 s. (0, 1e12].
  double rho = 100.0;
};

/// J(T) in closed form for one boundary pair.
struct LqmtCost {
  std::array<double, 7> P{};  ///< J(T) = rho·T + Σ_k P[k]·T^(k−7).
  double rho = 0.0;
  double snap_cost(double T) const;  ///< Σ_k P[k]·T^(k−7) [m²/s⁷]
  double operator()(double T) const { return rho * T + snap_cost(T); }
  double derivative(double T) const;  ///< dJ/dT
};

LqmtCost lqmt_cost(const State& from, const State& to, const LqmtOptions& opts = {});

/// The minimum-snap 7th-order piece (kind R3) from `from` to `to` in exactly T seconds.
/// Precondition: T > 0 and finite (otherwise the result has duration T and zero coefficients).
Piece min_snap_fixed_time(const State& from, const State& to, double T);

/// ∫₀ᵀ |snap|² dt of a piece, evaluated exactly from its coefficients [m²/s⁷].
double snap_cost(const Piece& piece);

/// The globally optimal duration T* > 0 (best positive real root of dJ/dT).
/// Fails (kInvalidArgument) on non-finite input or rho ≤ 0, and when the states coincide with zero
/// velocity, acceleration and jerk (J = ρT has its infimum at T → 0).
Expected<double> lqmt_optimal_time(const State& from, const State& to, const LqmtOptions& opts = {});

/// One R3 piece of duration T* (see above).
Expected<Piece> lqmt(const State& from, const State& to, const LqmtOptions& opts = {});

struct KinematicLimits {
  double v_max_mps = 6.0;    ///< Speed limit [m/s], > 0.
  double a_max_mps2 = 20.0;  ///< Acceleration-norm limit [m/s²], > 0.
  double j_max_mps3 = 0.0;   ///< Jerk-norm limit [m/s³]; ≤ 0 means not checked.
};

struct LqmtFeasibleOptions {
  LqmtOptions lqmt;
  double max_time_factor = 100.0;  ///< Give up beyond T = factor·T* [-], > 1.
  double time_tol_s = 1e-4;        ///< Bisection stops when the bracket is this narrow [s], > 0.
};

/// The shortest T ≥ T* (to within time_tol_s, found by growing T geometrically then bisecting the
/// first feasible bracket) for which the piece's exact max |v|, |a| (and |j|) meet `limits`.
/// Fails (kFailed) when no T up to max_time_factor·T* is feasible (e.g. a boundary speed already
/// exceeds v_max), naming the limit.
Expected<Piece> lqmt_feasible(const State& from, const State& to, const KinematicLimits& limits,
                              const LqmtFeasibleOptions& opts = {});

}  // namespace tn::traj
