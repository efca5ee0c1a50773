#include "tn/control/qp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tn::control {

const char* to_string(QpStatus s) {
  switch (s) {
    case QpStatus::kSolved:
      return "solved";
    case QpStatus::kMaxIterations:
      return "max-iterations";
    case QpStatus::kInfeasible:
      return "infeasible";
    case QpStatus::kNonConvex:
      return "non-convex";
    case QpStatus::kInvalidInput:
      return "invalid-input";
  }
  return "?";
}

void QpSolver::reserve(int n, int m) {
  n = std::max(n, 0);
  m = std::max(m, 0);
  if (n <= n_cap_ && m <= m_cap_) return;
  n_cap_ = std::max(n, n_cap_);
  m_cap_ = std::max(m, m_cap_);
  const int N = n_cap_ + m_cap_;  // the box solver also runs on (x, s)
  L_.resize(N, N);
  grad_.resize(N);
  dir_.resize(N);
  xtrial_.resize(N);
  rhs_.resize(N);
  hd_.resize(N);
  y_.resize(n_cap_);
  lambda_.resize(m_cap_);
  free_.assign(N, 0);
  free_prev_.assign(N, 0);
  if (m_cap_ > 0) {
    Haug_.resize(N, N);
    gaug_.resize(N);
    lbaug_.resize(N);
    ubaug_.resize(N);
    waug_.resize(N);
    Ax_.resize(m_cap_);
  }
}

namespace {

// In-place Cholesky of the leading nf×nf block of L (lower triangle used). False if not PD.
bool cholesky(Eigen::MatrixXd& L, int nf, double pivot_floor) {
  for (int j = 0; j < nf; ++j) {
    const double d = L(j, j);
    if (!(d > pivot_floor)) return false;
    const double s = std::sqrt(d);
    L(j, j) = s;
    const int below = nf - j - 1;
    if (below == 0) break;
    L.col(j).segment(j + 1, below) /= s;
    for (int k = j + 1; k < nf; ++k) {  // right-looking rank-1 update of the trailing block
      L.col(k).segment(k, nf - k) -= L(k, j) * L.col(j).segment(k, nf - k);
    }
  }
  return true;
}

// Solves (L Lᵀ) v = b in place for the leading nf entries of v.
void cholesky_solve(const Eigen::MatrixXd& L, int nf, Eigen::VectorXd& v) {
  for (int j = 0; j < nf; ++j) {
    v[j] /= L(j, j);
    const int below = nf - j - 1;
    if (below > 0) v.segment(j + 1, below) -= v[j] * L.col(j).segment(j + 1, below);
  }
  for (int j = nf - 1; j >= 0; --j) {
    const int below = nf - j - 1;
    double s = v[j];
    if (below > 0) s -= L.col(j).segment(j + 1, below).dot(v.segment(j + 1, below));
    v[j] = s / L(j, j);
  }
}

bool all_finite(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  // ±∞ is allowed in bounds (handled by the caller); here everything must be finite.
  return M.allFinite();
}

bool no_nan(const Eigen::Ref<const Eigen::VectorXd>& v) { return !v.hasNaN(); }

}  // namespace

