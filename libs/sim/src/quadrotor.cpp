#include "tn/sim/quadrotor.hpp"

#include <algorithm>
#include <cmath>

namespace tn::sim {

Status QuadrotorOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("physics_rate", physics_rate_hz, Range::Closed(500, 20000), "Hz"));
  std::string loop = rate_loop == RateLoop::kTorque ? "torque" : "first_order";
  TN_RETURN_IF_ERROR(node.get("rate_loop", loop, {"torque", "first_order"}));
  rate_loop = loop == "torque" ? RateLoop::kTorque : RateLoop::kFirstOrder;
  TN_RETURN_IF_ERROR(node.get("rate_gain", rate_gain_per_s, Range::OpenClosed(0, 500), "1/s"));
  TN_RETURN_IF_ERROR(node.get("torque_max", torque_max_nm, Range::OpenClosed(0, 100), "N*m"));
  TN_RETURN_IF_ERROR(node.get("rate_time_constant", rate_time_constant_s, Range::OpenClosed(0, 1), "s"));
  TN_RETURN_IF_ERROR(node.get("clamp_rate_command", clamp_rate_command));
  return validate().with_context(node.where());
}

Status QuadrotorOptions::validate() const {
  if (!(physics_rate_hz >= 500 && physics_rate_hz <= 20000))
    return InvalidArgument("quadrotor.physics_rate = ", physics_rate_hz, " is outside [500, 20000] Hz");
  if (!(rate_gain_per_s > 0 && rate_gain_per_s <= 500))
    return InvalidArgument("quadrotor.rate_gain = ", rate_gain_per_s, " is outside (0, 500] 1/s");
  if (!(torque_max_nm.array() > 0).all() || !torque_max_nm.allFinite())
    return InvalidArgument("quadrotor.torque_max must be positive and finite");
  if (!(rate_time_constant_s > 0 && rate_time_constant_s <= 1))
    return InvalidArgument("quadrotor.rate_time_constant = ", rate_time_constant_s, " is outside (0, 1] s");
  return Status::Ok();
}

TimeNs QuadrotorOptions::step_ns() const { return std::max<TimeNs>(1, s_to_ns(1.0 / physics_rate_hz)); }

Quadrotor::Quadrotor(const VehicleConfig& vehicle, const QuadrotorOptions& options)
    : vehicle_(vehicle), options_(options) {
  inertia_ = vehicle_.inertia_kgm2;
  inertia_inv_ = inertia_.cwiseInverse();
  state_.thrust_mps2 = 0.0;
}

Expected<Quadrotor> Quadrotor::create(const VehicleConfig& vehicle, const QuadrotorOptions& options) {
  TN_RETURN_IF_ERROR(vehicle.validate());
  TN_RETURN_IF_ERROR(options.validate());
  if (!(vehicle.inertia_kgm2.array() > 0).all()) return InvalidArgument("vehicle.inertia must be positive");
  return Quadrotor(vehicle, options);
}

Status Quadrotor::set_state(const QuadState& s) {
  if (!s.p.allFinite() || !s.v.allFinite() || !s.q.coeffs().allFinite() || !s.w.allFinite() ||
      !std::isfinite(s.thrust_mps2))
    return InvalidArgument("quadrotor state: non-finite value");
  if (s.q.norm() < 1e-9) return InvalidArgument("quadrotor state: zero quaternion");
  state_ = s;
  state_.q.normalize();
  return Status::Ok();
}

Status Quadrotor::set_command(const QuadCommand& c) {
  if (!std::isfinite(c.thrust_mps2) || !c.body_rates_radps.allFinite())
    return InvalidArgument("quadrotor command: non-finite thrust or body rates");
  cmd_ = c;
  return Status::Ok();
}

double Quadrotor::thrust_target() const {
  if (!cmd_.motors_on) return 0.0;
  return std::clamp(cmd_.thrust_mps2, vehicle_.thrust_min_mps2, vehicle_.thrust_max_mps2);
}

Eigen::Vector3d Quadrotor::rate_target() const {
  if (!options_.clamp_rate_command) return cmd_.body_rates_radps;
  const double m = vehicle_.body_rate_max_radps;
  return cmd_.body_rates_radps.cwiseMax(-m).cwiseMin(m);
}

