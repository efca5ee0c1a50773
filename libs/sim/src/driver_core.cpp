#include "tn/sim/driver_core.hpp"

#include <algorithm>
#include <cmath>

namespace tn::sim {

Status CommandFailsafeOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("command_timeout", command_timeout_s, Range::OpenClosed(0, 10), "s"));
  TN_RETURN_IF_ERROR(node.get("hover_hold", hover_hold_s, Range::Closed(0, 60), "s"));
  TN_RETURN_IF_ERROR(node.get("level_gain", level_gain_per_s, Range::OpenClosed(0, 50), "1/s"));
  TN_RETURN_IF_ERROR(node.get("brake_gain", brake_gain_per_s, Range::OpenClosed(0, 20), "1/s"));
  TN_RETURN_IF_ERROR(node.get("brake_accel_max", brake_accel_max_mps2, Range::OpenClosed(0, 9), "m/s^2"));
  TN_RETURN_IF_ERROR(node.get("land_speed", land_speed_mps, Range::Closed(0, 3), "m/s"));
  return Status::Ok();
}

Status DriverOptions::load(const ConfigNode& root) {
  TN_RETURN_IF_ERROR(root.get("backend", backend, {"sim", "replay"}));
  TN_RETURN_IF_ERROR(root.get("record", record_file));
  TN_RETURN_IF_ERROR(root.get("replay.file", replay_file));
  TN_RETURN_IF_ERROR(root.get("replay.start_delay", replay_start_delay_s, Range::Closed(0, 60), "s"));
  if (backend == "replay" && replay_file.empty())
    return InvalidArgument(root.where("backend"), ": backend 'replay' needs replay.file (a tn-driver recording)");
  TN_RETURN_IF_ERROR(root.get("world", world_file));
  TN_RETURN_IF_ERROR(root.get("start.position", start_position, Range::Closed(-1e6, 1e6), "m"));
  TN_RETURN_IF_ERROR(root.get("start.yaw", start_yaw_deg, Range::Closed(-360, 360), "deg"));
  TN_RETURN_IF_ERROR(root.get("start.hover", start_hover));
  TN_RETURN_IF_ERROR(root.get("start.time", start_time_s, Range::Closed(0, 1e6), "s"));
  TN_RETURN_IF_ERROR(root.get("rate_factor", rate_factor, Range::OpenClosed(0, 10), ""));
  TN_RETURN_IF_ERROR(root.get("wait_for_first_command", wait_for_first_command));
  TN_RETURN_IF_ERROR(root.get("ground_truth_rate", ground_truth_rate_hz, Range::OpenClosed(0, 1000), "Hz"));
  TN_RETURN_IF_ERROR(root.get("clock_rate", clock_rate_hz, Range::OpenClosed(0, 1000), "Hz"));
  TN_RETURN_IF_ERROR(root.get("heartbeat_period", heartbeat_period_s, Range::OpenClosed(0, 10), "s"));
  TN_RETURN_IF_ERROR(root.get("max_lag", max_lag_s, Range::OpenClosed(0, 10), "s"));
  auto fs = root.child("failsafe");
  if (!fs) return fs.status();
  TN_RETURN_IF_ERROR(failsafe.load(*fs));
  auto s = root.child("sim");
  if (!s) return s.status();
  TN_RETURN_IF_ERROR(sim.load(*s));
  auto rt = root.child("realtime");
  if (!rt) return rt.status();
  TN_RETURN_IF_ERROR(realtime.load(*rt));
  return Status::Ok();
}

const char* to_string(CommandState s) {
  switch (s) {
    case CommandState::kNone:
      return "none";
    case CommandState::kLive:
      return "live";
    case CommandState::kStaleHover:
      return "stale-hover";
    case CommandState::kStaleDescend:
      return "stale-descend";
  }
  return "?";
}

QuadState DriverCore::start_state(const DriverOptions& o) {
  QuadState s;
  s.p = o.start_position;
  s.q = Eigen::Quaterniond(Eigen::AngleAxisd(o.start_yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()));
  const bool on_ground = o.sim.ground_enabled && s.p.z() <= o.sim.ground_z_m + o.sim.ground_rest_height_m + 1e-9;
  s.thrust_mps2 = (o.start_hover && !on_ground) ? kGravity : 0.0;
  return s;
}

DriverCore::DriverCore(const VehicleConfig& vehicle, const DriverOptions& options, Simulator sim)
    : vehicle_(vehicle), opt_(options), sim_(std::move(sim)) {}