QpResult QpSolver::solve_box(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                             const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                             Eigen::Ref<Eigen::VectorXd> x, double g_scale) {
  const int n = static_cast<int>(g.size());
  QpResult r;
  r.status = QpStatus::kMaxIterations;
  r.message = "iteration limit";
  for (int i = 0; i < n; ++i) x[i] = std::clamp(x[i], lb[i], ub[i]);
  double hmax = 0.0;
  for (int i = 0; i < n; ++i) hmax = std::max(hmax, std::abs(H(i, i)));
  const double pivot_floor = 1e-13 * std::max(hmax, 1e-300);
  const double tol = options_.stationarity_tol * (1.0 + g_scale);
  int nf_prev = -1;  // free set of the current factorisation (-1: none)
  auto grad = grad_.head(n);
  auto dir = dir_.head(n);
  auto xt = xtrial_.head(n);
  auto hd = hd_.head(n);

  for (int it = 0; it < options_.max_iterations; ++it) {
    grad.noalias() = H * x;
    grad += g;
    // Free set: not at a bound, or at a bound with the gradient pointing inwards.
    int nf = 0;
    double gfree = 0.0;
    for (int i = 0; i < n; ++i) {
      const bool at_lo = x[i] <= lb[i], at_hi = x[i] >= ub[i];
      const bool clamped = (at_lo && at_hi) || (at_lo && grad[i] > 0.0) || (at_hi && grad[i] < 0.0);
      if (!clamped) {
        free_[nf++] = i;
        gfree = std::max(gfree, std::abs(grad[i]));
      }
    }
    if (gfree <= tol) {
      r.status = QpStatus::kSolved;
      r.message = "KKT conditions met";
      break;
    }
    r.iterations = it + 1;
    // Newton direction on the free set; drop at-bound free variables whose Newton component points
    // outwards (the projection would cut it and the step would not be a descent step) and redo.
    bool newton_ok = false;
    for (int refine = 0; refine <= n; ++refine) {
      bool same = nf == nf_prev;
      for (int a = 0; same && a < nf; ++a) same = free_[a] == free_prev_[a];
      if (!same) {
        for (int b = 0; b < nf; ++b)
          for (int a = b; a < nf; ++a) L_(a, b) = H(free_[a], free_[b]);
        ++r.factorizations;
        if (!cholesky(L_, nf, pivot_floor)) {
          nf_prev = -1;
          break;
        }
        std::copy(free_.begin(), free_.begin() + nf, free_prev_.begin());
        nf_prev = nf;
      }
      for (int a = 0; a < nf; ++a) rhs_[a] = -grad[free_[a]];
      cholesky_solve(L_, nf, rhs_);
      int kept = 0;
      for (int a = 0; a < nf; ++a) {
        const int i = free_[a];
        const bool out = (x[i] <= lb[i] && rhs_[a] < 0.0) || (x[i] >= ub[i] && rhs_[a] > 0.0);
        if (!out) free_[kept++] = i;
      }
      if (kept == nf) {
        newton_ok = true;
        break;
      }
      nf = kept;
      if (nf == 0) break;
    }
    dir.setZero();
    double slope = 0.0;
    if (newton_ok) {
      for (int a = 0; a < nf; ++a) dir[free_[a]] = rhs_[a];
      slope = grad.dot(dir);
    }
    if (!newton_ok || !(slope < 0.0)) {
      // Steepest descent on the (sign-rule) free set with the exact step length along −z.
      dir.setZero();
      bool unbounded = false;
      for (int i = 0; i < n; ++i) {
        const bool at_lo = x[i] <= lb[i], at_hi = x[i] >= ub[i];
        const bool clamped = (at_lo && at_hi) || (at_lo && grad[i] > 0.0) || (at_hi && grad[i] < 0.0);
        if (!clamped) dir[i] = -grad[i];
        // H_ii = 0 with H ⪰ 0 means column i is zero: f is linear in x_i, unbounded without a bound.
        if (!clamped && std::abs(H(i, i)) <= 1e-14 * hmax && grad[i] != 0.0 &&
            ((grad[i] < 0.0 && !std::isfinite(ub[i])) || (grad[i] > 0.0 && !std::isfinite(lb[i]))))
          unbounded = true;
      }
      if (unbounded) {
        r.status = QpStatus::kNonConvex;
        r.message = "unbounded below: a variable without curvature or bound in its descent direction";
        break;
      }
      hd.noalias() = H * dir;
      const double curv = dir.dot(hd);
      const double gg = dir.squaredNorm();
      if (curv > 1e-14 * hmax * gg) {
        dir *= gg / curv;  // exact minimiser along −z
      } else {
        // No curvature: go as far as the farthest finite bound along −z (the arc is clipped there).
        double tmax = 0.0;
        bool bounded = true;
        for (int i = 0; i < n && bounded; ++i) {
          if (dir[i] > 0.0) {
            if (std::isfinite(ub[i]))
              tmax = std::max(tmax, (ub[i] - x[i]) / dir[i]);
            else
              bounded = false;
          } else if (dir[i] < 0.0) {
            if (std::isfinite(lb[i]))
              tmax = std::max(tmax, (lb[i] - x[i]) / dir[i]);
            else
              bounded = false;
          }
        }
        if (!bounded || !(tmax > 0.0)) {
          r.status = QpStatus::kNonConvex;
          r.message = "unbounded: no curvature along the projected gradient and no bound";
          break;
        }
        dir *= tmax;
      }
    }
    // Projected back-tracking line search (Armijo along the projection arc).
    double alpha = 1.0;
    bool accepted = false;
    for (int ls = 0; ls < options_.max_line_search; ++ls) {
      for (int i = 0; i < n; ++i) xt[i] = std::clamp(x[i] + alpha * dir[i], lb[i], ub[i]) - x[i];  // step Δ
      const double lin = grad.dot(xt);
      hd.noalias() = H * xt;
      const double quad = 0.5 * xt.dot(hd);
      if (lin + quad <= options_.armijo * lin && lin < 0.0) {
        accepted = true;
        break;
      }
      if (lin >= 0.0 && xt.lpNorm<Eigen::Infinity>() == 0.0) break;
      alpha *= 0.5;
    }
    if (!accepted) {
      r.status = QpStatus::kMaxIterations;
      r.message = "line search failed (no further decrease at round-off level)";
      break;
    }
    x += xt;
  }
  return r;
}

