#include "tn/verify/verify.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "tn/trajectory/flatness.hpp"
#include "tn/trajectory/poly.hpp"

namespace tn::verify {
namespace {

using traj::Piece;
using traj::PieceKind;

// Derivatives 0..3 of one piece, pre-scaled so that a sample costs four short Horner loops.
struct PieceEval {
  Eigen::Matrix<double, 3, traj::kNumCoeffs> c[5];
  explicit PieceEval(const Piece& p) {
    for (int d = 0; d < 5; ++d) {
      c[d].setZero();
      for (int k = d; k < traj::kNumCoeffs; ++k) {
        double f = 1.0;
        for (int m = 0; m < d; ++m) f *= static_cast<double>(k - m);
        c[d].col(k - d) = f * p.coeffs.col(k);
      }
    }
  }
  Eigen::Vector3d eval(int d, double t) const {
    Eigen::Vector3d r = c[d].col(traj::kOrder - d);
    for (int k = traj::kOrder - d - 1; k >= 0; --k) r = r * t + c[d].col(k);
    return r;
  }
  traj::State state(double t) const { return {eval(0, t), eval(1, t), eval(2, t), eval(3, t)}; }
};

int severity(Violation::Kind k) {  // smaller is worse
  switch (k) {
    case Violation::kMalformed:
      return 0;
    case Violation::kContinuity:
      return 1;
    case Violation::kCollision:
      return 2;
    case Violation::kOutOfBounds:
      return 3;
    case Violation::kThrust:
      return 4;
    case Violation::kBodyRate:
      return 5;
    case Violation::kSpeed:
      return 6;
    case Violation::kAccel:
      return 7;
    case Violation::kJerk:
      return 8;
  }
  return 9;
}

struct Checker {
  const VerifierOptions& opts;
  VerifyReport& rep;

  bool stop() const { return opts.stop_at_first_violation && rep.worst.has_value(); }

