#include "tn/optim/optimizer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "tn/core/clock.hpp"
#include "tn/optim/flatness.hpp"

namespace tn::optim {
namespace {

constexpr int kD = Minco::kDim;

// ---- duration map (GCOPTER's C² rational map) ----
inline double tau_to_T(double tau) {
  return tau > 0.0 ? (0.5 * tau + 1.0) * tau + 1.0 : 1.0 / ((0.5 * tau - 1.0) * tau + 1.0);
}
inline double dT_dtau(double tau) {
  if (tau > 0.0) return tau + 1.0;
  const double den = (0.5 * tau - 1.0) * tau + 1.0;
  return (1.0 - tau) / (den * den);
}
inline double T_to_tau(double T) { return T > 1.0 ? std::sqrt(2.0 * T - 1.0) - 1.0 : 1.0 - std::sqrt(2.0 / T - 1.0); }

// ---- C² smoothed one-sided L1 ----
inline bool smoothed_l1(double x, double mu, double& f, double& df) {
  if (x <= 0.0) return false;
  if (x >= mu) {
    f = x - 0.5 * mu;
    df = 1.0;
  } else {
    const double r = x / mu;
    f = x * r * r * (1.0 - 0.5 * r);  // x³/μ² − x⁴/(2μ³)
    df = r * r * (3.0 - 2.0 * r);     // 3x²/μ² − 2x³/μ³
  }
  return true;
}

/// k!/(k−d)! for d = 0..4, k = 0..7 (0 for k < d).
struct BasisFactors {
  double f[5][kD];
  constexpr BasisFactors() : f{} {
    for (int d = 0; d < 5; ++d)
      for (int k = 0; k < kD; ++k) {
        double v = k < d ? 0.0 : 1.0;
        for (int m = 0; m < d && k >= d; ++m) v *= static_cast<double>(k - m);
        f[d][k] = v;
      }
  }
};
constexpr BasisFactors kBasis;

/// Rows d = 0..4: β⁽ᵈ⁾(t), so that B · c (c: 8 × 3 coefficients) stacks p, v, a, j, snap.
inline void bases(double t, Eigen::Matrix<double, 5, kD>& B) {
  double tp[kD];
  tp[0] = 1.0;
  for (int k = 1; k < kD; ++k) tp[k] = tp[k - 1] * t;
  for (int d = 0; d < 5; ++d)
    for (int k = 0; k < kD; ++k) B(d, k) = k < d ? 0.0 : kBasis.f[d][k] * tp[k - d];
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

struct WaypointParam {
  int offset = 0;
  int dim = 3;
  bool free = true;    // free R³ variable (no V-representation available)
  Eigen::Matrix3Xd V;  // vertices when !free
};

enum Family { kFamCorridor, kFamVel, kFamAcc, kFamJerk, kFamThrust, kFamRate, kFamProgress, kFamCount };
constexpr int kTermCount = 2 + kFamCount;
const char* family_name(int f) {
  static const char* names[] = {"corridor", "velocity", "acceleration", "jerk", "thrust", "body_rate", "progress"};
  return names[f];
}

}  // namespace

void OptimProblem::set_vehicle(const VehicleConfig& v) {
  radius = v.radius_m;
  half_height = v.half_height_m;
  v_max = v.v_max_mps;
  a_max = v.a_max_mps2;
  j_max = v.j_max_mps3;
  thrust_min = v.thrust_min_mps2;
  thrust_max = v.thrust_max_mps2;
  tilt_max = v.tilt_max_deg * M_PI / 180.0;
  body_rate_max = v.body_rate_max_radps;
}

// ------------------------------------------------------------------------------------------------
Status OptimOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(fields::load(*this, node));
  return validate();
}

Status OptimOptions::validate() const {
  TN_RETURN_IF_ERROR(fields::check(*this, "OptimOptions"));
  if (!(max_solve_time_s >= 0.0) || !std::isfinite(max_solve_time_s))
    return InvalidArgument("OptimOptions: max_solve_time_s must be finite and >= 0");
  return Status::Ok();
}

std::string CostTerms::to_string() const {
  return "time " + fmt("%.4g", time) + ", energy " + fmt("%.4g", energy) + ", corridor " + fmt("%.4g", corridor) +
         ", v " + fmt("%.4g", velocity) + ", a " + fmt("%.4g", acceleration) + ", j " + fmt("%.4g", jerk) +
         ", thrust " + fmt("%.4g", thrust) + ", rate " + fmt("%.4g", body_rate) + ", progress " + fmt("%.4g", progress);
}

std::string OptimSummary::brief() const {
  std::string s = converged ? "CONVERGED" : "NOT CONVERGED";
  s += " (" + stop_reason + ") after " + std::to_string(iterations) + " iterations (" + std::to_string(evaluations) +
       " evaluations); cost " + fmt("%.6g", initial_cost) + " -> " + fmt("%.6g", final_cost) + "; duration " +
       fmt("%.3f", duration) + " s; worst violation " + fmt("%.3g", worst_violation) + " (" + worst_constraint + "); " +
       fmt("%.2f", solve_time_ms) + " ms (setup " + fmt("%.2f", setup_time_ms) + " ms)";
  return s;
}

// ------------------------------------------------------------------------------------------------
struct TrajectoryOptimizer::Impl {
  OptimProblem prob;  // corridors normalised
  OptimOptions opt;
  int M = 0;
  std::vector<int> piece_corridor;
  std::vector<char> piece_se3;            // per piece: the SE(3) (ellipsoid) corridor constraint applies
  std::vector<Eigen::VectorXd> b_margin;  // b − margin per corridor
  std::vector<WaypointParam> wp;
  int off_tau = 0, off_head = -1, off_tail = -1, n = 0;
  double vaj_scale[3] = {1.0, 1.0, 1.0};  // free boundary v, a, j = scale · x
  Minco minco;
  Eigen::VectorXd T, dTdtau, gradT;
  Eigen::Matrix3Xd q;
  Eigen::Matrix<double, Eigen::Dynamic, 3> gradC;
  MincoGradient mg;
  Eigen::VectorXd x0, gtmp;
  Lbfgs lbfgs;
  double terms[kTermCount] = {};  // last evaluation: time, energy, then the penalty families
  std::string notes;              // setup remarks (e.g. empty overlaps) for the summary
  bool setup_ok = false;

