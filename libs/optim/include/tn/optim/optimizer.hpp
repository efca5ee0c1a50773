#pragma once
// Corridor-constrained MINCO trajectory optimisation (Wang et al. 2022, GCOPTER; paper Sec. III-C and
// IV-C/D): R3 (a point in shrunk polytopes) and SE(3) (the body ellipsoid R(t)·diag(r, r, h) in the
// polytopes, eq. (6)), with velocity, acceleration, jerk, thrust and body-rate limits, minimising
//   J = ρ Σ T_i + w_E ∫‖p⁽⁴⁾‖² + Σ_pieces Σ_samples Δt_k Σ_c w_c φ_μ(g_c(t_k))
// by L-BFGS over unconstrained variables:
//   * durations T_i = T(τ_i), GCOPTER's C² rational map T = (τ²/2 + τ + 1) for τ > 0 and
//     1/(τ²/2 − τ + 1) for τ ≤ 0 (positive, ≈ quadratic growth; better scaled than e^τ);
//   * inner waypoints in a V-representation: q = Σ_j (ξ_j² / ‖ξ‖²) v_j over the vertices v_j of the
//     polytope that must contain it (the overlap P_k ∩ P_{k+1} at a corridor boundary, P_k for a
//     waypoint inside one corridor), so a waypoint can never leave the overlap (GCOPTER style). When
//     that polytope is empty (e.g. an R3 corridor shrunk to nothing) the waypoint is a free R³
//     variable and only the penalties act (the problem is then reported infeasible);
//   * optionally the head and/or tail velocity, acceleration and jerk (free_*_vaj).
// φ_μ is the C² smoothed one-sided L1 penalty: 0 for x ≤ 0, x³/μ² − x⁴/(2μ³) on (0, μ), x − μ/2 beyond.
// Constraints g_c, each in its own unit: corridor faces (n·p − b + margin [m], or for SE(3)
// √(r² − (r² − h²)(n·z_b)²) + n·p − b + margin), ‖v‖ − v_max, ‖a‖ − a_max, ‖j‖ − j_max,
// f − f_max and f_min − f (f = ‖a + g e3‖), ‖ω‖ − ω_max (the norm bounds each body axis too),
// −v·d where a corridor has a progress direction d (no backward motion along a gap's axis), all
// integrated with trapezoidal weights on `samples_per_piece` intervals. All gradients are analytic
// (flatness.hpp for thrust, z_b and ω), pulled back through MINCO in O(M).
//
// Infeasible results: when the dense check (against the true faces b and limits) fails, the weights
// of the violated constraint families are raised (×penalty_escalation_factor) and L-BFGS is
// warm-started, up to max_penalty_escalations times; a still-infeasible result is reported with
// converged = false, feasible = false and the worst violation (e.g. an R3 sphere wider than the gap).
// Initial guess: waypoints at overlap vertex centroids (linearly interpolated inside a corridor),
// durations from distance / (initial_speed_fraction·v_max), rescaled by the common factor that
// balances time and snap energy. Tight gaps: give the gap corridor two pieces
// (pieces_per_corridor = {1, 2, 1}): one piece must hold the whole roll-in/roll-out otherwise.
//
// Allocation: `TrajectoryOptimizer::setup` allocates; `cost()` (one cost+gradient evaluation) does
// not. `optimize()` is the one-shot convenience wrapper.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "tn/core/config.hpp"
#include "tn/core/fields.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/optim/lbfgs.hpp"
#include "tn/optim/minco.hpp"
#include "tn/optim/polytope.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::optim {

