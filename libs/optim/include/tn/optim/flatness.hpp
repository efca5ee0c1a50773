#pragma once
// The optimiser's body-rate penalty on the project's one flatness map (tn/trajectory/flatness.hpp:
// Mellinger's x_c convention, ENU world, FLU body; the thrust and z_b the SE(3) corridor uses are
// that map's too). Yaw follows the velocity tangent, ψ = atan2(v_y, v_x) with ψ̇ its rate, and the
// body rate that map gives is ‖ω‖² = ‖ż_b‖² + r², with ż_b = (I − z_b z_bᵀ) j / ‖a + g e3‖ (the tilt
// rate, ω_x² + ω_y²) and r its ω_z. Written in v_h = (v_x, v_y, 0) instead of ψ,
//   r = (z_b,z (v_x a_y − v_y a_x) − (z_b·v_h) ż_b·(z_b × v_h)) / ‖z_b × v_h‖²,
// which has no limit at v_h = 0 once the body is tilted (the heading is undefined there). The penalty
// regularises it with ε² [m²/s²] in the denominator,
//   r_ε = (z_b,z (v_x a_y − v_y a_x) − (z_b·v_h) ż_b·(z_b × v_h)) / (‖z_b × v_h‖² + ε²),
// a smooth function everywhere: r_ε = r·‖z_b × v_h‖² / (‖z_b × v_h‖² + ε²), tending to
// tn::traj::flat_to_attitude's ω_z (with ψ and ψ̇ of the tangent) as ε → 0, and equal to the
// regularised yaw rate below when the body is level. Drag is neglected (planning model).

#include <Eigen/Core>

#include "tn/core/vehicle.hpp"

namespace tn::optim {

/// Regularised tangent yaw rate ψ̇_ε = (v_x a_y − v_y a_x) / (v_x² + v_y² + ε²) (finite and smooth at
/// v_xy = 0) and, if non-null, its gradients w.r.t. v and a.
double yaw_rate_from_velocity(const Eigen::Vector3d& v, const Eigen::Vector3d& a, double eps,
                              Eigen::Vector3d* grad_v = nullptr, Eigen::Vector3d* grad_a = nullptr);

/// ‖ω‖² for yaw following velocity, with the adjoint (the header comment's ‖ż_b‖² + r_ε²).
struct RateNormSq {
  double value = 0.0;                                ///< ‖ω‖² [rad²/s²]
  Eigen::Vector3d grad_v = Eigen::Vector3d::Zero();  ///< ∂‖ω‖²/∂v (when requested)
  Eigen::Vector3d grad_a = Eigen::Vector3d::Zero();  ///< ∂‖ω‖²/∂a
  Eigen::Vector3d grad_j = Eigen::Vector3d::Zero();  ///< ∂‖ω‖²/∂j
};
/// `with_yaw` false: only the tilt rate ‖ż_b‖² = ω_x² + ω_y² (what the position trajectory fixes; the
/// heading's rate is the tracker's to limit — see tn::verify::VerifierOptions::check_yaw_rate).
RateNormSq body_rate_sq(const Eigen::Vector3d& v, const Eigen::Vector3d& a, const Eigen::Vector3d& j, double eps,
                        double gravity = kGravity, bool with_gradient = true, bool with_yaw = true);

}  // namespace tn::optim