void QpSolver::box_residuals(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                             const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                             const Eigen::Ref<const Eigen::VectorXd>& x, QpResult& r) {
  // grad_ must hold z = Hx + g (+ Aᵀλ) on entry.
  const int n = static_cast<int>(x.size());
  double stat = 0.0, prim = 0.0, comp = 0.0, sign = 0.0;
  for (int i = 0; i < n; ++i) {
    const double z = grad_[i];
    const bool at_lo = x[i] <= lb[i], at_hi = x[i] >= ub[i];
    double y = 0.0;
    if (at_lo && at_hi)
      y = z;
    else if (at_lo)
      y = std::max(z, 0.0);
    else if (at_hi)
      y = std::min(z, 0.0);
    y_[i] = y;
    stat = std::max(stat, std::abs(z - y));
    prim = std::max({prim, lb[i] - x[i], x[i] - ub[i]});
    if (y > 0.0) comp = std::max(comp, y * std::abs(x[i] - lb[i]));
    if (y < 0.0) comp = std::max(comp, -y * std::abs(ub[i] - x[i]));
    if ((y > 0.0 && !at_lo) || (y < 0.0 && !at_hi)) sign = std::max(sign, std::abs(y));
  }
  r.stationarity = stat;
  r.primal_residual = std::max(r.primal_residual, prim);
  r.complementarity = std::max(r.complementarity, comp);
  r.dual_sign = std::max(r.dual_sign, sign);
  hd_.head(n).noalias() = H * x;
  r.objective = 0.5 * x.dot(hd_.head(n)) + g.dot(x);
}

QpResult QpSolver::solve(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                         const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                         Eigen::VectorXd& x) {
  QpResult r;
  const int n = static_cast<int>(g.size());
  if (H.rows() != n || H.cols() != n || lb.size() != n || ub.size() != n) {
    r.message = "dimension mismatch";
    return r;
  }
  if (!all_finite(H) || !all_finite(g) || !no_nan(lb) || !no_nan(ub)) {
    r.message = "non-finite H or g, or NaN bounds";
    return r;
  }
  for (int i = 0; i < n; ++i)
    if (lb[i] > ub[i]) {
      r.status = QpStatus::kInfeasible;
      r.message = "lb > ub";
      r.primal_residual = std::max(r.primal_residual, lb[i] - ub[i]);
    }
  if (r.status == QpStatus::kInfeasible) return r;
  reserve(n, 0);
  if (x.size() != n) x = Eigen::VectorXd::Zero(n);
  if (x.hasNaN()) x.setZero();
  r = solve_box(H, g, lb, ub, x, g.lpNorm<Eigen::Infinity>());
  grad_.head(n).noalias() = H * x;
  grad_.head(n) += g;
  box_residuals(H, g, lb, ub, x, r);
  return r;
}

