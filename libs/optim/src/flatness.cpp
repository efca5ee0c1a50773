#include "tn/optim/flatness.hpp"

#include <algorithm>
#include <cmath>

namespace tn::optim {
namespace {

constexpr double kMinOnePlusGamma = 1e-9;

/// Adjoint of ż = (I − z_b z_bᵀ) j / f and z_b = z / ‖z‖, z = a + g e3: accumulates into grad_a, grad_j.
inline void chain_to_a_j(const Eigen::Vector3d& z_b, const Eigen::Vector3d& zdot, const Eigen::Vector3d& j, double f,
                         double g_f, Eigen::Vector3d g_zb, const Eigen::Vector3d& g_zdot, Eigen::Vector3d& grad_a,
                         Eigen::Vector3d& grad_j) {
  const double inv_f = 1.0 / f;
  grad_j = (g_zdot - z_b * z_b.dot(g_zdot)) * inv_f;
  g_zb -= (z_b.dot(j) * g_zdot + g_zdot.dot(z_b) * j) * inv_f;
  g_f -= zdot.dot(g_zdot) * inv_f;
  grad_a = (g_zb - z_b * z_b.dot(g_zb)) * inv_f + g_f * z_b;
}

}  // namespace

void FlatnessMap::forward(const Eigen::Vector3d& a, const Eigen::Vector3d& j, double yaw, double yaw_rate,
                          FlatOutput& out) {
  const Eigen::Vector3d z(a.x(), a.y(), a.z() + g_);
  f_ = z.norm();
  z_b_ = z / f_;
  j_ = j;
  zdot_ = (j - z_b_ * z_b_.dot(j)) / f_;
  yaw_ = yaw;
  c_ = std::cos(yaw);
  s_ = std::sin(yaw);
  const double al = z_b_.x(), be = z_b_.y(), ga = z_b_.z();
  const double ad = zdot_.x(), bd = zdot_.y(), gd = zdot_.z();
  const double d = std::max(1.0 + ga, kMinOnePlusGamma);
  out.thrust = f_;
  out.z_b = z_b_;
  out.omega.x() = s_ * ad - c_ * bd - (al * s_ - be * c_) * gd / d;
  out.omega.y() = c_ * ad + s_ * bd - (al * c_ + be * s_) * gd / d;
  out.omega.z() = (be * ad - al * bd) / d + yaw_rate;
  const double n = 1.0 / std::sqrt(2.0 * d);
  const Eigen::Quaterniond q_tilt(d * n, -be * n, al * n, 0.0);
  const Eigen::Quaterniond q_yaw(std::cos(0.5 * yaw), 0.0, 0.0, std::sin(0.5 * yaw));
  out.q = q_tilt * q_yaw;
}

void FlatnessMap::backward(double grad_thrust, const Eigen::Vector3d& grad_zb, const Eigen::Vector3d& grad_omega,
                           Eigen::Vector3d& grad_a, Eigen::Vector3d& grad_j, double& grad_yaw,
                           double& grad_yaw_rate) const {
  const double al = z_b_.x(), be = z_b_.y(), ga = z_b_.z();
  const double ad = zdot_.x(), bd = zdot_.y(), gd = zdot_.z();
  const double d = std::max(1.0 + ga, kMinOnePlusGamma);
  const double w1 = grad_omega.x(), w2 = grad_omega.y(), w3 = grad_omega.z();
  const double s = s_, c = c_;
  grad_yaw_rate = w3;
  const Eigen::Vector3d g_zdot(w1 * s + w2 * c + w3 * be / d, -w1 * c + w2 * s - w3 * al / d,
                               -(w1 * (al * s - be * c) + w2 * (al * c + be * s)) / d);
  Eigen::Vector3d g_zb = grad_zb;
  g_zb.x() += (-w1 * s - w2 * c) * gd / d - w3 * bd / d;
  g_zb.y() += (w1 * c - w2 * s) * gd / d + w3 * ad / d;
  if (1.0 + ga > kMinOnePlusGamma)
    g_zb.z() += (w1 * (al * s - be * c) + w2 * (al * c + be * s)) * gd / (d * d) - w3 * (be * ad - al * bd) / (d * d);
  grad_yaw = w1 * (c * ad + s * bd - (al * c + be * s) * gd / d) + w2 * (-s * ad + c * bd - (be * c - al * s) * gd / d);
  chain_to_a_j(z_b_, zdot_, j_, f_, grad_thrust, g_zb, g_zdot, grad_a, grad_j);
}

double yaw_from_velocity(const Eigen::Vector3d& v) {
  if (v.x() == 0.0 && v.y() == 0.0) return 0.0;
  return std::atan2(v.y(), v.x());
}

double yaw_rate_from_velocity(const Eigen::Vector3d& v, const Eigen::Vector3d& a, double eps, Eigen::Vector3d* grad_v,
                              Eigen::Vector3d* grad_a) {
  const double num = v.x() * a.y() - v.y() * a.x();
  const double den = v.x() * v.x() + v.y() * v.y() + eps * eps;
  const double r = num / den;
  if (grad_a) *grad_a = Eigen::Vector3d(-v.y() / den, v.x() / den, 0.0);
  if (grad_v) {
    *grad_v = Eigen::Vector3d(a.y() / den - 2.0 * r * v.x() / den, -a.x() / den - 2.0 * r * v.y() / den, 0.0);
  }
  return r;
}

RateNormSq body_rate_sq(const Eigen::Vector3d& v, const Eigen::Vector3d& a, const Eigen::Vector3d& j, double eps,
                        double gravity, bool with_gradient, bool with_yaw) {
  // ‖ω‖² = ‖ż_b‖² + ω₃²  (the tilt rate and the rate about z_b; independent of ψ).
  RateNormSq r;
  const Eigen::Vector3d z(a.x(), a.y(), a.z() + gravity);
  const double f = z.norm();
  const Eigen::Vector3d z_b = z / f;
  const Eigen::Vector3d zdot = (j - z_b * z_b.dot(j)) / f;
  const double al = z_b.x(), be = z_b.y(), ga = z_b.z();
  const double ad = zdot.x(), bd = zdot.y();
  const bool clamped = 1.0 + ga <= kMinOnePlusGamma;
  const double d = clamped ? kMinOnePlusGamma : 1.0 + ga;
  const double den = v.x() * v.x() + v.y() * v.y() + eps * eps;
  const double yr = (v.x() * a.y() - v.y() * a.x()) / den;
  const double w = with_yaw ? (be * ad - al * bd) / d + yr : 0.0;
  r.value = zdot.squaredNorm() + w * w;
  if (!with_gradient) return r;
  const Eigen::Vector3d gyr_a(-v.y() / den, v.x() / den, 0.0);
  const Eigen::Vector3d gyr_v(a.y() / den - 2.0 * yr * v.x() / den, -a.x() / den - 2.0 * yr * v.y() / den, 0.0);
  const Eigen::Vector3d g_zdot = 2.0 * zdot + 2.0 * w * Eigen::Vector3d(be / d, -al / d, 0.0);
  Eigen::Vector3d g_zb(-2.0 * w * bd / d, 2.0 * w * ad / d, clamped ? 0.0 : -2.0 * w * (be * ad - al * bd) / (d * d));
  chain_to_a_j(z_b, zdot, j, f, 0.0, g_zb, g_zdot, r.grad_a, r.grad_j);
  r.grad_a += 2.0 * w * gyr_a;
  r.grad_v = 2.0 * w * gyr_v;
  return r;
}

}  // namespace tn::optim