  void unpack(const Eigen::VectorXd& x);
  /// The progress direction of corridor k, or null.
  const Eigen::Vector3d* progress_dir(int k) const {
    if (prob.corridor_progress.empty()) return nullptr;
    const Eigen::Vector3d& d = prob.corridor_progress[static_cast<std::size_t>(k)];
    return d.squaredNorm() > 0.0 ? &d : nullptr;
  }
  /// MINCO's pieces, each marked with its corridor's kind.
  traj::Trajectory output_trajectory() const {
    traj::Trajectory t = minco.trajectory(prob.kind);
    for (std::size_t i = 0; i < t.size(); ++i)
      t.pieces()[i].kind = piece_se3[i] ? traj::PieceKind::kSE3 : traj::PieceKind::kR3;
    return t;
  }
  double penalties();
  double evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& grad);
  /// Worst violation; `infeasible_families` (if non-null) gets one flag per family beyond tolerance.
  double worst(const traj::Trajectory& t, std::string* which, bool* feasible, bool* infeasible_families = nullptr,
               int* worst_piece = nullptr) const;
};

void TrajectoryOptimizer::Impl::unpack(const Eigen::VectorXd& x) {
  for (int i = 0; i < M; ++i) {
    const double tau = x[off_tau + i];
    T[i] = tau_to_T(tau);
    dTdtau[i] = dT_dtau(tau);
  }
  for (int w = 0; w + 1 < M; ++w) {
    const auto& p = wp[static_cast<std::size_t>(w)];
    if (p.free) {
      q.col(w) = x.segment<3>(p.offset);
    } else {
      const auto xi = x.segment(p.offset, p.dim);
      const double s = xi.squaredNorm();
      Eigen::Vector3d acc = Eigen::Vector3d::Zero();
      for (int k = 0; k < p.dim; ++k) acc += (xi[k] * xi[k]) * p.V.col(k);
      q.col(w) = acc / s;
    }
  }
  // Free end states: v, a, j (scaled) from x at `off`.
  const auto free_end = [&](traj::State s, int off) {
    s.v = vaj_scale[0] * x.segment<3>(off);
    s.a = vaj_scale[1] * x.segment<3>(off + 3);
    s.j = vaj_scale[2] * x.segment<3>(off + 6);
    return s;
  };
  if (off_head >= 0) minco.set_head(free_end(minco.head(), off_head));
  if (off_tail >= 0) minco.set_tail(free_end(minco.tail(), off_tail));
}