QpResult QpSolver::solve(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
                         const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                         const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& lA,
                         const Eigen::Ref<const Eigen::VectorXd>& uA, Eigen::VectorXd& x) {
  const int n = static_cast<int>(g.size());
  const int m = static_cast<int>(A.rows());
  if (m == 0) return solve(H, g, lb, ub, x);
  QpResult r;
  if (H.rows() != n || H.cols() != n || lb.size() != n || ub.size() != n || A.cols() != n || lA.size() != m ||
      uA.size() != m) {
    r.message = "dimension mismatch";
    return r;
  }
  if (!all_finite(H) || !all_finite(g) || !all_finite(A) || !no_nan(lb) || !no_nan(ub) || !no_nan(lA) || !no_nan(uA)) {
    r.message = "non-finite H, g or A, or NaN bounds";
    return r;
  }
  for (int i = 0; i < n; ++i)
    if (lb[i] > ub[i]) r.status = QpStatus::kInfeasible;
  for (int j = 0; j < m; ++j)
    if (lA[j] > uA[j]) r.status = QpStatus::kInfeasible;
  if (r.status == QpStatus::kInfeasible) {
    r.message = "lb > ub or lA > uA";
    return r;
  }
  reserve(n, m);
  if (x.size() != n) x = Eigen::VectorXd::Zero(n);
  if (x.hasNaN()) x.setZero();
  const int N = n + m;
  auto H2 = Haug_.topLeftCorner(N, N);
  auto g2 = gaug_.head(N);
  auto w = waug_.head(N);
  auto lam = lambda_.head(m);
  auto Ax = Ax_.head(m);
  lbaug_.head(n) = lb;
  lbaug_.segment(n, m) = lA;
  ubaug_.head(n) = ub;
  ubaug_.segment(n, m) = uA;
  for (int i = 0; i < n; ++i) w[i] = std::clamp(x[i], lb[i], ub[i]);
  Ax.noalias() = A * w.head(n);
  for (int j = 0; j < m; ++j) w[n + j] = std::clamp(Ax[j], lA[j], uA[j]);
  lam.setZero();
  double rho = options_.al_rho;
  double res_prev = std::numeric_limits<double>::infinity();
  const double g_scale = g.lpNorm<Eigen::Infinity>();
  bool rebuild = true;
  QpResult inner;
  for (int outer = 0; outer < options_.al_max_outer; ++outer) {
    if (rebuild) {
      H2.topLeftCorner(n, n).noalias() = rho * (A.transpose() * A);
      H2.topLeftCorner(n, n) += H;
      H2.block(n, 0, m, n) = -rho * A;
      H2.block(0, n, n, m) = -rho * A.transpose();
      H2.bottomRightCorner(m, m).setIdentity();
      H2.bottomRightCorner(m, m) *= rho;
      rebuild = false;
    }
    g2.head(n).noalias() = A.transpose() * lam;
    g2.head(n) += g;
    g2.tail(m) = -lam;
    inner = solve_box(H2, g2, lbaug_.head(N), ubaug_.head(N), w, g_scale);
    r.iterations += inner.iterations;
    r.factorizations += inner.factorizations;
    r.outer_iterations = outer + 1;
    Ax.noalias() = A * w.head(n);
    double res = 0.0;
    for (int j = 0; j < m; ++j) res = std::max(res, std::abs(Ax[j] - w[n + j]));
    lam += rho * (Ax - w.tail(m));
    if (inner.status == QpStatus::kNonConvex) {
      r.status = QpStatus::kNonConvex;
      r.message = inner.message;
      break;
    }
    if (res <= options_.al_primal_tol && inner.status == QpStatus::kSolved) {
      r.status = QpStatus::kSolved;
      r.message = "KKT conditions met";
      break;
    }
    if (res > 0.25 * res_prev && rho < options_.al_rho_max) {
      rho = std::min(rho * 10.0, options_.al_rho_max);
      rebuild = true;
    }
    res_prev = res;
    r.status = QpStatus::kMaxIterations;
    r.message = "constraints not met within the outer iteration limit (possibly infeasible)";
  }
  x = w.head(n);
  // Residuals of the original problem with multipliers λ (and y from the sign rule).
  grad_.head(n).noalias() = H * x;
  grad_.head(n) += g;
  grad_.head(n).noalias() += A.transpose() * lam;
  box_residuals(H, g, lb, ub, x, r);
  Ax.noalias() = A * x;
  double prim = r.primal_residual, comp = 0.0, sign = 0.0;
  for (int j = 0; j < m; ++j) {
    prim = std::max({prim, lA[j] - Ax[j], Ax[j] - uA[j]});
    const double l = lam[j];
    if (l > 0.0) comp = std::max(comp, l * std::abs(uA[j] - Ax[j]));
    if (l < 0.0) comp = std::max(comp, -l * std::abs(Ax[j] - lA[j]));
    (void)sign;
  }
  r.primal_residual = prim;
  r.complementarity = std::max(r.complementarity, comp);
  return r;
}

}  // namespace tn::control
