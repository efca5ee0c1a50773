#pragma once
// Differentiable differential-flatness map of a quadrotor (Mellinger & Kumar 2011) in the Hopf
// fibration form of Watterson & Kumar 2020 (also used by GCOPTER): the attitude is the minimal tilt
// taking e3 to the thrust axis z_b, followed by a rotation ψ about z_b:
//   z = a + g e3,  f = ‖z‖ (collective thrust per unit mass [m/s²]),  z_b = z / f = (α, β, γ),
//   q = q_tilt ⊗ q_z(ψ),  q_tilt = (1 + γ, −β, α, 0) / √(2(1 + γ)),
//   ż_b = (I − z_b z_bᵀ) j / f,
//   ω₁ = sψ α̇ − cψ β̇ − (α sψ − β cψ) γ̇ / (1 + γ)
//   ω₂ = cψ α̇ + sψ β̇ − (α cψ + β sψ) γ̇ / (1 + γ)      (body FLU rates [rad/s])
//   ω₃ = (β α̇ − α β̇) / (1 + γ) + ψ̇
// Singular only for γ = −1 (thrust pointing straight down); 1 + γ is clamped at 1e-9.
// Drag is neglected (planning model). `backward` is the exact adjoint of `forward`.
//
// Convention note: libs/trajectory's forward map (tn/trajectory/flatness.hpp, used by the controller
// and the verifier) builds R with Mellinger's x_c = (cos ψ, sin ψ, 0) chart instead. Both give the same
// thrust, z_b = R e3 and tilt rate √(ω₁² + ω₂²) = ‖ż_b‖ (tested); the heading of R and ω₃ differ once
// the body is tilted (two charts of SO(3) over the same z_b), by O(tilt²) for ω₃ at small tilt.
// The optimiser's penalties use only z_b, the thrust and ‖ż_b‖² + ω₃², so the difference only
// affects the yaw-rate part of the body-rate bound.
//
// Yaw follows the velocity tangent in this project: ψ = atan2(v_y, v_x) and
//   ψ̇ = (v_x a_y − v_y a_x) / (v_x² + v_y² + ε²)          (regularised: finite and smooth at v_xy = 0).
// ‖ω‖ does not depend on ψ itself (rotating about z_b), only on ψ̇: `body_rate_sq` uses that to give a
// gradient that is well defined everywhere, including hover.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "tn/core/vehicle.hpp"

namespace tn::optim {

struct FlatOutput {
  double thrust = 0.0;                                    ///< Collective thrust per unit mass [m/s²].
  Eigen::Vector3d z_b = Eigen::Vector3d::UnitZ();         ///< Body z axis in the world frame.
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  ///< Body-to-world attitude.
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();        ///< Body rates, FLU [rad/s].
};

class FlatnessMap {
 public:
  explicit FlatnessMap(double gravity = kGravity) : g_(gravity) {}

  /// Forward map from acceleration, jerk, yaw and yaw rate. Caches what `backward` needs.
  void forward(const Eigen::Vector3d& a, const Eigen::Vector3d& j, double yaw, double yaw_rate, FlatOutput& out);

  /// Adjoint of the last `forward`: given ∂L/∂thrust, ∂L/∂z_b and ∂L/∂ω, returns ∂L/∂a, ∂L/∂j, ∂L/∂ψ, ∂L/∂ψ̇.
  /// (The quaternion is an output for users, not differentiated.)
  void backward(double grad_thrust, const Eigen::Vector3d& grad_zb, const Eigen::Vector3d& grad_omega,
                Eigen::Vector3d& grad_a, Eigen::Vector3d& grad_j, double& grad_yaw, double& grad_yaw_rate) const;

 private:
  double g_;
  // cache
  Eigen::Vector3d z_b_, zdot_, j_;
  double f_ = 1.0, yaw_ = 0.0, c_ = 1.0, s_ = 0.0;
};

/// ψ = atan2(v_y, v_x), 0 when v_xy = 0.
double yaw_from_velocity(const Eigen::Vector3d& v);
/// Regularised ψ̇ (see the header comment) and, if non-null, its gradients w.r.t. v and a.
double yaw_rate_from_velocity(const Eigen::Vector3d& v, const Eigen::Vector3d& a, double eps,
                              Eigen::Vector3d* grad_v = nullptr, Eigen::Vector3d* grad_a = nullptr);

/// Thrust, z_b and ‖ω‖² for yaw following velocity, with the adjoint. Used by the optimiser's
/// penalties; equals ‖FlatnessMap::forward(a, j, yaw_from_velocity(v), yaw_rate_from_velocity(v, a)).ω‖².
struct RateNormSq {
  double value = 0.0;                                ///< ‖ω‖² [rad²/s²]
  Eigen::Vector3d grad_v = Eigen::Vector3d::Zero();  ///< ∂‖ω‖²/∂v (when requested)
  Eigen::Vector3d grad_a = Eigen::Vector3d::Zero();  ///< ∂‖ω‖²/∂a
  Eigen::Vector3d grad_j = Eigen::Vector3d::Zero();  ///< ∂‖ω‖²/∂j
};
/// `with_yaw` false: only the tilt rate ‖ż_b‖² = ω₁² + ω₂² (what the position trajectory fixes; the
/// heading's rate is the tracker's to limit — see tn::verify::VerifierOptions::check_yaw_rate).
RateNormSq body_rate_sq(const Eigen::Vector3d& v, const Eigen::Vector3d& a, const Eigen::Vector3d& j, double eps,
                        double gravity = kGravity, bool with_gradient = true, bool with_yaw = true);

}  // namespace tn::optim