double TrajectoryOptimizer::Impl::penalties() {
  const int K = opt.samples_per_piece;
  const double mu = opt.penalty_smoothing;
  const double r = prob.radius, h = prob.half_height, r2 = r * r, dr2 = r * r - h * h;
  // The penalties aim a little inside the limits (limit_margin_rel): between two penalty samples a
  // limit can be exceeded, and the dense acceptance check uses the true limits.
  const double shrink = 1.0 - opt.limit_margin_rel;
  const double lim_v = shrink * prob.v_max, lim_a = shrink * prob.a_max, lim_j = shrink * prob.j_max,
               lim_fmax = shrink * prob.thrust_max, lim_fmin = prob.thrust_min / shrink,
               lim_w = shrink * prob.body_rate_max;
  const double cos_tilt = std::cos(shrink * prob.tilt_max);
  const double w_c = opt.weight_corridor, w_v = opt.weight_velocity, w_a = opt.weight_acceleration,
               w_j = opt.weight_jerk, w_f = opt.weight_thrust, w_w = opt.weight_body_rate;
  const auto& c = minco.coeffs();
  double total = 0.0;
  for (int q = 2; q < kTermCount; ++q) terms[q] = 0.0;
  Eigen::Matrix<double, 5, kD> B;
  for (int i = 0; i < M; ++i) {
    const int k_corr = piece_corridor[static_cast<std::size_t>(i)];
    const bool se3 = piece_se3[static_cast<std::size_t>(i)] != 0;
    const Eigen::Vector3d* dir = progress_dir(k_corr);
    const auto& A = prob.corridors[static_cast<std::size_t>(k_corr)].A;
    const auto& bm = b_margin[static_cast<std::size_t>(k_corr)];
    const int faces = static_cast<int>(A.rows());
    const double Ti = T[i], dt = Ti / K;
    const Eigen::Matrix<double, kD, 3> ci = c.middleRows<kD>(kD * i);
    Eigen::Matrix<double, kD, 3> gci = Eigen::Matrix<double, kD, 3>::Zero();
    double gTi = 0.0;
    for (int s = 0; s <= K; ++s) {
      const double alpha = static_cast<double>(s) / K;
      const double wq = (s == 0 || s == K) ? 0.5 : 1.0;
      bases(alpha * Ti, B);
      const Eigen::Matrix<double, 5, 3> der = B * ci;
      const Eigen::Vector3d p = der.row(0).transpose(), v = der.row(1).transpose(), a = der.row(2).transpose(),
                            j = der.row(3).transpose(), snap = der.row(4).transpose();
      double pf[kFamCount] = {0, 0, 0, 0, 0, 0, 0}, f, df;
      Eigen::Vector3d gp = Eigen::Vector3d::Zero(), gv = gp, ga = gp, gj = gp;

      // Corridor.
      if (w_c > 0.0) {
        if (!se3) {
          for (int m = 0; m < faces; ++m) {
            const double g = A.row(m).dot(p) - bm[m];
            if (smoothed_l1(g, mu, f, df)) {
              pf[kFamCorridor] += w_c * f;
              gp += (w_c * df) * A.row(m).transpose();
            }
          }
        } else {
          const Eigen::Vector3d z(a.x(), a.y(), a.z() + kGravity);
          const double fz = z.norm();
          const Eigen::Vector3d zb = z / fz;
          Eigen::Vector3d gzb = Eigen::Vector3d::Zero();
          for (int m = 0; m < faces; ++m) {
            const double np = A.row(m).dot(p) - bm[m];
            if (np + r <= 0.0) continue;  // support ≤ r: inactive for sure
            const double cz = A.row(m).dot(zb);
            const double sup = std::sqrt(std::max(r2 - dr2 * cz * cz, 1e-12));
            if (smoothed_l1(np + sup, mu, f, df)) {
              pf[kFamCorridor] += w_c * f;
              gp += (w_c * df) * A.row(m).transpose();
              gzb += (-w_c * df * dr2 * cz / sup) * A.row(m).transpose();
            }
          }
          ga += (gzb - zb * zb.dot(gzb)) / fz;
        }
      }
      // Velocity, acceleration, jerk norms.
      auto norm_limit = [&](const Eigen::Vector3d& u, double lim, double w, Eigen::Vector3d& gu, int fam) {
        if (w <= 0.0) return;
        const double un = u.norm();
        if (smoothed_l1(un - lim, mu, f, df)) {
          pf[fam] += w * f;
          gu += (w * df / un) * u;
        }
      };
      norm_limit(v, lim_v, w_v, gv, kFamVel);
      norm_limit(a, lim_a, w_a, ga, kFamAcc);
      norm_limit(j, lim_j, w_j, gj, kFamJerk);
      // Thrust.
      if (w_f > 0.0) {
        const Eigen::Vector3d z(a.x(), a.y(), a.z() + kGravity);
        const double fz = z.norm();
        if (smoothed_l1(fz - lim_fmax, mu, f, df)) {
          pf[kFamThrust] += w_f * f;
          ga += (w_f * df / fz) * z;
        }
        if (smoothed_l1(lim_fmin - fz, mu, f, df)) {
          pf[kFamThrust] += w_f * f;
          ga -= (w_f * df / fz) * z;
        }
        // Tilt: the thrust axis within tilt_max of the vertical, cos(tilt_max)·|z| ≤ z_z.
        if (smoothed_l1(cos_tilt * fz - z.z(), mu, f, df)) {
          pf[kFamThrust] += w_f * f;
          ga += (w_f * df) * (cos_tilt / fz * z - Eigen::Vector3d::UnitZ());
        }
      }
      // Body rate.
      // The tilt rate |ż_b| = |(I − z_b z_bᵀ) j| / |a + g e3| is at most |j| / |a + g e3|: below the
      // limit that bound proves the penalty zero without the full evaluation.
      const bool rate_surely_ok =
          !opt.body_rate_includes_yaw &&
          j.squaredNorm() <= lim_w * lim_w * Eigen::Vector3d(a.x(), a.y(), a.z() + kGravity).squaredNorm();
      if (w_w > 0.0 && !rate_surely_ok) {
        const double wn = std::sqrt(
            body_rate_sq(v, a, j, opt.yaw_rate_epsilon_mps, kGravity, false, opt.body_rate_includes_yaw).value);
        if (wn > 0.0 && smoothed_l1(wn - lim_w, mu, f, df)) {
          const RateNormSq rs =
              body_rate_sq(v, a, j, opt.yaw_rate_epsilon_mps, kGravity, true, opt.body_rate_includes_yaw);
          pf[kFamRate] += w_w * f;
          const double k = w_w * df / (2.0 * wn);
          gv += k * rs.grad_v;
          ga += k * rs.grad_a;
          gj += k * rs.grad_j;
        }
      }
      // Progress: no backward speed along the corridor's direction.
      if (dir != nullptr && opt.weight_progress > 0.0 && smoothed_l1(-v.dot(*dir), mu, f, df)) {
        pf[kFamProgress] += opt.weight_progress * f;
        gv -= (opt.weight_progress * df) * (*dir);
      }
      double pen = 0.0;
      for (int q = 0; q < kFamCount; ++q) pen += pf[q];
      if (pen == 0.0) continue;
      // Per unit time (GCOPTER) or per sample: per-sample weights do not let the optimiser make a
      // violated piece cheaper by making it shorter (which otherwise rewards wind-up loops that
      // rush through a tight corridor).
      const double wt = opt.penalties_per_time ? wq * dt : wq / K;
      total += wt * pen;
      for (int q = 0; q < kFamCount; ++q) terms[2 + q] += wt * pf[q];
      Eigen::Matrix<double, 4, 3> G;
      G.row(0) = gp.transpose();
      G.row(1) = gv.transpose();
      G.row(2) = ga.transpose();
      G.row(3) = gj.transpose();
      gci.noalias() += wt * B.topRows<4>().transpose() * G;
      // ∂/∂T_i: the weight dt = T_i/K and the sample time t = α T_i.
      gTi += (opt.penalties_per_time ? wq * pen / K : 0.0) +
             wt * alpha * (gp.dot(v) + gv.dot(a) + ga.dot(j) + gj.dot(snap));
    }
    gradC.middleRows<kD>(kD * i) += gci;
    gradT[i] += gTi;
  }
  return total;
}

