#pragma once
// MINCO for s = 4 (Wang et al. 2022, "Geometrically constrained trajectory optimization for
// multicopters", Sec. IV): the minimum-snap trajectory class. M pieces of degree 7, continuous up to
// the 6th derivative at inner waypoints (the optimality conditions of min ∫‖p⁽⁴⁾‖²), with fixed
// head and tail position, velocity, acceleration and jerk. The map (q, T) ↦ c is a banded linear
// system M(T) c = b(q, head, tail) solved in O(M); `propagate_gradient` pulls ∂J/∂c, ∂J/∂T back to
// the waypoints, the durations and the boundary derivatives, also in O(M) (one transposed solve).
//
// Coefficient layout: `coeffs()` is 8M × 3, row 8i + k multiplies t^k of piece i (local time).
// Typical use:
//   Minco m; m.set_conditions(head, tail, M);
//   m.set_parameters(q, T);            // q: 3 × (M − 1) inner waypoints, T: M durations > 0
//   J = f(m.coeffs(), T); m.propagate_gradient(dJdc, dJdT, g);
// No heap allocation after `set_conditions` for a fixed M.

#include <Eigen/Core>

#include "tn/core/status.hpp"
#include "tn/optim/banded.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::optim {

/// Gradients of a cost J(c(q, T, head, tail), T) with respect to MINCO's parameters.
struct MincoGradient {
  Eigen::Matrix3Xd inner;            ///< ∂J/∂q, 3 × (M − 1).
  Eigen::VectorXd T;                 ///< Total ∂J/∂T (explicit part + through c), M.
  Eigen::Matrix<double, 3, 4> head;  ///< ∂J/∂(p, v, a, j) of the head state, one column each.
  Eigen::Matrix<double, 3, 4> tail;  ///< ∂J/∂(p, v, a, j) of the tail state, one column each.
};

class Minco {
 public:
  static constexpr int kS = 4;
  static constexpr int kDim = 2 * kS;  ///< Coefficients per piece and axis (8).

  /// Fixes the boundary states and the number of pieces (≥ 1); allocates all workspace.
  Status set_conditions(const traj::State& head, const traj::State& tail, int pieces);
  /// Updates boundary states without reallocating (e.g. when v, a, j are free variables).
  void set_head(const traj::State& head) { head_ = head; }
  void set_tail(const traj::State& tail) { tail_ = tail; }
  const traj::State& head() const { return head_; }
  const traj::State& tail() const { return tail_; }

  /// Solves for the coefficients. `inner` is 3 × (M − 1), `durations` has M entries, all > 0.
  /// Fails (InvalidArgument) on wrong sizes or non-positive/non-finite durations.
  Status set_parameters(const Eigen::Matrix3Xd& inner, const Eigen::VectorXd& durations);

  int pieces() const { return pieces_; }
  const Eigen::Matrix<double, Eigen::Dynamic, 3>& coeffs() const { return c_; }
  const Eigen::VectorXd& durations() const { return T_; }

  /// The pieces as a trajectory (allocates).
  traj::Trajectory trajectory(traj::PieceKind kind = traj::PieceKind::kR3) const;

  /// Σ_i ∫₀^{T_i} ‖p_i⁽⁴⁾(t)‖² dt  [m²/s⁷].
  double energy() const;
  /// Adds weight · ∂E/∂c (8M × 3) and weight · ∂E/∂T (explicit, M) to the given accumulators.
  void add_energy_gradient(double weight, Eigen::Matrix<double, Eigen::Dynamic, 3>& grad_c,
                           Eigen::VectorXd& grad_T) const;

  /// From ∂J/∂c (8M × 3) and the explicit ∂J/∂T (M) to the gradients w.r.t. the inner waypoints,
  /// the durations (total), and the head and tail states. Call after `set_parameters`.
  void propagate_gradient(const Eigen::Matrix<double, Eigen::Dynamic, 3>& grad_c, const Eigen::VectorXd& grad_T,
                          MincoGradient& out) const;

 private:
  int pieces_ = 0;
  traj::State head_, tail_;
  Eigen::VectorXd T_;
  BandedMatrix A_;                                        // factorised M(T)
  Eigen::Matrix<double, Eigen::Dynamic, 3> c_;            // solution = coefficients
  mutable Eigen::Matrix<double, Eigen::Dynamic, 3> adj_;  // workspace: M⁻ᵀ ∂J/∂c
};

}  // namespace tn::optim
