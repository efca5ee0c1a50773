#pragma once
// The bench simulator: one quadrotor in one mesh world, on one sim clock.
//
// The Simulator owns the Quadrotor, the world's exact mesh (as a MeshBvh), the LiDAR, IMU and
// odometry models and the clock. Each physics step (QuadrotorOptions::physics_rate_hz, default
// 1 kHz) it
//   1. integrates the quadrotor by one RK4 step under the held command,
//   2. applies the optional ground plane (see below),
//   3. checks the body ellipsoid R·diag(r, r, h) against the exact mesh (MeshBvh::ellipsoid_contact)
//      and records contact episodes,
//   4. emits every sensor output that is due: sensor k fires when the clock reaches
//      start + n·period_k (stamped with the physics time at which it is sampled, which equals the
//      due time when the period is a multiple of the physics step — true for the defaults:
//      IMU 200 Hz, odometry 100 Hz, LiDAR 10 Hz).
// There is no collision response from the mesh: the vehicle passes through walls, and the contact
// record is the ground truth a test or the driver reports ("flew into the wall at t, 3 cm deep").
//
// Ground plane (optional, default on at z = 0): the body centre cannot sink below
// ground_z + ground_rest_height (the vehicle stands on its legs, its ellipsoid clear of the floor);
// touching down zeroes the velocity and body rates and levels the attitude (keeps yaw). Crude but
// enough to sit on the floor before take-off and after landing.
//
// LiDAR timing: without motion distortion a scan is cast from the pose at its stamp (the due
// time). With `lidar_motion_distortion` the scan fired over [t − T, t] is emitted at t, stamped
// t − T, each ray cast from the pose at its own firing time (poses linearly interpolated between
// physics steps, attitude by slerp).
//
// Deterministic: the same options (seeds), world, initial state and command sequence give the same
// outputs bit for bit. Not thread-safe (one owner, e.g. the driver's sim loop).

#include <Eigen/Core>
#include <deque>
#include <vector>

#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/mesh.hpp"
#include "tn/sim/imu.hpp"
#include "tn/sim/lidar.hpp"
#include "tn/sim/odometry.hpp"
#include "tn/sim/quadrotor.hpp"
#include "tn/sim/raycast.hpp"

namespace tn::sim {

/// One contact episode: consecutive physics steps in which the body ellipsoid met the mesh.
struct ContactEvent {
  TimeNs begin_ns = 0;                                 ///< First step in contact.
  TimeNs end_ns = -1;                                  ///< First step clear again; −1 while ongoing.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< [m] body centre at the first contact step.
  Eigen::Vector3d point = Eigen::Vector3d::Zero();     ///< [m] mesh point closest to the body then.
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  ///< [m/s] body velocity then (world).
  std::uint32_t triangle = 0;                          ///< Mesh triangle touched first.
  double max_penetration_m = 0.0;  ///< Largest −radial_gap over the episode [m] (≥ 0; see EllipsoidContact).
  double min_scale = 1.0;          ///< Smallest ellipsoid scale s over the episode (< 1: penetrating).
  std::int64_t steps = 0;          ///< Physics steps in contact.
};

/// Sensor outputs (and contact starts) produced by step() / advance_to(), in time order per kind.
struct SimEvents {
  std::vector<ImuSample> imu;
  std::vector<OdometrySample> odometry;
  std::vector<LidarScan> lidar;
  std::vector<ContactEvent> contacts_begun;  ///< Episodes that began (copy at their first step).
  void clear() {
    imu.clear();
    odometry.clear();
    lidar.clear();
    contacts_begun.clear();
  }
  bool empty() const { return imu.empty() && odometry.empty() && lidar.empty() && contacts_begun.empty(); }
};

struct SimulatorOptions {
  QuadrotorOptions quadrotor;  ///< YAML `quadrotor:`
  LidarOptions lidar;          ///< YAML `lidar:` (plus `lidar.enabled`, `lidar.motion_distortion`)
  ImuOptions imu;              ///< YAML `imu:` (plus `imu.enabled`)
  OdometryOptions odometry;    ///< YAML `odometry:` (plus `odometry.enabled`)
  BvhOptions bvh;
  bool lidar_enabled = true;
  bool lidar_motion_distortion = false;
  bool imu_enabled = true;
  bool odometry_enabled = true;
  bool contact_check = true;          ///< YAML `contact_check`: ellipsoid vs mesh every physics step.
  bool ground_enabled = true;         ///< YAML `ground.enabled`.
  double ground_z_m = 0.0;            ///< YAML `ground.z` [m], any finite.
  double ground_rest_height_m = 0.1;  ///< YAML `ground.rest_height`: body centre above the ground at rest [m], [0, 2].
  /// One seed for all sensors (YAML `seed`): when set (≥ 0) it overrides the sensors' own seeds
  /// with seed, seed + 1, seed + 2 (LiDAR, IMU, odometry). −1: keep the per-sensor seeds.
  std::int64_t seed = -1;

  Status load(const ConfigNode& node);
  Status validate() const;
};

class Simulator {
 public:
  /// Builds the world's BVH (the mesh must be valid; an empty mesh is an empty world) and places
  /// the vehicle at `initial` at time `start_ns`.
  static Expected<Simulator> create(const VehicleConfig& vehicle, const SimulatorOptions& options,
                                    const map::TriangleMesh& world, const QuadState& initial, TimeNs start_ns = 0);

  /// Held until the next command (zero-order hold at the physics rate).
  Status set_command(const QuadCommand& command);

  /// One physics step; appends due outputs to `out` (does not clear it).
  void step(SimEvents& out);
  /// Steps while a whole physics step fits before `t` (the clock ends at the last step boundary
  /// ≤ t); appends the outputs. `t` earlier than now() is an error.
  Status advance_to(TimeNs t, SimEvents& out);

  /// Moves the vehicle (and resets the contact state, keeping the history) without emitting anything.
  Status reset(const QuadState& state);

  TimeNs now() const { return now_; }
  TimeNs step_ns() const { return h_; }
  const QuadState& state() const { return quad_.state(); }
  const Quadrotor& quadrotor() const { return quad_; }
  const MeshBvh& world() const { return bvh_; }
  const SimulatorOptions& options() const { return opt_; }

  /// All contact episodes so far (the last one open while in_contact()).
  const std::vector<ContactEvent>& contacts() const { return contacts_; }
  bool in_contact() const { return in_contact_; }
  /// The last step's exact contact query (scale, radial gap, closest triangle).
  const EllipsoidContact& last_contact_query() const { return last_query_; }
  bool on_ground() const { return on_ground_; }

 private:
  Simulator(const VehicleConfig& vehicle, const SimulatorOptions& options, MeshBvh bvh);
  void apply_ground();
  void check_contact(SimEvents& out);
  void emit_sensors(SimEvents& out);
  Pose pose_at(TimeNs t) const;

  VehicleConfig vehicle_;
  SimulatorOptions opt_;
  MeshBvh bvh_;
  Quadrotor quad_;
  Lidar lidar_;
  Imu imu_;
  Odometry odom_;
  TimeNs now_ = 0, h_ = 1'000'000;
  TimeNs next_imu_ = 0, next_odom_ = 0, next_lidar_ = 0;
  bool on_ground_ = false;
  bool in_contact_ = false;
  EllipsoidContact last_query_;
  std::vector<ContactEvent> contacts_;
  std::deque<std::pair<TimeNs, Pose>> pose_history_;  // for motion-distorted scans
};

}  // namespace tn::sim