double TrajectoryOptimizer::Impl::evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
  unpack(x);
  if (!minco.set_parameters(q, T).ok()) {
    grad.setZero();
    return std::numeric_limits<double>::infinity();
  }
  gradC.setZero();
  gradT.setConstant(opt.weight_time);
  double J = opt.weight_time * T.sum();
  terms[0] = J;
  terms[1] = 0.0;
  if (opt.weight_energy > 0.0) {
    terms[1] = opt.weight_energy * minco.energy();
    J += terms[1];
    minco.add_energy_gradient(opt.weight_energy, gradC, gradT);
  }
  J += penalties();
  minco.propagate_gradient(gradC, gradT, mg);
  for (int i = 0; i < M; ++i) grad[off_tau + i] = mg.T[i] * dTdtau[i];
  for (int w = 0; w + 1 < M; ++w) {
    const auto& p = wp[static_cast<std::size_t>(w)];
    const Eigen::Vector3d g = mg.inner.col(w);
    if (p.free) {
      grad.segment<3>(p.offset) = g;
    } else {
      const auto xi = x.segment(p.offset, p.dim);
      const double s = xi.squaredNorm();
      const double qg = q.col(w).dot(g);
      for (int k = 0; k < p.dim; ++k) grad[p.offset + k] = 2.0 * xi[k] / s * (p.V.col(k).dot(g) - qg);
    }
  }
  if (off_head >= 0)
    for (int d = 0; d < 3; ++d) grad.segment<3>(off_head + 3 * d) = vaj_scale[d] * mg.head.col(d + 1);
  if (off_tail >= 0)
    for (int d = 0; d < 3; ++d) grad.segment<3>(off_tail + 3 * d) = vaj_scale[d] * mg.tail.col(d + 1);
  // Free end states are pulled towards the caller's guess (v) and towards zero (a, j): without a
  // price on them the optimiser may buy a cheaper block with end states that the neighbouring
  // pieces cannot join (e.g. wind-up loops before a gap).
  const double we[3] = {opt.weight_free_end, opt.weight_free_end_acc, opt.weight_free_end_jerk};
  auto regularise = [&](int off, const traj::State& guess) {
    if (off < 0) return;
    const Eigen::Vector3d ref[3] = {guess.v, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    for (int d = 0; d < 3; ++d) {
      const Eigen::Vector3d e = vaj_scale[d] * x.segment<3>(off + 3 * d) - ref[d];
      J += we[d] * e.squaredNorm();
      grad.segment<3>(off + 3 * d) += 2.0 * we[d] * vaj_scale[d] * e;
    }
  };
  regularise(off_head, prob.head);
  regularise(off_tail, prob.tail);
  return J;
}

