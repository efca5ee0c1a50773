#pragma once
// Rigid-body quadrotor for the bench simulator.
//
// State: position p and velocity v (world ENU), attitude q (body FLU → world), body rates ω (FLU),
// and the actual collective thrust per unit mass T [m/s²]. Input: a collective thrust per unit mass
// and body rates (what the tracker sends on tn/control).
//
// Model (all continuous-time, integrated by classical RK4 at a fixed step, default 1 kHz):
//   ṗ = v
//   v̇ = T·R·e_z − k·v + (0, 0, −g)                          k = VehicleConfig::drag_coeff_per_s
//   q̇ = ½ q ⊗ (0, ω)                                        q renormalised after every step
//   Ṫ = (T_cmd − T) / τ_m                                   τ_m = motor_time_constant_s (0: T = T_cmd)
//   body-rate loop, one of (QuadrotorOptions::rate_loop):
//     kTorque:      τ = clamp(J·K·(ω_cmd − ω) + ω × Jω, ±τ_max);  J·ω̇ = τ − ω × Jω
//                   (a P loop with gyroscopic feed-forward: unsaturated, each axis responds to a step
//                   as a first-order lag with time constant 1/K; saturated, it ramps at τ_max/J.)
//     kFirstOrder:  ω̇ = (ω_cmd − ω) / τ_ω
// T_cmd is the command clamped to [thrust_min, thrust_max]; ω_cmd is clamped to ±body_rate_max per
// axis when `clamp_rate_command`. With `motors_on = false` the target thrust is 0 (below
// thrust_min) and no control torque acts: the vehicle falls.
// There is no collision response here (see Simulator for the optional ground plane).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/sim/pose.hpp"

namespace tn::sim {

struct QuadState {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();            ///< [m] world ENU.
  Eigen::Vector3d v = Eigen::Vector3d::Zero();            ///< [m/s] world ENU.
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  ///< body FLU → world.
  Eigen::Vector3d w = Eigen::Vector3d::Zero();            ///< [rad/s] body rates, FLU.
  double thrust_mps2 = 0.0;                               ///< [m/s²] actual collective thrust per unit mass.

  Pose pose() const { return Pose{p, q}; }
};

struct QuadCommand {
  double thrust_mps2 = 0.0;                                    ///< [m/s²] collective thrust per unit mass, body +z.
  Eigen::Vector3d body_rates_radps = Eigen::Vector3d::Zero();  ///< [rad/s] FLU.
  bool motors_on = true;  ///< false: motors stopped (thrust target 0, no control torque).
};

struct QuadrotorOptions {
  enum class RateLoop { kTorque, kFirstOrder };

  double physics_rate_hz = 1000.0;         ///< RK4 step rate [Hz], [500, 20000].
  RateLoop rate_loop = RateLoop::kTorque;  ///< YAML `rate_loop: torque | first_order`.
  double rate_gain_per_s = 20.0;           ///< K of the torque loop [1/s], (0, 500]: step-response time constant 1/K.
  Eigen::Vector3d torque_max_nm{2.0, 2.0, 0.4};  ///< Per-axis torque limit of the torque loop [N·m], (0, 100].
  double rate_time_constant_s = 0.05;            ///< τ_ω of the first-order loop [s], (0, 1].
  bool clamp_rate_command = true;                ///< Clamp commanded rates to ±VehicleConfig::body_rate_max_radps.

  /// Keys: physics_rate [Hz], rate_loop, rate_gain [1/s], torque_max [N·m], rate_time_constant [s],
  /// clamp_rate_command. Absent keys keep their defaults.
  Status load(const ConfigNode& node);
  Status validate() const;
  /// The fixed physics step [ns] (1e9 / rate, rounded).
  TimeNs step_ns() const;
};

class Quadrotor {
 public:
  /// Unvalidated construction (see create()).
  explicit Quadrotor(const VehicleConfig& vehicle = {}, const QuadrotorOptions& options = {});
  /// Validates both configurations.
  static Expected<Quadrotor> create(const VehicleConfig& vehicle, const QuadrotorOptions& options);

  const QuadState& state() const { return state_; }
  /// Sets the state (q is normalised). Non-finite values are rejected.
  Status set_state(const QuadState& s);

  /// Holds until the next command. Non-finite values are rejected (the old command stays).
  Status set_command(const QuadCommand& c);
  const QuadCommand& command() const { return cmd_; }

  /// Advances by `dt_ns` in fixed RK4 steps of options().step_ns(); a remainder becomes one
  /// shorter last step. dt_ns ≤ 0 does nothing.
  void step(TimeNs dt_ns);
  /// One RK4 step of `dt_s` seconds.
  void rk4_step(double dt_s);

  /// World acceleration v̇ [m/s²] at the current state and command (what an accelerometer sees plus g).
  Eigen::Vector3d acceleration() const;
  /// Body angular acceleration ω̇ [rad/s²] at the current state and command.
  Eigen::Vector3d angular_acceleration() const;

  const VehicleConfig& vehicle() const { return vehicle_; }
  const QuadrotorOptions& options() const { return options_; }

  /// The clamped thrust target and rate command actually applied.
  double thrust_target() const;
  Eigen::Vector3d rate_target() const;

 private:
  struct Deriv {
    Eigen::Vector3d dp, dv;
    Eigen::Vector4d dq;  // (w, x, y, z)
    Eigen::Vector3d dw;
    double dT;
  };
  struct X {
    Eigen::Vector3d p, v;
    Eigen::Vector4d q;  // (w, x, y, z), not normalised in the RK4 stages
    Eigen::Vector3d w;
    double T;
  };
  Deriv deriv(const X& x) const;
  static X pack(const QuadState& s);

  VehicleConfig vehicle_;
  QuadrotorOptions options_;
  QuadState state_;
  QuadCommand cmd_;
  Eigen::Vector3d inertia_;
  Eigen::Vector3d inertia_inv_;
};

}  // namespace tn::sim