Expected<DriverCore> DriverCore::create(const VehicleConfig& vehicle, const DriverOptions& options,
                                        const map::TriangleMesh& world) {
  if (!(options.rate_factor > 0 && options.rate_factor <= 10))
    return InvalidArgument("driver.rate_factor = ", options.rate_factor, " is outside (0, 10]");
  if (!options.start_position.allFinite()) return InvalidArgument("driver.start.position must be finite");
  const TimeNs t0 = s_to_ns(options.start_time_s);
  auto sim = Simulator::create(vehicle, options.sim, world, start_state(options), t0);
  if (!sim) return sim.status();
  DriverCore core(vehicle, options, std::move(*sim));
  core.truth_period_ = std::max<TimeNs>(1, s_to_ns(1.0 / options.ground_truth_rate_hz));
  core.clock_period_ = std::max<TimeNs>(1, s_to_ns(1.0 / options.clock_rate_hz));
  core.next_truth_ = t0 + core.truth_period_;
  core.next_clock_ = t0 + core.clock_period_;
  core.last_command_ns_ = t0;
  // Reserve the event buffers so steady-state stepping does not allocate for them.
  core.events_.imu.reserve(8);
  core.events_.odometry.reserve(8);
  core.events_.lidar.reserve(2);
  core.events_.contacts_begun.reserve(8);
  return core;
}

void DriverCore::command(const DriverCommand& c) {
  last_ = c;
  has_command_ = true;
  last_command_ns_ = sim_.now();
  ++stats_.commands;
}

QuadCommand DriverCore::effective_command() {
  const double age_s = ns_to_s(sim_.now() - last_command_ns_);
  CommandState st = has_command_ ? CommandState::kLive : CommandState::kNone;
  QuadCommand q;
  if (has_command_ && age_s <= opt_.failsafe.command_timeout_s) {
    switch (last_.mode) {
      case DriverCommand::Mode::kRates:
        q.thrust_mps2 = last_.thrust_mps2;
        q.body_rates_radps = last_.body_rates_radps;
        break;
      case DriverCommand::Mode::kIdle:
        q.thrust_mps2 = vehicle_.thrust_min_mps2;
        break;
      case DriverCommand::Mode::kDisarmed:
      case DriverCommand::Mode::kEmergency:
        q.thrust_mps2 = 0.0;
        q.motors_on = false;
        break;
    }
  } else if (has_command_ &&
             (last_.mode == DriverCommand::Mode::kDisarmed || last_.mode == DriverCommand::Mode::kEmergency)) {
    // Motors stopped stay stopped.
    q.thrust_mps2 = 0.0;
    q.motors_on = false;
  } else {
    // Stale (or none yet): brake to a hover for hover_hold_s, then descend at land_speed; the
    // desired acceleration sets the body z axis (levelled at rest) and the collective thrust.
    const bool hover = age_s <= opt_.failsafe.command_timeout_s + opt_.failsafe.hover_hold_s;
    st = hover ? CommandState::kStaleHover : CommandState::kStaleDescend;
    const QuadState& s = sim_.state();
    const CommandFailsafeOptions& f = opt_.failsafe;
    const Eigen::Vector3d v_ref(0.0, 0.0, hover ? 0.0 : -f.land_speed_mps);
    Eigen::Vector3d a = -f.brake_gain_per_s * (s.v - v_ref);
    if (a.norm() > f.brake_accel_max_mps2) a *= f.brake_accel_max_mps2 / a.norm();
    const Eigen::Vector3d thrust_world = a + kGravity * Eigen::Vector3d::UnitZ();  // z > 0: |a| < g
    const Eigen::Vector3d z_des = thrust_world.normalized();
    const Eigen::Vector3d zb_world = s.q * Eigen::Vector3d::UnitZ();
    // Rotation taking body z to z_des, expressed in body axes: ω = k · Rᵀ (z_b × z_des).
    Eigen::Vector3d w = f.level_gain_per_s * (s.q.conjugate() * zb_world.cross(z_des));
    w.z() = 0.0;
    q.body_rates_radps = w;
    q.thrust_mps2 = std::clamp(thrust_world.dot(zb_world), vehicle_.thrust_min_mps2, vehicle_.thrust_max_mps2);
  }
  if ((st == CommandState::kStaleHover || st == CommandState::kStaleDescend) && command_state_ == CommandState::kLive)
    ++stats_.stale_episodes;
  command_state_ = st;
  return q;
}

void DriverCore::step(DriverSink& sink) {
  (void)sim_.set_command(effective_command());  // finite by construction (commands are validated)
  events_.clear();
  sim_.step(events_);
  ++stats_.steps;
  const TimeNs t = sim_.now();
  for (const auto& s : events_.imu) sink.on_imu(s);
  stats_.imu += events_.imu.size();
  for (const auto& s : events_.odometry) sink.on_odometry(s);
  stats_.odometry += events_.odometry.size();
  for (const auto& s : events_.lidar) sink.on_lidar(s);
  stats_.lidar += events_.lidar.size();
  for (const auto& e : events_.contacts_begun) sink.on_contact(e);
  if (t >= next_truth_) {
    sink.on_ground_truth(t, sim_.state());
    ++stats_.ground_truth;
    while (next_truth_ <= t) next_truth_ += truth_period_;
  }
  if (t >= next_clock_) {
    sink.on_clock(t);
    ++stats_.clock;
    while (next_clock_ <= t) next_clock_ += clock_period_;
  }
}

Status DriverCore::advance_to(TimeNs t, DriverSink& sink) {
  if (t < sim_.now()) return InvalidArgument("DriverCore::advance_to: t = ", t, " ns is before now = ", sim_.now());
  while (sim_.now() + sim_.step_ns() <= t) step(sink);
  return Status::Ok();
}

}  // namespace tn::sim