double TrajectoryOptimizer::Impl::worst(const traj::Trajectory& t, std::string* which, bool* feasible,
                                        bool* infeasible_families, int* worst_piece) const {
  const int K = opt.check_samples_per_piece;
  double viol[kFamCount], tol[kFamCount];
  int viol_piece[kFamCount];
  double thrust_high = 0.0, thrust_low = 0.0, tilt_high = 0.0;
  const double cos_tilt = std::cos(prob.tilt_max);
  for (int f = 0; f < kFamCount; ++f) {
    viol[f] = 0.0;
    viol_piece[f] = -1;
  }
  tol[kFamCorridor] = opt.corridor_tolerance_m;
  tol[kFamVel] = opt.limit_tolerance_rel * prob.v_max;
  tol[kFamAcc] = opt.limit_tolerance_rel * prob.a_max;
  tol[kFamJerk] = opt.limit_tolerance_rel * prob.j_max;
  tol[kFamThrust] = opt.limit_tolerance_rel * prob.thrust_max;
  tol[kFamRate] = opt.limit_tolerance_rel * prob.body_rate_max;
  tol[kFamProgress] = opt.limit_tolerance_rel * prob.v_max;
  auto note = [&](int fam, double v, int piece) {
    if (v > viol[fam]) {
      viol[fam] = v;
      viol_piece[fam] = piece;
    }
  };
  const auto& pieces = t.pieces();
  for (std::size_t i = 0; i < pieces.size() && static_cast<int>(i) < M; ++i) {
    const auto& poly = prob.corridors[static_cast<std::size_t>(piece_corridor[i])];
    const bool se3 = piece_se3[i] != 0;
    const Eigen::Vector3d* dir = progress_dir(piece_corridor[i]);
    const auto& pc = pieces[i];
    for (int s = 0; s <= K; ++s) {
      const double ts = pc.duration * s / K;
      const traj::State st = pc.state(ts);
      const Eigen::Vector3d z(st.a.x(), st.a.y(), st.a.z() + kGravity);
      const double fz = z.norm();
      if (se3)
        note(kFamCorridor, ellipsoid_violation(poly, st.p, z / fz, prob.radius, prob.half_height), static_cast<int>(i));
      else
        note(kFamCorridor, poly.max_violation(st.p), static_cast<int>(i));
      note(kFamVel, st.v.norm() - prob.v_max, static_cast<int>(i));
      if (dir != nullptr) note(kFamProgress, -st.v.dot(*dir), static_cast<int>(i));
      note(kFamAcc, st.a.norm() - prob.a_max, static_cast<int>(i));
      note(kFamJerk, st.j.norm() - prob.j_max, static_cast<int>(i));
      note(kFamThrust, std::max(fz - prob.thrust_max, prob.thrust_min - fz), static_cast<int>(i));
      thrust_high = std::max(thrust_high, fz - prob.thrust_max);
      thrust_low = std::max(thrust_low, prob.thrust_min - fz);
      note(kFamThrust, cos_tilt * fz - z.z(), static_cast<int>(i));
      tilt_high = std::max(tilt_high, std::acos(std::clamp(z.z() / fz, -1.0, 1.0)) - prob.tilt_max);
      note(kFamRate,
           std::sqrt(
               body_rate_sq(st.v, st.a, st.j, opt.yaw_rate_epsilon_mps, kGravity, false, opt.body_rate_includes_yaw)
                   .value) -
               prob.body_rate_max,
           static_cast<int>(i));
    }
  }
  double w = 0.0;
  int wf = -1;
  bool ok = true;
  // Thrust: each bound with its own relative slack (as the verifier checks them).
  const bool thrust_bad = thrust_high > opt.limit_tolerance_rel * prob.thrust_max ||
                          thrust_low > opt.limit_tolerance_rel * prob.thrust_min ||
                          tilt_high > opt.limit_tolerance_rel * prob.tilt_max;
  for (int f = 0; f < kFamCount; ++f) {
    const bool bad = f == kFamThrust ? thrust_bad : viol[f] > tol[f];
    if (bad) ok = false;
    if (infeasible_families) infeasible_families[f] = bad;
    if (viol[f] > w) {
      w = viol[f];
      wf = f;
    }
  }
  if (feasible) *feasible = ok;
  if (worst_piece) *worst_piece = wf < 0 ? -1 : viol_piece[wf];
  if (which) {
    if (wf < 0) {
      *which = "none";
    } else if (wf == kFamCorridor) {
      *which = "corridor[" + std::to_string(piece_corridor[static_cast<std::size_t>(viol_piece[wf])]) + "] (piece " +
               std::to_string(viol_piece[wf]) + ")";
    } else {
      *which = std::string(family_name(wf)) + " (piece " + std::to_string(viol_piece[wf]) + ")";
    }
  }
  return w;
}

// ------------------------------------------------------------------------------------------------
namespace {

/// Barycentric-squared coordinates ξ with Σ(ξ_j²/‖ξ‖²) v_j ≈ q (least squares by L-BFGS).
Eigen::VectorXd xi_from_point(const Eigen::Matrix3Xd& V, const Eigen::Vector3d& q) {
  const int n = static_cast<int>(V.cols());
  Eigen::VectorXd xi = Eigen::VectorXd::Ones(n);
  const Eigen::Vector3d centroid = V.rowwise().mean();
  if ((centroid - q).norm() < 1e-12) return xi;
  auto f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    const double s = x.squaredNorm();
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int k = 0; k < n; ++k) p += (x[k] * x[k]) * V.col(k);
    p /= s;
    const Eigen::Vector3d e = p - q;
    const Eigen::Vector3d gq = 2.0 * e;
    const double pg = p.dot(gq);
    for (int k = 0; k < n; ++k) g[k] = 2.0 * x[k] / s * (V.col(k).dot(gq) - pg);
    return e.squaredNorm();
  };
  Lbfgs solver;
  LbfgsParams p;
  p.max_iterations = 200;
  p.g_tol = 1e-12;
  p.rel_cost_tol = 0.0;
  solver.reserve(n, 8);
  solver.minimize(f, xi, p);
  const double nrm = xi.norm();
  if (nrm > 0.0 && std::isfinite(nrm)) xi /= nrm / std::sqrt(static_cast<double>(n));
  return xi;
}

