#include "tn/trajectory/flatness.hpp"

#include <cmath>

#include "tn/core/vehicle.hpp"

namespace tn::traj {
namespace {
constexpr double kFreeFall = 1e-9;  // |a + g e3| below this: no thrust direction [m/s²]
constexpr double kSingular = 1e-6;  // |z_b × x_c| below this: heading parallel to thrust axis
}  // namespace

Eigen::Vector3d thrust_axis(const Eigen::Vector3d& a) {
  const Eigen::Vector3d f = a + Eigen::Vector3d(0, 0, kGravity);
  const double n = f.norm();
  return n < kFreeFall ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d(f / n);
}

namespace {
// R and body rates; the quaternion is left to the caller.
void attitude_and_rates(const FlatState& s, FlatAttitude& out, FlatnessMap::Cache* cache = nullptr) {
  const Eigen::Vector3d f = s.a + Eigen::Vector3d(0, 0, kGravity);
  const double T = f.norm();
  Eigen::Vector3d zb = Eigen::Vector3d::UnitZ(), zb_dot = Eigen::Vector3d::Zero();
  if (T >= kFreeFall) {
    zb = f / T;
    zb_dot = (s.j - zb.dot(s.j) * zb) / T;  // d/dt (f/|f|) with ḟ = j
  }
  const double c = std::cos(s.yaw), sn = std::sin(s.yaw);
  const Eigen::Vector3d xc(c, sn, 0.0), xc_dot(-sn * s.yaw_rate, c * s.yaw_rate, 0.0);
  Eigen::Vector3d xb, yb;
  double r;
  const Eigen::Vector3d n = zb.cross(xc);
  const double nn = n.norm();
  const Eigen::Vector3d yc(-sn, c, 0.0);
  if (nn >= kSingular) {
    yb = n / nn;
    xb = yb.cross(zb);
    const Eigen::Vector3d n_dot = zb_dot.cross(xc) + zb.cross(xc_dot);
    r = -n_dot.dot(xb) / nn;  // r = −ẏ_b·x_b, ẏ_b = (I − y_b y_bᵀ) ṅ/|n|
    if (cache) *cache = {zb_dot, s.j, xc, yc, 1.0 / nn, s.yaw_rate, T < kFreeFall, false};
  } else {
    const Eigen::Vector3d yc_dot(-c * s.yaw_rate, -sn * s.yaw_rate, 0.0);
    const Eigen::Vector3d m = yc.cross(zb);
    const double mn = m.norm();  // ≈ 1 here since z_b ∥ x_c ⟂ y_c
    xb = m / mn;
    yb = zb.cross(xb);
    const Eigen::Vector3d m_dot = yc_dot.cross(zb) + yc.cross(zb_dot);
    r = m_dot.dot(yb) / mn;  // r = ẋ_b·y_b
    if (cache) *cache = {zb_dot, s.j, yc, -xc, 1.0 / mn, s.yaw_rate, T < kFreeFall, true};
  }
  out.R.col(0) = xb;
  out.R.col(1) = yb;
  out.R.col(2) = zb;
  out.thrust = T;
  // ż_b = ω × z_b = q·x_b − p·y_b in world coordinates.
  out.body_rate = Eigen::Vector3d(-zb_dot.dot(yb), zb_dot.dot(xb), r);
}

void set_quaternion(FlatAttitude& out) {
  out.q = Eigen::Quaterniond(out.R);
  out.q.normalize();
  if (out.q.w() < 0) out.q.coeffs() *= -1.0;
}
}  // namespace

FlatAttitude flat_to_attitude(const FlatState& s) {
  FlatAttitude out;
  attitude_and_rates(s, out);
  set_quaternion(out);
  return out;
}

Eigen::Vector3d flat_body_rate(const FlatState& s) {
  FlatAttitude out;
  attitude_and_rates(s, out);
  return out.body_rate;
}

const FlatAttitude& FlatnessMap::forward(const FlatState& s) {
  attitude_and_rates(s, out_, &c_);
  set_quaternion(out_);
  return out_;
}

void FlatnessMap::backward(double grad_thrust, const Eigen::Vector3d& grad_zb, const Eigen::Vector3d& grad_omega,
                           Eigen::Vector3d& grad_a, Eigen::Vector3d& grad_j, double& grad_yaw,
                           double& grad_yaw_rate) const {
  // In both charts, with e the chart axis, σ = z·e, τ = ż·(z × e), κ = ż·e and s = 1/|z × e|:
  //   r = (ψ̇ z_z − σ τ) s²;  regular (e = x_c): p = −τ s, q = κ s;  singular (e = y_c): p = −κ s, q = −τ s.
  const Eigen::Vector3d& z = out_.R.col(2);
  const Eigen::Vector3d& zd = c_.zb_dot;
  const double s = c_.inv_n, s2 = s * s;
  const double sigma = z.dot(c_.e), tau = zd.dot(z.cross(c_.e)), kappa = zd.dot(c_.e);
  const double gp = grad_omega.x(), gq = grad_omega.y(), gr = grad_omega.z();
  const double num = c_.yaw_rate * z.z() - sigma * tau;
  // ∂s/∂σ = σ s³ (s = (1 − σ²)^(−1/2)).
  double g_tau = -sigma * s2 * gr, g_kappa, g_sigma = gr * (-tau * s2 + 2.0 * sigma * s2 * s2 * num);
  if (!c_.singular) {
    g_tau += -s * gp;
    g_kappa = s * gq;
    g_sigma += (-gp * tau + gq * kappa) * sigma * s2 * s;
  } else {
    g_tau += -s * gq;
    g_kappa = -s * gp;
    g_sigma += (-gp * kappa - gq * tau) * sigma * s2 * s;
  }
  grad_yaw_rate = gr * z.z() * s2;
  Eigen::Vector3d g_z = grad_zb + g_sigma * c_.e + g_tau * c_.e.cross(zd);
  g_z.z() += gr * c_.yaw_rate * s2;
  const Eigen::Vector3d g_zd = g_tau * z.cross(c_.e) + g_kappa * c_.e;
  const Eigen::Vector3d g_e = g_sigma * z + g_tau * zd.cross(z) + g_kappa * zd;
  grad_yaw = g_e.dot(c_.de);
  if (c_.free_fall) {
    grad_a.setZero();
    grad_j.setZero();
    return;
  }
  thrust_axis_adjoint(z, zd, c_.j, out_.thrust, grad_thrust, g_z, g_zd, grad_a, grad_j);
}

double yaw_from_velocity(const Eigen::Vector3d& v, double fallback_yaw, double v_min) {
  const double s2 = v.x() * v.x() + v.y() * v.y();
  if (!(s2 >= v_min * v_min) || s2 == 0.0) return fallback_yaw;
  return std::atan2(v.y(), v.x());
}

YawSample tangent_yaw(const Trajectory& traj, double t, double fallback_yaw, const TangentYawOptions& opts) {
  YawSample out{fallback_yaw, 0.0};
  if (traj.empty()) return out;
  const double vmin2 = opts.v_min_mps * opts.v_min_mps;
  const auto fast = [&](const Eigen::Vector3d& v) {
    const double s2 = v.x() * v.x() + v.y() * v.y();
    return s2 >= vmin2 && s2 > 0.0;
  };
  const Eigen::Vector3d v = traj.velocity(t);
  if (fast(v)) {
    const Eigen::Vector3d a = traj.acceleration(t);
    out.yaw = std::atan2(v.y(), v.x());
    out.yaw_rate = (v.x() * a.y() - v.y() * a.x()) / (v.x() * v.x() + v.y() * v.y());
    return out;
  }
  const double T = traj.duration();
  const double h = opts.scan_step_s > 0 ? opts.scan_step_s : 0.01;
  t = std::clamp(t, 0.0, T);
  for (double s = t - h; s > -h; s -= h) {  // backwards: the heading the vehicle stopped with
    const Eigen::Vector3d vs = traj.velocity(std::max(s, 0.0));
    if (fast(vs)) {
      out.yaw = std::atan2(vs.y(), vs.x());
      return out;
    }
  }
  for (double s = t + h; s < T + h; s += h) {  // forwards: the heading it is about to take
    const Eigen::Vector3d vs = traj.velocity(std::min(s, T));
    if (fast(vs)) {
      out.yaw = std::atan2(vs.y(), vs.x());
      return out;
    }
  }
  return out;
}

FlatState flat_state(const Trajectory& traj, double t, double fallback_yaw, const TangentYawOptions& opts) {
  FlatState s;
  const State st = traj.state(t);
  s.v = st.v;
  s.a = st.a;
  s.j = st.j;
  const YawSample y = tangent_yaw(traj, t, fallback_yaw, opts);
  s.yaw = y.yaw;
  s.yaw_rate = y.yaw_rate;
  return s;
}

}  // namespace tn::traj
