#include "tn/optim/flatness.hpp"

#include "tn/trajectory/flatness.hpp"

namespace tn::optim {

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
  RateNormSq r;
  const Eigen::Vector3d z(a.x(), a.y(), a.z() + gravity);
  const double f = z.norm();
  const Eigen::Vector3d z_b = z / f;
  const Eigen::Vector3d zdot = (j - z_b * z_b.dot(j)) / f;
  if (!with_yaw) {  // the tilt rate alone
    r.value = zdot.squaredNorm();
    if (with_gradient)
      traj::thrust_axis_adjoint(z_b, zdot, j, f, 0.0, Eigen::Vector3d::Zero(), 2.0 * zdot, r.grad_a, r.grad_j);
    return r;
  }
  // r_ε = (A − B C) / D: A = z_b,z (v_h × a)_z, B = z_b·v_h, C = ż_b·(z_b × v_h), D = |v_h|² − B² + ε².
  const Eigen::Vector3d h(v.x(), v.y(), 0.0);
  const double cr = v.x() * a.y() - v.y() * a.x();
  const Eigen::Vector3d zxh = z_b.cross(h);
  const double A = z_b.z() * cr, B = z_b.dot(h), C = zdot.dot(zxh), D = h.squaredNorm() - B * B + eps * eps;
  const double w = (A - B * C) / D;
  r.value = zdot.squaredNorm() + w * w;
  if (!with_gradient) return r;
  const double k = 2.0 * w / D;  // ∂(w²)/∂(A − B C)
  const double gA = k, gC = -k * B, gD = -k * w, gB = -k * C - 2.0 * B * gD;
  const double g_cr = gA * z_b.z();
  Eigen::Vector3d g_zb = gB * h + gC * h.cross(zdot);
  g_zb.z() += gA * cr;
  const Eigen::Vector3d g_zdot = 2.0 * zdot + gC * zxh;
  Eigen::Vector3d g_h = gB * z_b + gC * zdot.cross(z_b) + 2.0 * gD * h;
  traj::thrust_axis_adjoint(z_b, zdot, j, f, 0.0, g_zb, g_zdot, r.grad_a, r.grad_j);
  r.grad_a += g_cr * Eigen::Vector3d(-v.y(), v.x(), 0.0);
  r.grad_v = Eigen::Vector3d(g_h.x() + g_cr * a.y(), g_h.y() - g_cr * a.x(), 0.0);
  return r;
}

}  // namespace tn::optim