Status validate_problem(const OptimProblem& p) {
  if (p.corridors.empty()) return InvalidArgument("OptimProblem: no corridors");
  for (std::size_t k = 0; k < p.corridors.size(); ++k)
    TN_RETURN_IF_ERROR(validate(p.corridors[k], "OptimProblem: corridors[" + std::to_string(k) + "]"));
  if (!p.pieces_per_corridor.empty()) {
    if (p.pieces_per_corridor.size() != p.corridors.size())
      return InvalidArgument("OptimProblem: pieces_per_corridor has ", p.pieces_per_corridor.size(), " entries for ",
                             p.corridors.size(), " corridors");
    for (int n : p.pieces_per_corridor)
      if (n < 1 || n > 64) return InvalidArgument("OptimProblem: pieces_per_corridor entry ", n, " outside [1, 64]");
  }
  for (const auto* s : {&p.head, &p.tail})
    if (!s->p.allFinite() || !s->v.allFinite() || !s->a.allFinite() || !s->j.allFinite())
      return InvalidArgument("OptimProblem: head/tail state is not finite");
  if (!(p.v_max > 0) || !(p.a_max > 0) || !(p.j_max > 0) || !(p.body_rate_max > 0))
    return InvalidArgument("OptimProblem: v_max, a_max, j_max and body_rate_max must be > 0");
  if (!(p.thrust_min >= 0) || !(p.thrust_max > p.thrust_min))
    return InvalidArgument("OptimProblem: need 0 <= thrust_min < thrust_max, got ", p.thrust_min, ", ", p.thrust_max);
  if (!(p.tilt_max > 0 && p.tilt_max < M_PI / 2))
    return InvalidArgument("OptimProblem: tilt_max = ", p.tilt_max, " rad is outside (0, pi/2)");
  if (!p.corridor_progress.empty()) {
    if (p.corridor_progress.size() != p.corridors.size())
      return InvalidArgument("OptimProblem: corridor_progress has ", p.corridor_progress.size(), " entries for ",
                             p.corridors.size(), " corridors");
    for (const auto& d : p.corridor_progress)
      if (!d.allFinite() || (d.squaredNorm() > 0.0 && std::fabs(d.norm() - 1.0) > 1e-6))
        return InvalidArgument("OptimProblem: a corridor_progress direction is neither unit nor zero");
  }
  if (!p.corridor_kinds.empty() && p.corridor_kinds.size() != p.corridors.size())
    return InvalidArgument("OptimProblem: corridor_kinds has ", p.corridor_kinds.size(), " entries for ",
                           p.corridors.size(), " corridors");
  const bool any_se3 = p.kind == traj::PieceKind::kSE3 || std::find(p.corridor_kinds.begin(), p.corridor_kinds.end(),
                                                                    traj::PieceKind::kSE3) != p.corridor_kinds.end();
  if (any_se3 && !(p.radius > 0 && p.half_height > 0 && p.half_height <= p.radius))
    return InvalidArgument("OptimProblem: SE3 needs 0 < half_height <= radius, got r = ", p.radius,
                           ", h = ", p.half_height);
  return Status::Ok();
}

}  // namespace

TrajectoryOptimizer::TrajectoryOptimizer() : impl_(std::make_unique<Impl>()) {}
TrajectoryOptimizer::~TrajectoryOptimizer() = default;

