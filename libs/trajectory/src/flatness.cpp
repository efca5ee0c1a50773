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
void attitude_and_rates(const FlatState& s, FlatAttitude& out) {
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
  if (nn >= kSingular) {
    yb = n / nn;
    xb = yb.cross(zb);
    const Eigen::Vector3d n_dot = zb_dot.cross(xc) + zb.cross(xc_dot);
    r = -n_dot.dot(xb) / nn;  // r = −ẏ_b·x_b, ẏ_b = (I − y_b y_bᵀ) ṅ/|n|
  } else {
    const Eigen::Vector3d yc(-sn, c, 0.0), yc_dot(-c * s.yaw_rate, -sn * s.yaw_rate, 0.0);
    const Eigen::Vector3d m = yc.cross(zb);
    const double mn = m.norm();  // ≈ 1 here since z_b ∥ x_c ⟂ y_c
    xb = m / mn;
    yb = zb.cross(xb);
    const Eigen::Vector3d m_dot = yc_dot.cross(zb) + yc.cross(zb_dot);
    r = m_dot.dot(yb) / mn;  // r = ẋ_b·y_b
  }
  out.R.col(0) = xb;
  out.R.col(1) = yb;
  out.R.col(2) = zb;
  out.thrust = T;
  // ż_b = ω × z_b = q·x_b − p·y_b in world coordinates.
  out.body_rate = Eigen::Vector3d(-zb_dot.dot(yb), zb_dot.dot(xb), r);
}
}  // namespace

FlatAttitude flat_to_attitude(const FlatState& s) {
  FlatAttitude out;
  attitude_and_rates(s, out);
  out.q = Eigen::Quaterniond(out.R);
  out.q.normalize();
  if (out.q.w() < 0) out.q.coeffs() *= -1.0;
  return out;
}

Eigen::Vector3d flat_body_rate(const FlatState& s) {
  FlatAttitude out;
  attitude_and_rates(s, out);
  return out.body_rate;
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
