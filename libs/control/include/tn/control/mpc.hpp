#pragma once
// On-manifold linear MPC trajectory tracker, in the spirit of Lu, Ren, Zhang, Kong et al., "On-manifold
// model predictive control for trajectory tracking on robotic systems" (IEEE TIE 2022 / arXiv 2021),
// for a quadrotor commanded with collective thrust and body rates.
//
// Model (world ENU, body FLU, per unit mass):
//   ṗ = v,   v̇ = R e3 T − g e3 − k_d v,   Ṙ = R [ω]×,   Ṫ = (T_c − T)/τ      (first-order motor lag)
//   ω̇ = (ω_c − ω)/τ_ω    (the flight controller's body-rate loop, first order; model.rate_lag)
// inputs u = (T_c, ω_c): commanded collective thrust [m/s²] and body rates [rad/s]. Without the
// rate lag the body rates are the inputs themselves (ω = ω_c).
//
// Reference: at every horizon step t_k = now + k·dt the trajectory's flat outputs give, through the
// differential-flatness map (tn::traj::flat_to_attitude, with the drag folded into the acceleration,
// f = a + k_d v + g e3, so the feed-forward is exact for linear drag), the reference attitude R_r,
// thrust T_r, thrust rate Ṫ_r = z_b·(j + k_d a) and body rates ω_r. The commanded-thrust reference
// is T_c,r = T_r + τ Ṫ_r (the lead that makes the lagged thrust equal T_r); likewise the commanded
// rates ω_c,r = ω_r + τ_ω ω̇_r (ω̇_r by differences along the horizon).
//
// Error state (13): x = (δp, δv, δθ, δT, δω) with δp = p − p_r, δv = v − v_r, R = R_r·Exp(δθ)
// (error on the manifold, δθ = Log(R_rᵀR) in body axes), δT = T − T_r, δω = ω − ω_r; input error
// δu = u − u_r. Linearised about the reference (which satisfies the nonlinear model exactly, so
// x = 0 is its equilibrium):
//   δṗ = δv
//   δv̇ = −T_r R_r [e3]× δθ + R_r e3 δT − k_d δv
//   δθ̇ = −[ω_r]× δθ + δω                 (δω = δω_c without the rate lag; δω then stays 0)
//   δṪ = (δT_c − δT)/τ
//   δω̇ = (δω_c − δω)/τ_ω
// discretised per step (3rd-order Taylor of the transition matrix) → an LTV model x_{k+1} = A_k x_k +
// B_k δu_k. The horizon cost Σ_{k=1..N} x_kᵀ Q x_k (Q_N = terminal_factor·Q) + Σ_{k<N} δu_kᵀ R δu_k is
// condensed into a 4N-variable box QP (input bounds T_c ∈ [thrust_min, thrust_max], |ω_i| ≤
// body_rate_max) solved with tn::control::QpSolver, warm-started from the previous solution shifted
// by the elapsed time. The first input is the command.
//
// Thrust state: the lagged thrust T is not measured; the controller keeps its own estimate by
// running the lag model on its own commands (or takes VehicleState::thrust_mps2 when finite). The
// first compute() after reset() assumes T = T_r. Body rates: VehicleState::w (the gyro) when
// finite, else the controller's own estimate (the rate-loop model run on its commands).
// Why the rate lag: the SITL's torque loop (and a real flight controller's) follows a rate command
// with a lag of tens of ms; an MPC that takes its rate commands as the rates themselves keeps
// commanding a rotation it believes is not happening yet and overshoots large attitude changes
// (+15° at a 55° tilt in the restart tests).
//
// Memory: create() allocates everything; compute() does not allocate. set_reference() copies the
// trajectory (no allocation if it has no more pieces than any trajectory set before).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <vector>

#include "tn/control/qp.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::control {

enum class YawMode {
  kTangent,   ///< Face the horizontal velocity (hold the heading below yaw_v_min_mps).
  kConstant,  ///< Keep the yaw given to set_reference().
};

