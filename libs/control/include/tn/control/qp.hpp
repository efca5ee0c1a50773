#pragma once
// A small dense convex QP solver for the MPC (no OSQP/qpOASES/acados on Debian 12):
//
//   minimise ½ xᵀHx + gᵀx   subject to   lb ≤ x ≤ ub   [and optionally  lA ≤ A x ≤ uA]
//
// Method (box constraints): projected Newton in the style of Bertsekas (1982), "Projected Newton
// methods for optimization problems with simple constraints", as popularised for control by Tassa,
// Mansard & Todorov (ICRA 2014, control-limited DDP). Each iteration
//   1. computes the gradient z = Hx + g and splits the variables into *clamped* ones (at a bound
//      with the gradient pushing outwards, or fixed lb = ub) and *free* ones;
//   2. stops when the free part of the gradient is below tolerance (then the KKT conditions hold:
//      the clamped variables' gradients are the bound multipliers, with the right sign by
//      construction);
//   3. takes the Newton step on the free subspace, −H_ff⁻¹ z_f (Cholesky of H_ff, refactored only
//      when the free set changed), projected onto the box along the arc x(α) = clamp(x + α d),
//      with an Armijo back-tracking on α.
// Why this method for 40–80 variables with active bounds (the condensed MPC):
//   * many bounds may enter or leave the active set in ONE iteration (unlike a primal active-set
//     method, which changes one constraint per iteration and needs ~n iterations from a cold start);
//   * once the active set is identified the Newton step is exact, so the answer is exact to
//     round-off (unlike ADMM/first-order methods, which converge linearly to a tolerance);
//   * warm-started from the shifted previous MPC solution it typically stops after 1–3 iterations;
//   * every step is a descent step of a strictly convex function, so it cannot cycle; should the
//     Newton direction fail (a semi-definite H_ff), a steepest-descent step with the exact step
//     length is taken instead.
// General inequalities lA ≤ A x ≤ uA are handled by an augmented Lagrangian (method of
// multipliers, Hestenes/Powell/Rockafellar) on the split A x − s = 0 with the slack s boxed in
// [lA, uA]: each outer iteration is one box QP in (x, s) solved by the method above (warm-started),
// followed by λ ← λ + ρ(Ax − s) and ρ growth when the residual does not shrink fast enough.
//
// Memory: all work arrays are allocated by the constructor / reserve(); solve() performs no heap
// allocation for problems up to the reserved sizes (larger ones grow the workspace once).
//
// Multiplier convention: the bound multiplier y_i = z_i (= (Hx + g)_i) at a clamped variable,
// 0 at a free one; y_i > 0 means the lower bound is active, y_i < 0 the upper one. Stationarity is
// Hx + g − y + Aᵀλ_A = 0 (λ_A > 0 pushes towards smaller Ax, i.e. the upper side is active).

#include <Eigen/Core>
#include <vector>

namespace tn::control {

enum class QpStatus {
  kSolved,         ///< KKT conditions met to tolerance.
  kMaxIterations,  ///< Iteration limit hit; x is feasible for the box and the best found.
  kInfeasible,     ///< Some lb_i > ub_i (or lA_j > uA_j): nothing is solved, x is untouched.
  kNonConvex,      ///< H_ff is not positive definite and no descent direction was found.
  kInvalidInput,   ///< Dimension mismatch or non-finite data: x is untouched.
};
const char* to_string(QpStatus s);

struct QpOptions {
  int max_iterations = 100;        ///< Projected-Newton iterations per box QP, [1, 10000].
  double stationarity_tol = 1e-9;  ///< ‖free gradient‖∞ ≤ tol·(1 + ‖g‖∞) stops [-], (0, 1).
  double armijo = 1e-4;            ///< Sufficient-decrease fraction of the line search [-], (0, 0.5).
  int max_line_search = 40;        ///< Back-tracking halvings per iteration, [1, 60].
  // --- general constraints (augmented Lagrangian) only
  double al_rho = 1e3;          ///< Initial penalty ρ [1/units of A x]², (0, 1e8].
  double al_rho_max = 1e8;      ///< Cap on ρ, ≥ al_rho.
  double al_primal_tol = 1e-8;  ///< ‖Ax − s‖∞ ≤ tol stops the outer loop [units of A x], > 0.
  int al_max_outer = 60;        ///< Outer (multiplier) iterations, [1, 1000].
};

struct QpResult {
  QpStatus status = QpStatus::kInvalidInput;
  int iterations = 0;        ///< Projected-Newton iterations in total (all outer iterations).
  int outer_iterations = 0;  ///< Augmented-Lagrangian iterations (0 for a box-only QP).
  int factorizations = 0;    ///< Cholesky factorisations performed.
  double objective = 0.0;    ///< ½xᵀHx + gᵀx at the returned x.
  // KKT residuals at the returned x (∞-norms), computed from the original problem data:
  double stationarity = 0.0;     ///< ‖Hx + g − y + Aᵀλ‖∞.
  double primal_residual = 0.0;  ///< Largest bound / constraint violation.
  double complementarity = 0.0;  ///< max_i |y_i|·(distance of x_i to the bound y_i claims), same for A.
  double dual_sign = 0.0;        ///< Largest multiplier of the wrong sign (0 by construction).
  const char* message = "";      ///< Static text saying why it stopped.
};

/// Dense solver with a preallocated workspace. Not thread-safe (one per thread).
class QpSolver {
 public:
  QpSolver() = default;
  /// Reserves the workspace for n variables and m general constraints (allocates).
  explicit QpSolver(int n, int m = 0, const QpOptions& options = {}) : options_(options) { reserve(n, m); }
  void reserve(int n, int m = 0);
  QpOptions& options() { return options_; }
  const QpOptions& options() const { return options_; }

  /// Box-constrained QP. `x` holds the warm start on entry (projected onto the box; if its size is
  /// not n it is replaced by the box-clamped zero, which allocates) and the solution on exit.
  /// H must be symmetric positive definite on the free subspace (semi-definite is handled with
  /// steepest-descent steps but may hit the iteration limit).
  QpResult solve(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                 const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                 Eigen::VectorXd& x);

  /// With general inequalities lA ≤ A x ≤ uA (A is m×n; use ±∞ for one-sided rows).
  QpResult solve(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                 const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                 const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& lA,
                 const Eigen::Ref<const Eigen::VectorXd>& uA, Eigen::VectorXd& x);

  /// Bound multipliers y of the last solve (size n; sign convention above).
  const Eigen::VectorXd& bound_multipliers() const { return y_; }
  /// Multipliers λ of the general constraints of the last solve (size m; > 0: upper side active).
  const Eigen::VectorXd& constraint_multipliers() const { return lambda_; }

 private:
  // The box solver on the leading `n` entries of the workspace (H given explicitly).
  QpResult solve_box(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                     const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                     Eigen::Ref<Eigen::VectorXd> x, double g_scale);
  void box_residuals(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                     const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                     const Eigen::Ref<const Eigen::VectorXd>& x, QpResult& r);

  QpOptions options_;
  int n_cap_ = 0, m_cap_ = 0;
  Eigen::MatrixXd L_;  // Cholesky factor of H_ff (packed in the top-left corner)
  Eigen::VectorXd grad_, dir_, xtrial_, rhs_, hd_, y_, lambda_;
  std::vector<int> free_, free_prev_;
  // augmented-Lagrangian workspace: w = (x, s)
  Eigen::MatrixXd Haug_;
  Eigen::VectorXd gaug_, lbaug_, ubaug_, waug_, Ax_;
};

}  // namespace tn::control
