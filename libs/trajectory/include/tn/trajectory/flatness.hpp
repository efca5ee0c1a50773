#pragma once
// Quadrotor differential flatness (after Mellinger & Kumar, ICRA 2011): from the flat outputs
// (position derivatives and yaw) to attitude, collective thrust and body rates. This is the one
// flatness map of the project: the controller, the verifier and the optimiser (tn/optim/flatness.hpp
// builds its penalties on it) all use this convention.
//
// Frames and convention (README "Conventions"): world ENU (gravity −g·e3, g = tn::kGravity =
// 9.81 m/s²), body FLU, R maps body vectors into the world, quaternions Hamilton (w, x, y, z) with
// w ≥ 0. Thrust is the collective specific force along +z_b [m/s²] (per unit mass). Drag is ignored
// (the planning model).
//
// Attitude construction (the "x_c" convention of Mellinger & Kumar): the heading ψ fixes the
// body x axis as the projection of x_c onto the plane normal to the thrust axis:
//   f   = a + g·e3,  thrust = |f|,  z_b = f / |f|
//   x_c = (cos ψ, sin ψ, 0),  y_b = normalize(z_b × x_c),  x_b = y_b × z_b,  R = [x_b y_b z_b]
// Body rates ω = (p, q, r) (FLU, R^T Ṙ = [ω]×) follow exactly from jerk and yaw rate:
//   ż_b = (I − z_b z_bᵀ) j / |f|,   p = −ż_b·y_b,   q = ż_b·x_b,
//   r = −ẏ_b·x_b with ẏ_b from d/dt normalize(z_b × x_c); in closed form, with σ = z_b·x_c and
//   τ = ż_b·(z_b × x_c):  r = (ψ̇ z_b,z − σ τ) / (1 − σ²).
// (Mellinger's r = ψ̇·(e3·z_b) is an approximation; the form above is exact for this construction.)
//
// Degenerate cases, documented rather than hidden:
//   * free fall (|f| < 1e-9 m/s²): z_b := e3, thrust 0, p = q = 0.
//   * z_b ∥ x_c (|z_b × x_c| < 1e-6: body pitched ±90° towards the heading): the construction switches
//     to y_c = (−sin ψ, cos ψ, 0), x_b = normalize(y_c × z_b), y_b = z_b × x_b; rates stay finite.
//
// `FlatnessMap` is the same map with its exact adjoint (∂/∂a, ∂/∂j, ∂/∂ψ, ∂/∂ψ̇ of a loss on thrust,
// z_b and ω) for gradient-based users; `flat_to_attitude` and `FlatnessMap::forward` agree bit for bit.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "tn/trajectory/trajectory.hpp"

namespace tn::traj {

/// Flat outputs' derivatives at one instant (the position itself does not enter the map).
struct FlatState {
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  ///< Velocity [m/s], world.
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  ///< Acceleration [m/s²], world.
  Eigen::Vector3d j = Eigen::Vector3d::Zero();  ///< Jerk [m/s³], world.
  double yaw = 0.0;                             ///< ψ [rad].
  double yaw_rate = 0.0;                        ///< ψ̇ [rad/s].
};

struct FlatAttitude {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();        ///< Body (FLU) to world rotation.
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  ///< Same rotation, (w, x, y, z), w ≥ 0.
  double thrust = 0.0;                                    ///< Collective thrust per unit mass [m/s²].
  Eigen::Vector3d body_rate = Eigen::Vector3d::Zero();    ///< ω in body FLU [rad/s].
};

FlatAttitude flat_to_attitude(const FlatState& s);

/// Just the body rates of flat_to_attitude (no quaternion): for inner loops such as the verifier.
Eigen::Vector3d flat_body_rate(const FlatState& s);

/// flat_to_attitude with its adjoint. `forward` caches what `backward` needs (one instance per thread).
class FlatnessMap {
 public:
  /// Same as flat_to_attitude(s) (s.v is not used).
  const FlatAttitude& forward(const FlatState& s);
  /// Adjoint of the last `forward`: from ∂L/∂thrust, ∂L/∂z_b (z_b = R e3) and ∂L/∂ω to ∂L/∂a, ∂L/∂j,
  /// ∂L/∂ψ and ∂L/∂ψ̇ (R and q themselves are outputs, not differentiated). Zero in free fall.
  void backward(double grad_thrust, const Eigen::Vector3d& grad_zb, const Eigen::Vector3d& grad_omega,
                Eigen::Vector3d& grad_a, Eigen::Vector3d& grad_j, double& grad_yaw, double& grad_yaw_rate) const;

