#pragma once
// IMU model: gyro and accelerometer from the true state, with white noise and a bias random walk
// (the continuous-time model of Kalibr/RotorS: density σ [unit/√Hz] gives a discrete white-noise σ/√Δt,
// the bias walks by σ_b·√Δt·N(0, 1) per sample). Defaults are those of PX4/RotorS's simulated
// Pixhawk-class IMU. Seeded, deterministic.
//
//   gyro  = ω_body + b_g + n_g
//   accel = Rᵀ·(a_world − g_world) + b_a + n_a     (specific force, FLU; +9.81 on z at rest level)

#include <Eigen/Core>
#include <cstdint>

#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/sim/pose.hpp"
#include "tn/sim/quadrotor.hpp"

namespace tn::sim {

struct ImuSample {
  TimeNs stamp = 0;                                                 ///< [ns]
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();       ///< [rad/s] body FLU.
  Eigen::Vector3d linear_acceleration = Eigen::Vector3d::Zero();    ///< [m/s²] specific force, body FLU.
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  ///< True attitude (body → world), for convenience.
};

struct ImuOptions {
  double rate_hz = 200.0;                      ///< Sample rate [Hz], (0, 2000].
  double gyro_noise_density = 0.00018665;      ///< [rad/s/√Hz], [0, 1].
  double gyro_bias_random_walk = 0.000038785;  ///< [rad/s²/√Hz], [0, 1].
  double gyro_bias_initial_sigma = 0.0;        ///< σ of the turn-on gyro bias [rad/s], [0, 1].
  double accel_noise_density = 0.00186;        ///< [m/s²/√Hz], [0, 10].
  double accel_bias_random_walk = 0.006;       ///< [m/s³/√Hz], [0, 10].
  double accel_bias_initial_sigma = 0.0;       ///< σ of the turn-on accel bias [m/s²], [0, 10].
  std::uint64_t seed = 2;                      ///< Noise seed.

  /// Keys: rate [Hz], gyro_noise_density, gyro_bias_random_walk, gyro_bias_initial, accel_noise_density,
  /// accel_bias_random_walk, accel_bias_initial, seed.
  Status load(const ConfigNode& node);
  Status validate() const;
  TimeNs period_ns() const;
};

class Imu {
 public:
  explicit Imu(const ImuOptions& options = {});
  static Expected<Imu> create(const ImuOptions& options);

  /// One sample from the true state and world acceleration a_world [m/s²] (gravity excluded, i.e.
  /// the kinematic acceleration v̇). The biases walk by the time since the previous sample
  /// (the nominal period for the first one).
  ImuSample sample(const QuadState& state, const Eigen::Vector3d& a_world, TimeNs stamp);

  const Eigen::Vector3d& gyro_bias() const { return bg_; }
  const Eigen::Vector3d& accel_bias() const { return ba_; }
  const ImuOptions& options() const { return opt_; }

 private:
  ImuOptions opt_;
  Rng rng_;
  Eigen::Vector3d bg_ = Eigen::Vector3d::Zero(), ba_ = Eigen::Vector3d::Zero();
  TimeNs last_ = 0;
  bool has_last_ = false;
};

}  // namespace tn::sim
