#pragma once
// The vehicle: body shape, mass, actuator and motion limits. Loaded from `config/vehicle.yaml`,
// the one place where the body is defined; every daemon and tool reads it.

#include <Eigen/Core>
#include <string>

#include "tn/core/status.hpp"

namespace tn {

inline constexpr double kGravity = 9.81;  ///< m/s², acting along −z of the ENU world frame.

struct VehicleConfig {
  // --- body (planning shape): ellipsoid R·diag(r, r, h); sphere of radius r for R3 planning.
  double radius_m = 0.25;       ///< r, largest half-axis [m], (0.02, 5].
  double half_height_m = 0.08;  ///< h, half-height [m], (0.01, radius].
  // --- rigid body
  double mass_kg = 1.5;                              ///< (0, 100] kg.
  Eigen::Vector3d inertia_kgm2{0.012, 0.012, 0.02};  ///< Diagonal inertia, FLU body axes [kg·m²].
  // --- actuator limits (collective thrust is per unit mass, i.e. an acceleration)
  double thrust_min_mps2 = 0.5 * kGravity;  ///< [m/s²], [0, thrust_max).
  double thrust_max_mps2 = 3.0 * kGravity;  ///< [m/s²], (g, 10g]; thrust-to-weight = thrust_max/g.
  double body_rate_max_radps = 8.0;         ///< Per-axis body-rate limit [rad/s], (0, 30].
  double motor_time_constant_s = 0.03;      ///< First-order thrust lag [s], [0, 0.5].
  double drag_coeff_per_s = 0.1;            ///< Linear drag, a = −k·v [1/s], [0, 5].
  // --- motion limits for planning
  double v_max_mps = 6.0;     ///< Speed limit [m/s], (0, 30].
  double a_max_mps2 = 20.0;   ///< Acceleration norm limit [m/s²], (0, 100].
  double j_max_mps3 = 100.0;  ///< Jerk norm limit [m/s³], (0, 2000].
  /// Largest angle of the thrust axis z_b = (a + g e3)/|a + g e3| from the vertical a plan may ask
  /// [deg], (0, 90). The thrust limits alone allow ~85° (a steep braking dive at a_max); the
  /// tracker's divergence guard (tracker.yaml guard.max_tilt) must lie above this.
  double tilt_max_deg = 75.0;

  /// Checks cross-field constraints (h ≤ r, thrust_min < thrust_max, ...).
  Status validate(const std::string& where = "vehicle") const;
};

/// Loads and validates a vehicle file; errors name the file, line and field.
Expected<VehicleConfig> load_vehicle_config(const std::string& path);

/// The default vehicle file: $TN_VEHICLE if set, else `config/vehicle.yaml` found by walking up
/// from the working directory and from the executable's directory.
std::string default_vehicle_config_path();

/// Finds `relative` (e.g. "config/planner.yaml") under the working directory, the executable's
/// directory or their parents; returns "" if absent.
std::string find_repo_file(const std::string& relative);

}  // namespace tn