  // `message` is a callable returning the text: formatted only when this becomes the worst.
  template <typename MessageFn>
  void add(Violation::Kind kind, double t, int piece, const Eigen::Vector3d& where, double amount,
           MessageFn&& message) {
    ++rep.counts[kind];
    if (rep.worst) {
      const int s = severity(kind), w = severity(rep.worst->kind);
      if (s > w || (s == w && !(amount > rep.worst->amount))) return;
    }
    rep.worst = Violation{kind, t, where, amount, piece, message()};
  }
};

// Per-thread scratch, reused across calls: the verifier allocates nothing once warm.
struct Scratch {
  std::vector<std::uint32_t> near;
};
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

}  // namespace

const char* to_string(Violation::Kind kind) {
  switch (kind) {
    case Violation::kCollision:
      return "collision";
    case Violation::kSpeed:
      return "speed";
    case Violation::kAccel:
      return "acceleration";
    case Violation::kJerk:
      return "jerk";
    case Violation::kThrust:
      return "thrust";
    case Violation::kBodyRate:
      return "body rate";
    case Violation::kContinuity:
      return "continuity";
    case Violation::kOutOfBounds:
      return "out of bounds";
    case Violation::kMalformed:
      return "malformed";
  }
  return "?";
}

Status VerifierOptions::load(const ConfigNode& node) { return fields::load(*this, node); }

Status VerifierOptions::validate() const { return fields::check(*this, "VerifierOptions"); }

std::string VerifyReport::summary() const {
  std::string s;
  if (ok) {
    s = str("ok: ", samples, " samples, ", collision_queries, " collision queries over ", duration_s, " s; max |v| ",
            max_speed, " m/s, |a| ", max_accel, " m/s^2, |j| ", max_jerk, " m/s^3, thrust [", min_thrust, ", ",
            max_thrust, "] m/s^2, tilt ", max_tilt_deg, " deg, body rate ", max_body_rate, " rad/s");
    if (std::isfinite(min_clearance)) s += str(", min clearance ", min_clearance, " m");
    return s;
  }
  if (!worst) return "failed (no violation recorded)";
  s = str(to_string(worst->kind), " at t = ", worst->t, " s (piece ", worst->piece, "), p = ", vec_str(worst->where),
          ": ", worst->message);
  std::string others;
  for (int k = 0; k < Violation::kNumKinds; ++k) {
    if (counts[k] == 0) continue;
    others += str(others.empty() ? "" : ", ", to_string(static_cast<Violation::Kind>(k)), " ", counts[k]);
  }
  return s + " [violating instants: " + others + "; " + std::to_string(samples) + " samples]";
}

VerifyReport verify(const traj::Trajectory& trajectory, const map::PointIndex& obstacles, const VehicleConfig& vehicle,
                    const VerifierOptions& opts, const map::VoxelGrid* bounds_grid) {
  VerifyReport rep;
  rep.min_clearance = std::numeric_limits<double>::infinity();
  Checker chk{opts, rep};
  const auto& pieces = trajectory.pieces();
  const int n = static_cast<int>(pieces.size());

  // --- well-formedness: nothing else is meaningful on a malformed trajectory.
  if (pieces.empty()) {
    chk.add(Violation::kMalformed, 0, -1, Eigen::Vector3d::Zero(), 0, [&] { return std::string("empty trajectory"); });
    return rep;
  }
  double total = 0.0;
  for (int i = 0; i < n; ++i) {
    const Piece& p = pieces[i];
    if (!(p.duration > 0) || !std::isfinite(p.duration)) {
      chk.add(Violation::kMalformed, total, i, Eigen::Vector3d::Zero(), 0,
              [&] { return str("piece ", i, " has duration ", p.duration, " s (must be finite and > 0)"); });
    } else if (!p.coeffs.allFinite()) {
      chk.add(Violation::kMalformed, total, i, Eigen::Vector3d::Zero(), 0,
              [&] { return str("piece ", i, " has non-finite coefficients"); });
    } else {
      total += p.duration;
    }
  }
  rep.duration_s = total;
  if (rep.worst) return rep;

  // --- continuity of p, v, a, j at the joints.
  static constexpr const char* kDeriv[4] = {"position", "velocity", "acceleration", "jerk"};
  static constexpr const char* kUnit[4] = {"m", "m/s", "m/s^2", "m/s^3"};
  double t_joint = 0.0;
  for (int i = 0; i + 1 < n && !chk.stop(); ++i) {
    t_joint += pieces[i].duration;
    for (int d = 0; d < 4; ++d) {
      const Eigen::Vector3d e = pieces[i].derivative(pieces[i].duration, d), s = pieces[i + 1].derivative(0.0, d);
      const double jump = (e - s).norm();
      if (jump > opts.continuity_tol * (1.0 + std::max(e.norm(), s.norm()))) {
        chk.add(Violation::kContinuity, t_joint, i + 1, s, jump, [&] {
          return str(kDeriv[d], " jumps by ", jump, " ", kUnit[d], " between pieces ", i, " and ", i + 1);
        });
      }
    }
  }
  if (chk.stop()) return rep;

  // --- per-piece sampling: limits, bounds, collision.
  const double R = vehicle.radius_m + opts.safety_margin_m;        // bounding sphere / R3 sphere
  const double Rh = vehicle.half_height_m + opts.safety_margin_m;  // ellipsoid half-height
  const double inv_R2 = 1.0 / (R * R), inv_Rh2 = 1.0 / (Rh * Rh);
  const double tol = opts.limit_rel_tol;
  const Eigen::Vector3d g_e3(0, 0, kGravity);
  Eigen::Vector3d box_lo = Eigen::Vector3d::Zero(), box_hi = Eigen::Vector3d::Zero();
  if (bounds_grid) {
    box_lo = bounds_grid->origin();
    box_hi = bounds_grid->max_corner();
  }
  Scratch& sc = scratch();
  const double vmin2 = opts.yaw_v_min_mps * opts.yaw_v_min_mps;
  // Heading held at low speed: initially the first tangent heading of the trajectory.
  double heading = traj::tangent_yaw(trajectory, 0.0, 0.0, {opts.yaw_v_min_mps, 0.01}).yaw;
  rep.min_thrust = std::numeric_limits<double>::infinity();
  long long sample_budget = opts.max_samples;
  const double lookahead = opts.clearance_lookahead_m;

  // Limit checks at one instant of piece i (local time t, global tglob).
  const auto check_limits = [&](int i, double tglob, const traj::State& st) {
    const double v = st.v.norm(), a = st.a.norm(), j = st.j.norm();
    const double thrust = (st.a + g_e3).norm();
    rep.max_speed = std::max(rep.max_speed, v);
    rep.max_accel = std::max(rep.max_accel, a);
    rep.max_jerk = std::max(rep.max_jerk, j);
    rep.max_thrust = std::max(rep.max_thrust, thrust);
    rep.min_thrust = std::min(rep.min_thrust, thrust);
    if (v > vehicle.v_max_mps * (1 + tol))
      chk.add(Violation::kSpeed, tglob, i, st.p, v - vehicle.v_max_mps,
              [&] { return str("|v| = ", v, " m/s exceeds v_max = ", vehicle.v_max_mps, " m/s"); });
    if (a > vehicle.a_max_mps2 * (1 + tol))
      chk.add(Violation::kAccel, tglob, i, st.p, a - vehicle.a_max_mps2,
              [&] { return str("|a| = ", a, " m/s^2 exceeds a_max = ", vehicle.a_max_mps2, " m/s^2"); });
    if (j > vehicle.j_max_mps3 * (1 + tol))
      chk.add(Violation::kJerk, tglob, i, st.p, j - vehicle.j_max_mps3,
              [&] { return str("|j| = ", j, " m/s^3 exceeds j_max = ", vehicle.j_max_mps3, " m/s^3"); });
    if (thrust > vehicle.thrust_max_mps2 * (1 + tol))
      chk.add(Violation::kThrust, tglob, i, st.p, thrust - vehicle.thrust_max_mps2, [&] {
        return str("thrust ", thrust, " m/s^2 exceeds thrust_max = ", vehicle.thrust_max_mps2, " m/s^2");
      });
    if (thrust < vehicle.thrust_min_mps2 * (1 - tol))
      chk.add(Violation::kThrust, tglob, i, st.p, vehicle.thrust_min_mps2 - thrust, [&] {
        return str("thrust ", thrust, " m/s^2 is below thrust_min = ", vehicle.thrust_min_mps2, " m/s^2");
      });
    const double tilt_deg =
        thrust > 0 ? std::acos(std::clamp((st.a.z() + kGravity) / thrust, -1.0, 1.0)) * 180.0 / M_PI : 180.0;
    rep.max_tilt_deg = std::max(rep.max_tilt_deg, tilt_deg);
    if (tilt_deg > vehicle.tilt_max_deg * (1 + tol))
      chk.add(Violation::kThrust, tglob, i, st.p, tilt_deg - vehicle.tilt_max_deg, [&] {
        return str("thrust axis tilted ", tilt_deg, " deg from the vertical, beyond tilt_max = ", vehicle.tilt_max_deg,
                   " deg");
      });
    // Body rates with yaw along the velocity tangent (held where slow).
    traj::FlatState fs;
    fs.v = st.v;
    fs.a = st.a;
    fs.j = st.j;
    const double s2 = st.v.x() * st.v.x() + st.v.y() * st.v.y();
    if (s2 >= vmin2 && s2 > 0) {
      heading = std::atan2(st.v.y(), st.v.x());
      fs.yaw_rate = (st.v.x() * st.a.y() - st.v.y() * st.a.x()) / s2;
    }
    fs.yaw = heading;
    const Eigen::Vector3d w = traj::flat_body_rate(fs);
    // Roll and pitch rates are fixed by the position trajectory (the thrust axis' turn rate); the
    // yaw rate only by the heading policy, which the tracker rate-limits (the body ellipsoid is
    // symmetric about its thrust axis, so heading never affects collision). See check_yaw_rate.
    const double wmax = opts.check_yaw_rate ? w.cwiseAbs().maxCoeff() : std::max(std::abs(w.x()), std::abs(w.y()));
    rep.max_body_rate = std::max(rep.max_body_rate, wmax);
    if (wmax > vehicle.body_rate_max_radps * (1 + tol))
      chk.add(Violation::kBodyRate, tglob, i, st.p, wmax - vehicle.body_rate_max_radps, [&] {
        return str("body rate (", w.x(), ", ", w.y(), ", ", w.z(),
                   ") rad/s exceeds body_rate_max = ", vehicle.body_rate_max_radps, " rad/s");
      });
  };

  double t0 = 0.0;
  for (int i = 0; i < n && !chk.stop(); t0 += pieces[i].duration, ++i) {
    const Piece& pc = pieces[i];
    const double T = pc.duration;
    const bool se3 = pc.kind == PieceKind::kSE3;
    const PieceEval ev(pc);
    // A rigorous speed bound (Bernstein hull) sets the grid: ≤ max_step of travel per step.
    const double vbound = traj::poly::max_derivative_norm_bound(pc, 1);
    const double travel = vbound * T;
    const long long nseg = std::max<long long>(opts.min_samples_per_piece - 1,
                                               static_cast<long long>(std::ceil(travel / opts.max_step_m)));
    if (!(nseg + 1 <= sample_budget)) {
      chk.add(Violation::kMalformed, t0, i, pc.position(0), 0, [&] {
        return std::string(
            str("piece ", i, " would need ", nseg + 1, " samples (", travel, " m of travel): over max_samples"));
      });
      break;
    }
    sample_budget -= nseg + 1;
    const double inv_vbound = vbound > 0 ? 1.0 / vbound : std::numeric_limits<double>::infinity();
    double safe_until = -1.0;  // local time up to which the bounding sphere is proven free
    // Sign of d/dt |f|²/2 = f·f' for f = v, a, j, a + g e3 at the previous grid instant: a sign
    // change brackets an extremum between two grid instants, then refined by bisection.
    std::array<double, 4> g_prev{};
    double t_prev = 0.0;
    for (long long gi = 0; gi <= nseg && !chk.stop(); ++gi) {
      const double t = gi == nseg ? T : T * static_cast<double>(gi) / static_cast<double>(nseg);
      ++rep.samples;
      const traj::State st = ev.state(t);
      const double tglob = t0 + t;

      if (opts.check_limits) {
        check_limits(i, tglob, st);
        const Eigen::Vector3d snap = ev.eval(4, t);
        const std::array<double, 4> g = {st.v.dot(st.a), st.a.dot(st.j), st.j.dot(snap), (st.a + g_e3).dot(st.j)};
        for (int k = 0; gi > 0 && k < 4; ++k) {
          const bool max_inside = g_prev[k] > 0 && g[k] < 0;
          const bool min_inside = k == 3 && g_prev[k] < 0 && g[k] > 0;  // thrust minimum
          if (!max_inside && !min_inside) continue;
          const auto gk = [&](double tt) {
            switch (k) {
              case 0:
                return ev.eval(1, tt).dot(ev.eval(2, tt));
              case 1:
                return ev.eval(2, tt).dot(ev.eval(3, tt));
              case 2:
                return ev.eval(3, tt).dot(ev.eval(4, tt));
              default:
                return (ev.eval(2, tt) + g_e3).dot(ev.eval(3, tt));
            }
          };
          double lo = t_prev, hi = t;
          const double sign_lo = g_prev[k] > 0 ? 1.0 : -1.0;
          for (int it = 0; it < 60 && hi - lo > 1e-14 * (1.0 + T); ++it) {
            const double mid = 0.5 * (lo + hi);
            (gk(mid) * sign_lo > 0 ? lo : hi) = mid;
          }
          const double te = 0.5 * (lo + hi);
          ++rep.samples;
          check_limits(i, t0 + te, ev.state(te));
        }
        g_prev = g;
        t_prev = t;
      }

      if (bounds_grid) {
        const double out = std::max((box_lo - st.p).cwiseMax(st.p - box_hi).maxCoeff(), 0.0);
        if (out > 0)
          chk.add(Violation::kOutOfBounds, tglob, i, st.p, out, [&] {
            return str("centre ", out, " m outside the map box ", vec_str(box_lo), "..", vec_str(box_hi));
          });
      }

      // --- collision
      if (obstacles.empty() || (opts.clearance_skipping && t <= safe_until)) continue;
      ++rep.collision_queries;
      std::uint32_t idx = 0;
      double D = 0.0;
      if (opts.clearance_skipping) {
        if (!obstacles.nearest(st.p, R + lookahead, idx, D)) {
          safe_until = t + lookahead * inv_vbound;
          continue;
        }
        rep.min_clearance = std::min(rep.min_clearance, D - R);
        if (D > R) {
          safe_until = t + (D - R) * inv_vbound;
          continue;
        }
      } else {
        if (!obstacles.any_within(st.p, R)) continue;
        obstacles.nearest(st.p, R, idx, D);
        rep.min_clearance = std::min(rep.min_clearance, D - R);
      }
      if (!se3) {
        chk.add(Violation::kCollision, tglob, i, st.p, R - D, [&] {
          return str("obstacle point ", vec_str(obstacles.points()[idx]), " is ", D,
                     " m from the centre, inside the sphere r + margin = ", R, " m (penetration ", R - D, " m)");
        });
        continue;
      }
      // SE3: exact ellipsoid test on the points inside the bounding sphere.
      const Eigen::Vector3d zb = traj::thrust_axis(st.a);
      obstacles.radius_query(st.p, R, sc.near);
      double depth = -1.0;
      std::uint32_t worst_idx = 0;
      for (const std::uint32_t k : sc.near) {
        const Eigen::Vector3d d = obstacles.points()[k] - st.p;
        const double dz = d.dot(zb), d2 = d.squaredNorm();
        const double f = dz * dz * inv_Rh2 + (d2 - dz * dz) * inv_R2;  // ≤ 1: inside
        if (f <= 1.0) {
          const double pen = f > 0 ? std::sqrt(d2) * (1.0 / std::sqrt(f) - 1.0) : Rh;
          if (pen > depth) {
            depth = pen;
            worst_idx = k;
          }
        }
      }
      if (depth >= 0) {
        chk.add(Violation::kCollision, tglob, i, st.p, depth, [&] {
          return str("obstacle point ", vec_str(obstacles.points()[worst_idx]), " is inside the body ellipsoid diag(",
                     R, ", ", R, ", ", Rh, ") m with thrust axis ", vec_str(zb), " (penetration ", depth, " m)");
        });
      }
    }
  }
  if (!std::isfinite(rep.min_thrust)) rep.min_thrust = 0.0;
  rep.ok = !rep.worst.has_value();
  return rep;
}

}  // namespace tn::verify
