#pragma once
// The tn-driver's simulator backend without any transport: options (config/driver.yaml), the
// command failsafe, the start pose, ground truth and clock pacing outputs. The daemon
// (apps/tn-driver) only moves data between this and DDS and paces it against the steady clock.
//
// Commands (what the tracker sends on tn/control) are held (zero-order hold at the physics rate)
// until the next one. Failsafe, all in sim time since the last command arrived, as a flight
// controller's link-loss hold-then-land would fly it from its own state estimate (here the true state):
//   age ≤ command_timeout_s                    the command as received;
//   command_timeout_s < age ≤ + hover_hold_s   "brake to a hover": desired acceleration
//                                              a = −brake_gain · v (|a| ≤ brake_accel_max), body z
//                                              turned toward a + g·e_z (rate = level_gain · error,
//                                              yaw rate 0), thrust its projection on body z;
//   later                                      "descend": the same toward v = (0, 0, −land_speed).
// Modes: RATES tracks (thrust, rates); IDLE holds thrust_min with zero rates; DISARMED and
// EMERGENCY stop the motors (no thrust, no control torque: the vehicle falls).
// Before the first command arrives the vehicle keeps its start state (the daemon keeps the sim
// clock paused then, when `wait_for_first_command`).
//
// Outputs per physics step, in this order: IMU, odometry, LiDAR (Simulator), ground truth (the
// true state at the odometry stamps when the rates divide), then the clock. A LiDAR scan is stamped
// with the physics time it was cast at; without motion distortion every ray is cast from the body
// pose at that stamp, i.e. the pose of the odometry and ground-truth samples with the same stamp
// (the default rates 100 Hz / 10 Hz make every scan stamp an odometry stamp), and the points are
// in the sensor frame "lidar" = body ∘ T_body_sensor (sim.lidar.extrinsic).

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/realtime.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/mesh.hpp"
#include "tn/sim/world_sim.hpp"

namespace tn::sim {

struct CommandFailsafeOptions {
  double command_timeout_s = 0.1;     ///< A command older than this is stale [s sim], (0, 10].
  double hover_hold_s = 0.5;          ///< Then brake to a hover for at most this long [s sim], [0, 60].
  double level_gain_per_s = 10.0;     ///< Attitude body-rate gain [1/s], (0, 50] (an FC attitude loop).
  double brake_gain_per_s = 3.0;      ///< Velocity-error gain of the hold and the descent [1/s], (0, 20].
  double brake_accel_max_mps2 = 6.0;  ///< Bound on the failsafe's desired acceleration [m/s^2], (0, 9].
  double land_speed_mps = 0.5;        ///< Descent speed after the hold [m/s], [0, 3].

  /// Keys: command_timeout [s], hover_hold [s], level_gain [1/s], brake_gain [1/s],
  /// brake_accel_max [m/s^2], land_speed [m/s].
  Status load(const ConfigNode& node);
};

struct DriverOptions {
  std::string backend = "sim";  ///< YAML `backend`: "sim" or "replay" (plays `replay.file`).
  std::string record_file;      ///< YAML `record`: sim backend writes every sensor sample published here ("" = off).
  std::string replay_file;      ///< YAML `replay.file`: recording to play back (backend replay).
  double replay_start_delay_s = 1.0;  ///< YAML `replay.start_delay`: wall wait before the first sample [s], [0, 60].
  std::string world_file;             ///< YAML `world`: STL of the world mesh ("" = empty world).
  Eigen::Vector3d start_position{0.0, 0.0, 1.0};  ///< YAML `start.position` [m] world ENU.
  double start_yaw_deg = 0.0;                     ///< YAML `start.yaw` [deg], [-360, 360].
  /// YAML `start.hover`: start flying (velocity 0, thrust g) rather than at rest; ignored when the
  /// start position is on the ground plane (the vehicle then stands on it, motors idle).
  bool start_hover = true;
  double start_time_s = 0.0;            ///< YAML `start.time`: sim clock at the start [s], [0, 1e6].
  double rate_factor = 1.0;             ///< YAML `rate_factor`: sim seconds per wall second [-], (0, 10].
  bool wait_for_first_command = true;   ///< YAML `wait_for_first_command`: sim clock paused until then.
  double ground_truth_rate_hz = 100.0;  ///< YAML `ground_truth_rate` [Hz], (0, 1000].
  double clock_rate_hz = 200.0;         ///< YAML `clock_rate`: tn/clock samples per sim second [Hz], (0, 1000].
  double heartbeat_period_s = 0.2;      ///< YAML `heartbeat_period` [s wall], (0, 10].
  /// YAML `max_lag`: when the simulation falls this far behind the paced schedule [s wall], it
  /// skips ahead in wall time (the sim slows down instead of bursting), (0, 10].
  double max_lag_s = 0.1;
  CommandFailsafeOptions failsafe;                 ///< YAML `failsafe:`
  SimulatorOptions sim;                            ///< YAML `sim:`
  RealtimeOptions realtime{false, 70, -1, false};  ///< YAML `realtime:` (driver priority 70).