struct OptimProblem {
  traj::State head;                             ///< Start state (p fixed; v, a, j fixed unless free_head_vaj).
  traj::State tail;                             ///< End state (p fixed; v, a, j fixed unless free_tail_vaj).
  bool free_head_vaj = false;                   ///< v, a, j at the head become variables (initial guess: head.v/a/j).
  bool free_tail_vaj = false;                   ///< v, a, j at the tail become variables (initial guess: tail.v/a/j).
  std::vector<Polytope> corridors;              ///< In flight order; consecutive ones must overlap. Rows any norm.
  std::vector<int> pieces_per_corridor;         ///< Empty: OptimOptions::default_pieces_per_corridor each.
  traj::PieceKind kind = traj::PieceKind::kR3;  ///< kR3: p(t) ∈ P (caller shrank P by r); kSE3: eq. (6).
  /// Optional, one entry per corridor: the constraint kind of that corridor's pieces (a joint problem
  /// of R3 corridors in the sphere's C-space and SE(3) corridors in work space). Empty: `kind` for all.
  std::vector<traj::PieceKind> corridor_kinds;
  /// Optional, one entry per corridor: a unit direction d along which that corridor's pieces may not
  /// move backwards (v·d ≥ 0, the "progress" constraint: no wind-up loop along a gap's axis); a zero
  /// vector means none. Empty: none anywhere.
  std::vector<Eigen::Vector3d> corridor_progress;
  double radius = 0.25;                ///< r: body ellipsoid half-axes in the rotor plane [m] (kSE3).
  double half_height = 0.08;           ///< h: body ellipsoid half-axis along z_b [m] (kSE3), ≤ r.
  double v_max = 6.0;                  ///< Speed limit [m/s], > 0.
  double a_max = 20.0;                 ///< Acceleration-norm limit [m/s²], > 0.
  double j_max = 100.0;                ///< Jerk-norm limit [m/s³], > 0.
  double thrust_min = 0.5 * kGravity;  ///< Collective thrust per unit mass [m/s²], ≥ 0.
  double thrust_max = 3.0 * kGravity;  ///< [m/s²], > thrust_min.
  /// Largest angle of the thrust axis a + g e3 from the vertical [rad], (0, π/2); penalised with
  /// the thrust (cos(tilt_max)·|a + g e3| − (a + g e3)_z ≤ 0, in m/s²).
  double tilt_max = 75.0 * 3.14159265358979323846 / 180.0;
  double body_rate_max = 8.0;          ///< Bound on ‖ω‖ [rad/s], > 0.
  Eigen::Matrix3Xd initial_waypoints;  ///< Optional, 3 × (M − 1) inner waypoints; empty: overlap centroids.
  Eigen::VectorXd initial_durations;   ///< Optional, M durations [s] > 0; empty: from distances and v_max.

  /// Copies body shape and limits from the vehicle configuration.
  void set_vehicle(const VehicleConfig& v);
};

struct OptimOptions {
  // --- cost weights (all ≥ 0)
  double weight_time = 4096.0;       ///< ρ, per second of duration [1/s].
  double weight_energy = 1.0;        ///< Per m²/s⁷ of ∫‖snap‖².
  double weight_corridor = 1e5;      ///< Per m·s of corridor violation.
  double weight_velocity = 1e4;      ///< Per (m/s)·s.
  double weight_acceleration = 1e4;  ///< Per (m/s²)·s.
  double weight_jerk = 1e3;          ///< Per (m/s³)·s.
  double weight_thrust = 1e4;        ///< Per (m/s²)·s.
  double weight_body_rate = 1e4;
  double weight_progress = 1e4;  ///< Per (m/s)·s of backward speed along a progress direction.
  /// Free end states (free_head_vaj / free_tail_vaj) are pulled towards the guess:
  /// weight_free_end·|v − v_guess|² + weight_free_end_acc·|a|² + weight_free_end_jerk·|j|².
  double weight_free_end = 100.0;     ///< Per (m/s)².
  double weight_free_end_acc = 10.0;  ///< Per (m/s²)².
  double weight_free_end_jerk = 1.0;  ///< Per (m/s³)².
  // --- penalty shape and integration
  int samples_per_piece = 16;       ///< Trapezoid intervals per piece, [2, 256].
  double corridor_margin_m = 0.02;  ///< Safety margin: faces are b − margin [m], [0, 1].
  double penalty_smoothing = 1e-2;  ///< μ of φ_μ, in each constraint's unit, (0, 1].
  /// The limit penalties aim this much inside every limit [-], [0, 0.5) (thrust_min: outside): a
  /// limit touched between two penalty samples then stays within the acceptance check.
  double limit_margin_rel = 0.0;
  double yaw_rate_epsilon_mps = 0.3;  ///< ε of the regularised yaw rate [m/s], (0, 10].
  /// Limit the full ‖ω‖ including the tangent heading's yaw rate (true), or only the tilt rate
  /// ‖ż_b‖ (false, default: matches the verifier; the body is symmetric about z_b).
  bool body_rate_includes_yaw = false;
  /// Penalties integrated over time (∫ φ dt, GCOPTER) or summed per sample (Σ φ / K per piece).
  /// Per sample, a violated piece cannot be made cheaper by shortening it.
  bool penalties_per_time = true;
  int default_pieces_per_corridor = 1;  ///< When OptimProblem::pieces_per_corridor is empty, [1, 8].
  double initial_speed_fraction = 0.5;  ///< Initial durations: distance / (fraction · v_max), (0, 1].
  // --- L-BFGS
  int lbfgs_memory = 16;                  ///< [1, 64].
  int max_iterations = 400;               ///< [1, 100000].
  double gradient_tolerance = 1e-6;       ///< Relative ∞-norm, [0, 1).
  double relative_cost_tolerance = 1e-4;  ///< Relative decrease over 3 iterations, [0, 1).
  int max_linesearch = 60;                ///< [1, 200].
  /// Wall-time limit of one solve (all escalation rounds) [s]; 0: none. Not a config key: callers
  /// set it from their deadline (the planner's timeout_s).
  double max_solve_time_s = 0.0;
  // --- penalty continuation: when the result is infeasible, the weights of the violated families are
  // multiplied by the factor and L-BFGS is warm-started again, at most this many times.
  int max_penalty_escalations = 2;        ///< [0, 10].
  double penalty_escalation_factor = 10;  ///< [1, 1000].
  // --- feasibility verdict (on a dense resampling, against the true faces b and limits)
  int check_samples_per_piece = 64;    ///< [2, 4096].
  double corridor_tolerance_m = 1e-3;  ///< Largest accepted face violation [m], [0, 1].
  double limit_tolerance_rel = 0.02;   ///< Largest accepted limit violation, relative to the limit, [0, 1].