Quadrotor::X Quadrotor::pack(const QuadState& s) {
  return X{s.p, s.v, Eigen::Vector4d(s.q.w(), s.q.x(), s.q.y(), s.q.z()), s.w, s.thrust_mps2};
}

Quadrotor::Deriv Quadrotor::deriv(const X& x) const {
  Deriv d;
  const double qn = x.q.norm();
  const Eigen::Quaterniond qu(x.q[0] / qn, x.q[1] / qn, x.q[2] / qn, x.q[3] / qn);
  // Body z axis in the world: third column of R(q).
  const Eigen::Vector3d zb = qu * Eigen::Vector3d::UnitZ();
  d.dp = x.v;
  d.dv = x.T * zb - vehicle_.drag_coeff_per_s * x.v + Eigen::Vector3d(0, 0, -kGravity);
  // q̇ = ½ q ⊗ (0, ω), with q as (w, x, y, z).
  const double qw = x.q[0], qx = x.q[1], qy = x.q[2], qz = x.q[3];
  const double wx = x.w.x(), wy = x.w.y(), wz = x.w.z();
  d.dq = 0.5 * Eigen::Vector4d(-qx * wx - qy * wy - qz * wz, qw * wx + qy * wz - qz * wy, qw * wy - qx * wz + qz * wx,
                               qw * wz + qx * wy - qy * wx);
  const double tau_m = vehicle_.motor_time_constant_s;
  d.dT = tau_m > 0 ? (thrust_target() - x.T) / tau_m : 0.0;
  const Eigen::Vector3d Jw = inertia_.cwiseProduct(x.w);
  const Eigen::Vector3d gyro = x.w.cross(Jw);
  if (!cmd_.motors_on) {
    d.dw = inertia_inv_.cwiseProduct(-gyro);
  } else if (options_.rate_loop == QuadrotorOptions::RateLoop::kTorque) {
    Eigen::Vector3d tau = inertia_.cwiseProduct(options_.rate_gain_per_s * (rate_target() - x.w)) + gyro;
    tau = tau.cwiseMax(-options_.torque_max_nm).cwiseMin(options_.torque_max_nm);
    d.dw = inertia_inv_.cwiseProduct(tau - gyro);
  } else {
    d.dw = (rate_target() - x.w) / options_.rate_time_constant_s;
  }
  return d;
}

void Quadrotor::rk4_step(double h) {
  if (!(h > 0)) return;
  if (vehicle_.motor_time_constant_s <= 0) state_.thrust_mps2 = thrust_target();
  const X x0 = pack(state_);
  auto add = [](const X& x, const Deriv& d, double s) {
    return X{x.p + s * d.dp, x.v + s * d.dv, x.q + s * d.dq, x.w + s * d.dw, x.T + s * d.dT};
  };
  const Deriv k1 = deriv(x0);
  const Deriv k2 = deriv(add(x0, k1, 0.5 * h));
  const Deriv k3 = deriv(add(x0, k2, 0.5 * h));
  const Deriv k4 = deriv(add(x0, k3, h));
  const double s = h / 6.0;
  state_.p = x0.p + s * (k1.dp + 2 * k2.dp + 2 * k3.dp + k4.dp);
  state_.v = x0.v + s * (k1.dv + 2 * k2.dv + 2 * k3.dv + k4.dv);
  Eigen::Vector4d q = x0.q + s * (k1.dq + 2 * k2.dq + 2 * k3.dq + k4.dq);
  q.normalize();
  state_.q = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  state_.w = x0.w + s * (k1.dw + 2 * k2.dw + 2 * k3.dw + k4.dw);
  state_.thrust_mps2 = x0.T + s * (k1.dT + 2 * k2.dT + 2 * k3.dT + k4.dT);
}

void Quadrotor::step(TimeNs dt_ns) {
  const TimeNs h = options_.step_ns();
  while (dt_ns > 0) {
    const TimeNs d = std::min(h, dt_ns);
    rk4_step(ns_to_s(d));
    dt_ns -= d;
  }
}

Eigen::Vector3d Quadrotor::acceleration() const {
  X x = pack(state_);
  if (vehicle_.motor_time_constant_s <= 0) x.T = thrust_target();
  return deriv(x).dv;
}

Eigen::Vector3d Quadrotor::angular_acceleration() const { return deriv(pack(state_)).dw; }

}  // namespace tn::sim