  /// Every key optional; unknown keys are rejected by the caller's finish().
  Status load(const ConfigNode& root);
};

/// What the driver emits, implemented by the daemon (publishers) or a test.
class DriverSink {
 public:
  virtual ~DriverSink() = default;
  virtual void on_imu(const ImuSample& s) = 0;
  virtual void on_odometry(const OdometrySample& s) = 0;
  virtual void on_lidar(const LidarScan& scan) = 0;
  /// The true state at time t (the same physics step's state as the sensors of that stamp).
  virtual void on_ground_truth(TimeNs t, const QuadState& s) = 0;
  virtual void on_contact(const ContactEvent& e) = 0;
  virtual void on_clock(TimeNs t) = 0;
};

/// A command as received from tn/control (mode values of ControlCommand.idl's ControlMode).
struct DriverCommand {
  enum class Mode { kDisarmed, kIdle, kRates, kEmergency };
  Mode mode = Mode::kRates;
  double thrust_mps2 = kGravity;                               ///< [m/s²] per unit mass.
  Eigen::Vector3d body_rates_radps = Eigen::Vector3d::Zero();  ///< [rad/s] FLU.
};

enum class CommandState { kNone, kLive, kStaleHover, kStaleDescend };
const char* to_string(CommandState s);

struct DriverStats {
  std::uint64_t steps = 0;
  std::uint64_t commands = 0;        ///< Commands received.
  std::uint64_t stale_episodes = 0;  ///< Times the command went stale (failsafe engaged).
  std::uint64_t imu = 0, odometry = 0, lidar = 0, ground_truth = 0, clock = 0;
};

class DriverCore {
 public:
  /// Builds the simulator at the start state (validates everything; errors name the field).
  static Expected<DriverCore> create(const VehicleConfig& vehicle, const DriverOptions& options,
                                     const map::TriangleMesh& world);

  /// A new command, received at the current sim time.
  void command(const DriverCommand& c);
  /// Steps the physics while a whole step fits before `t`, emitting to `sink`.
  Status advance_to(TimeNs t, DriverSink& sink);
  /// One physics step.
  void step(DriverSink& sink);

  TimeNs now() const { return sim_.now(); }
  TimeNs step_ns() const { return sim_.step_ns(); }
  bool has_command() const { return has_command_; }
  CommandState command_state() const { return command_state_; }
  const Simulator& simulator() const { return sim_; }
  const DriverOptions& options() const { return opt_; }
  const DriverStats& stats() const { return stats_; }
  /// The start state built from the options.
  static QuadState start_state(const DriverOptions& options);

 private:
  DriverCore(const VehicleConfig& vehicle, const DriverOptions& options, Simulator sim);
  QuadCommand effective_command();

  VehicleConfig vehicle_;
  DriverOptions opt_;
  Simulator sim_;
  SimEvents events_;
  DriverCommand last_;
  bool has_command_ = false;
  TimeNs last_command_ns_ = 0;
  CommandState command_state_ = CommandState::kNone;
  TimeNs next_truth_ = 0, next_clock_ = 0, truth_period_ = 0, clock_period_ = 0;
  DriverStats stats_;
};

}  // namespace tn::sim