  /// The one list of config keys, bounds, units and descriptions (tn/core/fields.hpp): load(),
  /// validate() and `tn config show planner` are derived from it. Any subset of the keys may be
  /// given; a missing key keeps its default.
  template <typename Fields>
  void fields(Fields& f) {
    const Range nonneg = Range::Closed(0, 1e12);
    f("weights.time", weight_time, nonneg, "1/s", "time weight rho, per second of duration");
    f("weights.energy", weight_energy, nonneg, "", "per m^2/s^7 of the integral of |snap|^2");
    f("weights.corridor", weight_corridor, nonneg, "", "per m*s of corridor violation");
    f("weights.velocity", weight_velocity, nonneg, "", "per (m/s)*s of velocity-limit violation");
    f("weights.acceleration", weight_acceleration, nonneg, "", "per (m/s^2)*s of acceleration-limit violation");
    f("weights.jerk", weight_jerk, nonneg, "", "per (m/s^3)*s of jerk-limit violation");
    f("weights.thrust", weight_thrust, nonneg, "", "per (m/s^2)*s of thrust-limit violation");
    f("weights.body_rate", weight_body_rate, nonneg, "", "per (rad/s)*s of body-rate-limit violation");
    f("weights.progress", weight_progress, nonneg, "", "per (m/s)*s of backward speed along a progress direction");
    f("body_rate_includes_yaw", body_rate_includes_yaw,
      "limit the full body rate including the tangent heading's yaw rate (false: only the tilt rate, as the "
      "verifier)");
    f("weights.free_end", weight_free_end, nonneg, "1/(m/s)^2", "pull of a free end velocity towards its guess");
    f("weights.free_end_acc", weight_free_end_acc, nonneg, "1/(m/s^2)^2", "pull of a free end acceleration to 0");
    f("weights.free_end_jerk", weight_free_end_jerk, nonneg, "1/(m/s^3)^2", "pull of a free end jerk to 0");
    f("penalties_per_time", penalties_per_time,
      "penalties integrated over time (GCOPTER) rather than summed per sample");
    f("samples_per_piece", samples_per_piece, Range::Closed(2, 256), "", "trapezoid intervals per piece");
    f("corridor_margin", corridor_margin_m, Range::Closed(0, 1), "m", "safety margin: faces are b - margin");
    f("penalty_smoothing", penalty_smoothing, Range::OpenClosed(0, 1), "",
      "mu of the smoothed penalty, in each constraint's unit");
    f("yaw_rate_epsilon", yaw_rate_epsilon_mps, Range::OpenClosed(0, 10), "m/s", "epsilon of the regularised yaw rate");
    f("default_pieces_per_corridor", default_pieces_per_corridor, Range::Closed(1, 8), "",
      "pieces per corridor when the problem does not say");
    f("initial_speed_fraction", initial_speed_fraction, Range::OpenClosed(0, 1), "",
      "initial durations: distance / (fraction * v_max)");
    f("lbfgs.memory", lbfgs_memory, Range::Closed(1, 64), "", "L-BFGS memory");
    f("lbfgs.max_iterations", max_iterations, Range::Closed(1, 100000), "", "L-BFGS iteration cap");
    f("lbfgs.gradient_tolerance", gradient_tolerance, Range::ClosedOpen(0, 1), "", "relative infinity-norm");
    f("lbfgs.relative_cost_tolerance", relative_cost_tolerance, Range::ClosedOpen(0, 1), "",
      "relative decrease over 3 iterations");
    f("lbfgs.max_linesearch", max_linesearch, Range::Closed(1, 200), "", "line-search steps per iteration");
    f("max_penalty_escalations", max_penalty_escalations, Range::Closed(0, 10), "",
      "warm restarts with the violated families' weights multiplied");
    f("penalty_escalation_factor", penalty_escalation_factor, Range::Closed(1, 1000), "", "factor of each escalation");
    f("check.samples_per_piece", check_samples_per_piece, Range::Closed(2, 4096), "",
      "dense resampling of the feasibility verdict");
    f("check.corridor_tolerance", corridor_tolerance_m, Range::Closed(0, 1), "m", "largest accepted face violation");
    f("check.limit_tolerance_rel", limit_tolerance_rel, Range::Closed(0, 1), "",
      "largest accepted limit violation, relative to the limit");
    f("limit_margin_rel", limit_margin_rel, Range::ClosedOpen(0, 0.5), "",
      "the limit penalties aim this much inside every limit");
  }
  /// Reads the keys of `fields` present in `node`, then validate().
  Status load(const ConfigNode& node);
  /// Checks every bound of `fields` and max_solve_time_s (not a key).
  Status validate() const;
};