Status TrajectoryOptimizer::setup(const OptimProblem& problem, const OptimOptions& options) {
  Impl& s = *impl_;
  s.setup_ok = false;
  TN_RETURN_IF_ERROR(options.validate());
  TN_RETURN_IF_ERROR(validate_problem(problem));
  s.prob = problem;
  s.opt = options;
  s.notes.clear();
  const int N = static_cast<int>(problem.corridors.size());
  for (auto& c : s.prob.corridors) c = normalized(c);
  s.b_margin.resize(static_cast<std::size_t>(N));
  for (int k = 0; k < N; ++k)
    s.b_margin[static_cast<std::size_t>(k)] =
        s.prob.corridors[static_cast<std::size_t>(k)].b.array() - options.corridor_margin_m;

  // Pieces and their corridors.
  s.piece_corridor.clear();
  s.piece_se3.clear();
  for (int k = 0; k < N; ++k) {
    const int n = problem.pieces_per_corridor.empty() ? options.default_pieces_per_corridor
                                                      : problem.pieces_per_corridor[static_cast<std::size_t>(k)];
    const traj::PieceKind kind =
        problem.corridor_kinds.empty() ? problem.kind : problem.corridor_kinds[static_cast<std::size_t>(k)];
    for (int i = 0; i < n; ++i) {
      s.piece_corridor.push_back(k);
      s.piece_se3.push_back(kind == traj::PieceKind::kSE3 ? 1 : 0);
    }
  }
  s.M = static_cast<int>(s.piece_corridor.size());
  const int M = s.M;
  if (problem.initial_waypoints.size() > 0 &&
      (problem.initial_waypoints.cols() != M - 1 || !problem.initial_waypoints.allFinite()))
    return InvalidArgument("OptimProblem: initial_waypoints must be 3 x ", M - 1, " finite, got 3 x ",
                           problem.initial_waypoints.cols());
  if (problem.initial_durations.size() > 0) {
    if (problem.initial_durations.size() != M)
      return InvalidArgument("OptimProblem: initial_durations must have ", M, " entries, got ",
                             problem.initial_durations.size());
    for (int i = 0; i < M; ++i)
      if (!(problem.initial_durations[i] > 0) || !std::isfinite(problem.initial_durations[i]))
        return InvalidArgument("OptimProblem: initial_durations[", i, "] = ", problem.initial_durations[i],
                               " must be > 0");
  }

  // Vertex sets: every corridor and every consecutive overlap.
  const double vtol = 1e-7;
  std::vector<Eigen::Matrix3Xd> corr_v(static_cast<std::size_t>(N)), over_v(static_cast<std::size_t>(N));
  for (int k = 0; k < N; ++k)
    corr_v[static_cast<std::size_t>(k)] = vertices(s.prob.corridors[static_cast<std::size_t>(k)], vtol);
  for (int k = 0; k + 1 < N; ++k)
    over_v[static_cast<std::size_t>(k)] = vertices(
        s.prob.corridors[static_cast<std::size_t>(k)].intersected(s.prob.corridors[static_cast<std::size_t>(k + 1)]),
        vtol);
  auto centroid = [](const Eigen::Matrix3Xd& V) -> Eigen::Vector3d { return V.rowwise().mean(); };

  // Anchor points: head, each corridor boundary, tail.
  std::vector<Eigen::Vector3d> anchor(static_cast<std::size_t>(N + 1));
  anchor[0] = problem.head.p;
  anchor[static_cast<std::size_t>(N)] = problem.tail.p;
  for (int k = 0; k + 1 < N; ++k) {
    const auto& ov = over_v[static_cast<std::size_t>(k)];
    const auto& v1 = corr_v[static_cast<std::size_t>(k)];
    const auto& v2 = corr_v[static_cast<std::size_t>(k + 1)];
    Eigen::Vector3d a;
    if (ov.cols() > 0) {
      a = centroid(ov);
    } else {
      s.notes += "corridors " + std::to_string(k) + " and " + std::to_string(k + 1) + " do not overlap; ";
      if (v1.cols() > 0 && v2.cols() > 0)
        a = 0.5 * (centroid(v1) + centroid(v2));
      else if (v1.cols() > 0)
        a = centroid(v1);
      else if (v2.cols() > 0)
        a = centroid(v2);
      else
        a = problem.head.p + (problem.tail.p - problem.head.p) * (k + 1.0) / N;
    }
    anchor[static_cast<std::size_t>(k + 1)] = a;
  }
  // Initial inner waypoints (positions) and their parametrisation polytopes.
  Eigen::Matrix3Xd q0(3, std::max(0, M - 1));
  s.wp.assign(static_cast<std::size_t>(std::max(0, M - 1)), WaypointParam{});
  {
    int w = 0;
    for (int k = 0; k < N; ++k) {
      const int nk = problem.pieces_per_corridor.empty() ? options.default_pieces_per_corridor
                                                         : problem.pieces_per_corridor[static_cast<std::size_t>(k)];
      for (int i = 1; i <= nk; ++i) {
        if (w >= M - 1) break;
        auto& p = s.wp[static_cast<std::size_t>(w)];
        if (i < nk) {  // inside corridor k
          q0.col(w) = anchor[static_cast<std::size_t>(k)] +
                      (anchor[static_cast<std::size_t>(k + 1)] - anchor[static_cast<std::size_t>(k)]) * i / nk;
          p.V = corr_v[static_cast<std::size_t>(k)];
        } else {  // boundary k | k+1
          q0.col(w) = anchor[static_cast<std::size_t>(k + 1)];
          p.V = over_v[static_cast<std::size_t>(k)];
        }
        p.free = p.V.cols() == 0;
        ++w;
      }
    }
  }
  if (problem.initial_waypoints.size() > 0) q0 = problem.initial_waypoints;

  // Variable layout.
  s.off_tau = 0;
  int off = M;
  for (auto& p : s.wp) {
    p.offset = off;
    p.dim = p.free ? 3 : static_cast<int>(p.V.cols());
    off += p.dim;
  }
  s.off_head = problem.free_head_vaj ? off : -1;
  if (problem.free_head_vaj) off += 9;
  s.off_tail = problem.free_tail_vaj ? off : -1;
  if (problem.free_tail_vaj) off += 9;
  s.n = off;

  // Initial durations.
  Eigen::VectorXd T0(M);
  if (problem.initial_durations.size() > 0) {
    T0 = problem.initial_durations;
  } else {
    const double speed = options.initial_speed_fraction * problem.v_max;
    for (int i = 0; i < M; ++i) {
      const Eigen::Vector3d a = i == 0 ? problem.head.p : Eigen::Vector3d(q0.col(i - 1));
      const Eigen::Vector3d b = i == M - 1 ? problem.tail.p : Eigen::Vector3d(q0.col(i));
      T0[i] = std::max((b - a).norm() / speed, 0.1);
    }
  }

  // Workspace.
  TN_RETURN_IF_ERROR(s.minco.set_conditions(problem.head, problem.tail, M));
  s.T.setOnes(M);
  s.dTdtau.setOnes(M);
  s.gradT.setZero(M);
  s.q.setZero(3, std::max(0, M - 1));
  s.gradC.setZero(kD * M, 3);
  s.mg.inner.setZero(3, std::max(0, M - 1));
  s.mg.T.setZero(M);

  // Without a duration guess, rescale the distance-based durations by the common factor λ that
  // minimises ρ λ ΣT + w_E E(λ), E(λ) = E(1) λ⁻⁷ (exact for rest-to-rest ends): λ = (7 w_E E / (ρ ΣT))^(1/8).
  if (problem.initial_durations.size() == 0 && options.weight_time > 0.0 && options.weight_energy > 0.0) {
    if (s.minco.set_parameters(q0, T0).ok()) {
      const double e = s.minco.energy();
      if (e > 0.0 && std::isfinite(e)) {
        const double lambda =
            std::clamp(std::pow(7.0 * options.weight_energy * e / (options.weight_time * T0.sum()), 0.125), 0.1, 10.0);
        T0 *= lambda;
      }
    }
  }

  s.x0.setZero(s.n);
  for (int i = 0; i < M; ++i) s.x0[i] = T_to_tau(T0[i]);
  for (int w = 0; w + 1 < M; ++w) {
    const auto& p = s.wp[static_cast<std::size_t>(w)];
    if (p.free)
      s.x0.segment<3>(p.offset) = q0.col(w);
    else
      s.x0.segment(p.offset, p.dim) = xi_from_point(p.V, q0.col(w));
  }
  if (s.off_head >= 0)
    s.x0.segment<9>(s.off_head) << problem.head.v / s.vaj_scale[0], problem.head.a / s.vaj_scale[1],
        problem.head.j / s.vaj_scale[2];
  if (s.off_tail >= 0)
    s.x0.segment<9>(s.off_tail) << problem.tail.v / s.vaj_scale[0], problem.tail.a / s.vaj_scale[1],
        problem.tail.j / s.vaj_scale[2];

  s.gtmp.setZero(s.n);
  s.lbfgs.reserve(s.n, options.lbfgs_memory);
  s.setup_ok = true;
  return Status::Ok();
}