struct MpcOptions {
  int horizon = 20;    ///< N, prediction steps [-], [5, 100].
  double dt_s = 0.02;  ///< Step length [s], [0.005, 0.05]; horizon N·dt (default 0.4 s).
  // --- weights (state error: per axis; attitude in body axes roll, pitch, yaw)
  Eigen::Vector3d w_position{400.0, 400.0, 500.0};  ///< On δp [1/m²], each ≥ 0.
  Eigen::Vector3d w_velocity{20.0, 20.0, 20.0};     ///< On δv [s²/m²], each ≥ 0.
  Eigen::Vector3d w_attitude{10.0, 10.0, 5.0};      ///< On δθ [1/rad²], each ≥ 0.
  double w_thrust = 0.05;                           ///< On δT_c [s⁴/m²], > 0.
  Eigen::Vector3d w_body_rate{0.1, 0.1, 0.1};       ///< On δω [s²/rad²], each > 0.
  double terminal_factor = 4.0;                     ///< Q_N = factor·Q [-], [0, 1000].
  // --- robustness: the linear model is only valid near the reference; a large error would make it
  // demand tilts far beyond where R·e3 is linear (the vehicle flips). The error fed to the QP is
  // therefore scaled to these norms (the vehicle then flies back at a bounded pace).
  double max_position_error_m = 1.0;    ///< Cap on |δp| [m], (0, 100]; large = off.
  double max_velocity_error_mps = 3.0;  ///< Cap on |δv| [m/s], (0, 100]; large = off.
  /// Cap on |δθ| [rad], (0, π]; π = off. Far off the reference attitude the linear model (thrust
  /// direction linear in δθ, no loss of lift) is wrong: a braking vehicle found pitched 70° past
  /// its reference dived under it; capped, it is rotated back at a bounded pace.
  double max_attitude_error_rad = M_PI;
  /// The reference's thrust direction is kept within this angle of the vertical [rad], (0, π/2):
  /// a reference no vehicle can fly (falling faster than g, tilting past it) would otherwise ask
  /// for an inverted attitude (an infeasible vertical plan made the MPC roll over). 80°: above
  /// the vehicle's limits.tilt_max (plans stay within it; the tracker refuses a smaller cap).
  double max_reference_tilt_rad = 80.0 * M_PI / 180.0;
  // --- model
  bool model_thrust_lag = true;  ///< Include Ṫ = (T_c − T)/τ (τ from the vehicle, floored at 1 ms).
  bool model_drag = true;        ///< Include the vehicle's linear drag in the model and feed-forward.
  /// Time constant of the flight controller's body-rate loop τ_ω [s], [0, 0.5]; 0 = rates are
  /// the inputs (no lag). The SITL torque loop: 1/rate_gain = 0.05 s.
  double rate_time_constant_s = 0.0;
  // --- reference yaw
  YawMode yaw_mode = YawMode::kTangent;
  double yaw_v_min_mps = 0.3;  ///< Tangent yaw only where |v_xy| ≥ this [m/s], (0, 10].
  // --- solver
  int qp_max_iterations = 50;  ///< Projected-Newton iterations per cycle, [1, 1000].

  /// Keys (all optional): horizon, dt [s], weights.{position, velocity, attitude} ([x, y, z]),
  /// weights.thrust, weights.body_rate ([x, y, z]), weights.terminal_factor, model.thrust_lag (bool),
  /// model.drag (bool), model.rate_time_constant [s], limits.position_error [m], limits.velocity_error [m/s],
  /// limits.attitude_error [deg], limits.reference_tilt [deg], yaw.mode ("tangent" | "constant"),
  /// yaw.v_min [m/s], qp.max_iterations.
  Status load(const ConfigNode& node);
  Status validate() const;
};

/// The measured vehicle state given to compute().
struct VehicleState {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();                    ///< Position [m], world.
  Eigen::Vector3d v = Eigen::Vector3d::Zero();                    ///< Velocity [m/s], world.
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();          ///< Body → world (w, x, y, z).
  double thrust_mps2 = std::numeric_limits<double>::quiet_NaN();  ///< Actual thrust if known.
  /// Body rates (gyro), FLU [rad/s]; NaN = unknown (the controller's estimate is used).
  Eigen::Vector3d w = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
};

/// Reference quantities at one instant (the feed-forward).
struct ReferencePoint {
  Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  double thrust = kGravity;                                 ///< T_r [m/s²].
  double thrust_cmd = kGravity;                             ///< T_c,r = T_r + τṪ_r [m/s²].
  Eigen::Vector3d body_rate = Eigen::Vector3d::Zero();      ///< ω_r [rad/s].
  Eigen::Vector3d body_rate_cmd = Eigen::Vector3d::Zero();  ///< ω_c,r = ω_r + τ_ω ω̇_r [rad/s] (set by compute()).
  double yaw = 0.0;
};

struct MpcCommand {
  bool valid = false;                                          ///< False without a reference (then thrust = g, ω = 0).
  double thrust_mps2 = kGravity;                               ///< Commanded collective thrust per unit mass [m/s²].
  Eigen::Vector3d body_rate_radps = Eigen::Vector3d::Zero();   ///< Commanded body rates, FLU [rad/s].
  ReferencePoint reference;                                    ///< The reference at `now`.
  Eigen::Vector3d position_error_m = Eigen::Vector3d::Zero();  ///< p − p_r.
  Eigen::Vector3d attitude_error_rad = Eigen::Vector3d::Zero();  ///< Log(R_rᵀR).
  QpResult qp;                                                   ///< The QP's summary.
};

