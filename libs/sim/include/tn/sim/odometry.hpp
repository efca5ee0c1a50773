#pragma once
// Odometry as a LiDAR-inertial odometry (FAST-LIO-like) would publish: the true pose and twist with
// white Gaussian noise, plus an optional slow position drift (a random walk). Seeded, deterministic.
// Attitude noise is a small rotation δθ ~ N(0, σ²I) about the world axes: q_meas = Exp(δθ)·q.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>

#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/sim/pose.hpp"
#include "tn/sim/quadrotor.hpp"

namespace tn::sim {

struct OdometrySample {
  TimeNs stamp = 0;                                                 ///< [ns]
  Eigen::Vector3d position = Eigen::Vector3d::Zero();               ///< [m] world ENU.
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  ///< body FLU → world.
  Eigen::Vector3d linear_velocity = Eigen::Vector3d::Zero();        ///< [m/s] world ENU.
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();       ///< [rad/s] body FLU.
  /// Diagonals of the 6×6 covariances, in the order of tn_msgs::Odometry
  /// (pose: x y z [m²], rotation vector about world x y z [rad²]; twist: vx vy vz [m²/s²], wx wy wz [rad²/s²]).
  std::array<double, 6> pose_variance{};
  std::array<double, 6> twist_variance{};
};

struct OdometryOptions {
  double rate_hz = 100.0;                       ///< [Hz], (0, 1000].
  double position_sigma_m = 0.01;               ///< White position noise σ [m], [0, 10].
  double velocity_sigma_mps = 0.02;             ///< White velocity noise σ [m/s], [0, 10].
  double attitude_sigma_deg = 0.2;              ///< White attitude noise σ per axis [deg], [0, 45].
  double angular_velocity_sigma_radps = 0.005;  ///< White body-rate noise σ [rad/s], [0, 10].
  double position_drift_m_per_sqrt_s = 0.0;     ///< Position random-walk density [m/√s], [0, 1].
  std::uint64_t seed = 3;                       ///< Noise seed.

  /// Keys: rate [Hz], position_sigma [m], velocity_sigma [m/s], attitude_sigma [deg],
  /// angular_velocity_sigma [rad/s], position_drift [m/sqrt(s)], seed.
  Status load(const ConfigNode& node);
  Status validate() const;
  TimeNs period_ns() const;
};

class Odometry {
 public:
  explicit Odometry(const OdometryOptions& options = {});
  static Expected<Odometry> create(const OdometryOptions& options);

  OdometrySample sample(const QuadState& state, TimeNs stamp);

  const Eigen::Vector3d& drift() const { return drift_; }
  const OdometryOptions& options() const { return opt_; }

 private:
  OdometryOptions opt_;
  Rng rng_;
  Eigen::Vector3d drift_ = Eigen::Vector3d::Zero();
  TimeNs last_ = 0;
  bool has_last_ = false;
};

}  // namespace tn::sim