int TrajectoryOptimizer::dimension() const { return impl_->n; }
const Eigen::VectorXd& TrajectoryOptimizer::initial_x() const { return impl_->x0; }
double TrajectoryOptimizer::cost(const Eigen::VectorXd& x, Eigen::VectorXd& grad) { return impl_->evaluate(x, grad); }

CostTerms TrajectoryOptimizer::last_terms() const {
  const double* t = impl_->terms;
  return {t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8]};
}

traj::Trajectory TrajectoryOptimizer::trajectory(const Eigen::VectorXd& x) {
  impl_->evaluate(x, impl_->gtmp);
  return impl_->output_trajectory();
}

double TrajectoryOptimizer::worst_violation(const traj::Trajectory& t, std::string* which) const {
  return impl_->worst(t, which, nullptr);
}

OptimResult TrajectoryOptimizer::solve() {
  Stopwatch sw;
  OptimResult out;
  Impl& s = *impl_;
  if (!s.setup_ok) {
    out.status = InvalidArgument("TrajectoryOptimizer::solve: setup did not succeed");
    out.summary.stop_reason = out.status.message();
    return out;
  }
  LbfgsParams lp;
  lp.memory = s.opt.lbfgs_memory;
  lp.max_iterations = s.opt.max_iterations;
  lp.g_tol = s.opt.gradient_tolerance;
  lp.rel_cost_tol = s.opt.relative_cost_tolerance;
  lp.max_linesearch = s.opt.max_linesearch;
  Eigen::VectorXd x = s.x0;
  out.summary.initial_cost = s.evaluate(x, s.gtmp);
  out.summary.initial_terms = last_terms();
  const OptimOptions saved = s.opt;
  LbfgsResult r;
  bool feasible = false;
  bool bad[kFamCount];
  for (int round = 0;; ++round) {
    if (s.opt.max_solve_time_s > 0.0) lp.time_limit_s = std::max(1e-6, s.opt.max_solve_time_s - sw.elapsed_s());
    const LbfgsResult rr =
        s.lbfgs.minimize([&](const Eigen::VectorXd& xx, Eigen::VectorXd& g) { return s.evaluate(xx, g); }, x, lp);
    r.status = rr.status;
    r.iterations += rr.iterations;
    r.evaluations += rr.evaluations;
    out.summary.final_cost = s.evaluate(x, s.gtmp);
    out.summary.final_terms = last_terms();
    out.traj = s.output_trajectory();
    out.summary.worst_violation =
        s.worst(out.traj, &out.summary.worst_constraint, &feasible, bad, &out.summary.worst_piece);
    if (feasible || round >= s.opt.max_penalty_escalations || rr.status == LbfgsStatus::kTimeLimit) break;
    // Penalty continuation: raise the weights of the violated constraint families and warm-start.
    const double k = s.opt.penalty_escalation_factor;
    if (bad[kFamCorridor]) s.opt.weight_corridor *= k;
    if (bad[kFamVel]) s.opt.weight_velocity *= k;
    if (bad[kFamAcc]) s.opt.weight_acceleration *= k;
    if (bad[kFamJerk]) s.opt.weight_jerk *= k;
    if (bad[kFamThrust]) s.opt.weight_thrust *= k;
    if (bad[kFamRate]) s.opt.weight_body_rate *= k;
    if (bad[kFamProgress]) s.opt.weight_progress *= k;
    ++out.summary.escalations;
  }
  s.opt = saved;
  out.summary.feasible = feasible;
  out.summary.iterations = r.iterations;
  out.summary.evaluations = r.evaluations + 2 + out.summary.escalations;
  out.summary.duration = out.traj.duration();
  out.summary.converged = r.converged() && feasible;
  out.summary.stop_reason = std::string(to_string(r.status)) + (feasible ? "; feasible" : "; INFEASIBLE");
  if (out.summary.escalations > 0)
    out.summary.stop_reason += "; " + std::to_string(out.summary.escalations) + " penalty escalation(s)";
  if (!s.notes.empty()) out.summary.stop_reason += "; " + s.notes.substr(0, s.notes.size() - 2);
  out.summary.solve_time_ms = 1e3 * sw.elapsed_s();
  return out;
}

OptimResult optimize(const OptimProblem& problem, const OptimOptions& options) {
  Stopwatch sw;
  TrajectoryOptimizer opt;
  const Status st = opt.setup(problem, options);
  if (!st.ok()) {
    OptimResult r;
    r.status = st;
    r.summary.stop_reason = st.message();
    return r;
  }
  const double setup_ms = 1e3 * sw.elapsed_s();
  OptimResult r = opt.solve();
  r.summary.setup_time_ms = setup_ms;
  r.summary.solve_time_ms = 1e3 * sw.elapsed_s();
  return r;
}

}  // namespace tn::optim