class Mpc {
 public:
  /// Validates the options (the message names the field) and allocates the workspace.
  static Expected<Mpc> create(const VehicleConfig& vehicle, const MpcOptions& options = {});

  /// Tracks `traj` whose time 0 is `t_start`. Before t_start the reference is the start state;
  /// after its end it is the end position at rest. `yaw` is the heading used where the tangent is
  /// undefined (and always, in YawMode::kConstant) [rad]. Keeps the warm start (the reference is
  /// expected to be continuous with the previous one); call reset() otherwise.
  void set_reference(const traj::Trajectory& traj, TimeNs t_start, double yaw);
  bool has_reference() const { return has_ref_; }
  void clear_reference() {
    has_ref_ = false;
    has_join_ = false;
  }
  /// Joins the reference (join.hpp): from `t_begin` on the reference is traj(t) + error(t − t_begin)
  /// until the error piece ends (flat outputs added: p, v, a, j), then traj itself. Cleared by
  /// set_reference(). No heap allocation.
  void set_join(const traj::Piece& error, TimeNs t_begin);
  /// The reference at t is still on the join (not yet the trajectory itself).
  bool joining(TimeNs t) const { return has_ref_ && has_join_ && ns_to_s(t - t_start_) < join_end_s_; }
  const traj::Trajectory& trajectory() const { return traj_; }
  TimeNs trajectory_start() const { return t_start_; }
  /// The reference trajectory's own state (without a join) at global time t (clamped to it).
  traj::State trajectory_state(TimeNs t) const;
  /// The thrust the controller believes the vehicle produces (its lag model run on its commands;
  /// the reference thrust before the first cycle) [m/s²].
  double thrust_estimate() const { return thrust_est_; }

  /// One control cycle at time `now` (monotonic across calls). No heap allocation.
  MpcCommand compute(const VehicleState& state, TimeNs now);

  /// Forgets the warm start and the thrust estimate.
  void reset();

  /// The reference the controller uses at global time t (for logging and tests).
  ReferencePoint reference_at(TimeNs t) const;

  const MpcOptions& options() const { return opts_; }
  const VehicleConfig& vehicle() const { return vehicle_; }
  /// Predicted position error sequence of the last solve (N+1 entries incl. now).
  const std::vector<Eigen::Vector3d>& predicted_position_error() const { return pred_dp_; }

 private:
  Mpc(const VehicleConfig& vehicle, const MpcOptions& options);
  ReferencePoint eval_reference(double t_local, double& yaw_hold) const;

  static constexpr int kNx = 13, kNu = 4;
  using MatX = Eigen::Matrix<double, kNx, kNx>;
  using MatXU = Eigen::Matrix<double, kNx, kNu>;
  using VecX = Eigen::Matrix<double, kNx, 1>;

  VehicleConfig vehicle_;
  MpcOptions opts_;
  double tau_ = 0.03, drag_ = 0.0, tau_w_ = 0.0;
  traj::Trajectory traj_;
  TimeNs t_start_ = 0;
  double yaw_fallback_ = 0.0, yaw_hold_ = 0.0;
  bool has_ref_ = false;
  traj::Piece join_;
  bool has_join_ = false;
  double join_begin_s_ = 0.0, join_end_s_ = 0.0;  // trajectory-local times

  // warm start / estimator memory
  bool warm_ = false;
  TimeNs last_time_ = 0;
  double thrust_est_ = kGravity, last_thrust_cmd_ = kGravity;
  Eigen::Vector3d rate_est_ = Eigen::Vector3d::Zero(), last_rate_cmd_ = Eigen::Vector3d::Zero();

  // workspace
  std::vector<ReferencePoint> ref_;  // N+1
  std::vector<MatX> A_;              // N
  std::vector<MatXU> B_;             // N
  std::vector<VecX> xfree_;          // N+1
  std::vector<Eigen::Vector3d> pred_dp_;
  Eigen::MatrixXd S_, QS_, H_;
  Eigen::VectorXd g_, lb_, ub_, U_, Uprev_;
  VecX qdiag_;
  Eigen::Matrix<double, kNu, 1> rdiag_;
  QpSolver qp_;
};

/// SO(3) logarithm (rotation vector) of a rotation matrix, robust near π.
Eigen::Vector3d so3_log(const Eigen::Matrix3d& R);
/// SO(3) exponential of a rotation vector.
Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w);

}  // namespace tn::control