  /// What `backward` needs besides the attitude (filled by `forward`).
  struct Cache {
    Eigen::Vector3d zb_dot = Eigen::Vector3d::Zero(), j = Eigen::Vector3d::Zero();
    Eigen::Vector3d e = Eigen::Vector3d::UnitX(), de = Eigen::Vector3d::UnitY();  // chart axis, d/dψ of it
    double inv_n = 1.0, yaw_rate = 0.0;                                           // 1 / |z_b × e|; ψ̇
    bool free_fall = false, singular = false;                                     // singular: the y_c chart
  };

 private:
  FlatAttitude out_;
  Cache c_;
};

/// Adjoint of z_b = f / |f| and ż_b = (I − z_b z_bᵀ) j / |f| with f = a + g e3 (|f| = thrust): from
/// ∂L/∂thrust, ∂L/∂z_b and ∂L/∂ż_b to ∂L/∂a and ∂L/∂j (assigned). Inline: the optimiser's inner loop.
inline void thrust_axis_adjoint(const Eigen::Vector3d& z_b, const Eigen::Vector3d& zb_dot, const Eigen::Vector3d& j,
                                double thrust, double grad_thrust, Eigen::Vector3d grad_zb,
                                const Eigen::Vector3d& grad_zb_dot, Eigen::Vector3d& grad_a, Eigen::Vector3d& grad_j) {
  const double inv_f = 1.0 / thrust;
  grad_j = (grad_zb_dot - z_b * z_b.dot(grad_zb_dot)) * inv_f;
  grad_zb -= (z_b.dot(j) * grad_zb_dot + grad_zb_dot.dot(z_b) * j) * inv_f;
  grad_thrust -= zb_dot.dot(grad_zb_dot) * inv_f;
  grad_a = (grad_zb - z_b * z_b.dot(grad_zb)) * inv_f + grad_thrust * z_b;
}

/// Just z_b = normalize(a + g·e3) (e3 in free fall): all that the axisymmetric body ellipsoid
/// R·diag(r, r, h) depends on.
Eigen::Vector3d thrust_axis(const Eigen::Vector3d& a);

/// Yaw following the horizontal velocity tangent: atan2(v_y, v_x), or `fallback_yaw` where
/// |v_xy| < v_min [m/s] (hover, start, goal, vertical flight).
double yaw_from_velocity(const Eigen::Vector3d& v, double fallback_yaw, double v_min = 0.1);

struct YawSample {
  double yaw = 0.0;       ///< [rad]
  double yaw_rate = 0.0;  ///< [rad/s]
};

struct TangentYawOptions {
  double v_min_mps = 0.1;     ///< Below this horizontal speed the heading is held [m/s], > 0.
  double scan_step_s = 0.01;  ///< Step of the search for the nearest fast instant [s], > 0.
};

/// Yaw and yaw rate along `traj` at global time t, facing the velocity tangent:
///   |v_xy| ≥ v_min: ψ = atan2(v_y, v_x), ψ̇ = (v_x a_y − v_y a_x) / |v_xy|² (exact);
///   |v_xy| < v_min: the heading is held (ψ̇ = 0) at the tangent heading of the nearest earlier
///   instant that was fast enough (the vehicle keeps its last heading when it stops), else of the
///   nearest later one (at the start it already faces where it is going), else `fallback_yaw`
///   (a purely vertical or static trajectory).
/// Cost: O(1) where fast; a scan of up to duration/scan_step samples where slow.
YawSample tangent_yaw(const Trajectory& traj, double t, double fallback_yaw, const TangentYawOptions& opts = {});

/// Flat state of `traj` at global time t with the tangent yaw above.
FlatState flat_state(const Trajectory& traj, double t, double fallback_yaw, const TangentYawOptions& opts = {});

}  // namespace tn::traj