/// The weighted parts of the cost J.
struct CostTerms {
  double time = 0, energy = 0, corridor = 0, velocity = 0, acceleration = 0, jerk = 0, thrust = 0, body_rate = 0,
         progress = 0;
  std::string to_string() const;
};

struct OptimSummary {
  bool converged = false;  ///< L-BFGS met a tolerance AND the result is feasible (below).
  /// Worst violation within the tolerances on the dense check. A caller that needs safety rather than
  /// optimality (e.g. after a benign line-search failure) may accept a feasible result.
  bool feasible = false;
  int iterations = 0;   ///< L-BFGS iterations (all rounds).
  int escalations = 0;  ///< Penalty-escalation rounds used.
  int evaluations = 0;  ///< Cost+gradient evaluations.
  double initial_cost = 0.0;
  double final_cost = 0.0;  ///< With the (possibly escalated) weights of the last round.
  CostTerms initial_terms, final_terms;
  double worst_violation = 0.0;  ///< Max over dense samples of all violations, each in its unit (0 if none).
  std::string worst_constraint;  ///< Which one: "corridor[2] (piece 3)", "velocity", ... or "none".
  int worst_piece = -1;          ///< The piece of the worst violation (-1: none).
  double duration = 0.0;         ///< Total trajectory duration [s].
  double solve_time_ms = 0.0;    ///< Wall time of setup + solve [ms] (Stopwatch).
  double setup_time_ms = 0.0;    ///< Of which setup (vertex enumeration, initial guess) [ms] (optimize() only).
  std::string stop_reason;       ///< Why L-BFGS stopped, plus the feasibility verdict.
  std::string brief() const;     ///< One line, Ceres style.
};

struct OptimResult {
  Status status;          ///< Not OK only for malformed input (then traj is empty).
  traj::Trajectory traj;  ///< All pieces of kind OptimProblem::kind.
  OptimSummary summary;
};

/// One-shot: setup + solve.
OptimResult optimize(const OptimProblem& problem, const OptimOptions& options = {});

/// Reusable optimiser: `setup` allocates the workspace (vertex enumeration, MINCO, L-BFGS); `solve`
/// runs from the initial guess. The cost function is public for gradient tests and benchmarks.
class TrajectoryOptimizer {
 public:
  TrajectoryOptimizer();
  ~TrajectoryOptimizer();
  TrajectoryOptimizer(const TrajectoryOptimizer&) = delete;
  TrajectoryOptimizer& operator=(const TrajectoryOptimizer&) = delete;

  Status setup(const OptimProblem& problem, const OptimOptions& options);
  OptimResult solve();

  /// Dimension of the variable vector x.
  int dimension() const;
  /// The initial guess as a variable vector.
  const Eigen::VectorXd& initial_x() const;
  /// J(x) and ∂J/∂x (no allocation).
  double cost(const Eigen::VectorXd& x, Eigen::VectorXd& grad);
  /// The parts of the cost at the last `cost` call.
  CostTerms last_terms() const;
  /// Trajectory of a variable vector.
  traj::Trajectory trajectory(const Eigen::VectorXd& x);
  /// Worst violation of a trajectory against the problem's true constraints (dense sampling).
  double worst_violation(const traj::Trajectory& t, std::string* which = nullptr) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace tn::optim
