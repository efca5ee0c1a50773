#include "tn/trajectory/lqmt.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "tn/trajectory/poly.hpp"

namespace tn::traj {
namespace {

// Snap-cost Gram matrix in normalised time: the integral over [0, 1] of (d4q/dtau4)^2 equals u^T H u
// for the degree-7 q(tau) with u = (q, q', q'', q''' at tau = 0, then the same at tau = 1).
// Exact integers, derived with rational arithmetic from H = B^T S B (B the inverse boundary matrix
// of the monomial basis, S_ml = m!/(m-4)! * l!/(l-4)! / (m+l-7)).
constexpr double kH[8][8] = {{100800, 50400, 10080, 840, -100800, 50400, -10080, 840},
                             {50400, 25920, 5400, 480, -50400, 24480, -4680, 360},
                             {10080, 5400, 1200, 120, -10080, 4680, -840, 60},
                             {840, 480, 120, 16, -840, 360, -60, 4},
                             {-100800, -50400, -10080, -840, 100800, -50400, 10080, -840},
                             {50400, 24480, 4680, 360, -50400, 25920, -5400, 480},
                             {-10080, -4680, -840, -60, 10080, -5400, 1200, -120},
                             {840, 360, 60, 4, -840, 480, -120, 16}};

// Inverse of the end-condition matrix M_kj = (4+j)!/(4+j-k)! (rows: value and 1st..3rd derivative
// at tau = 1 of tau^4..tau^7): maps the normalised end residual to the normalised coefficients.
constexpr double kMinv[4][4] = {
    {35, -15, 2.5, -1.0 / 6.0}, {-84, 39, -7, 0.5}, {70, -34, 6.5, -0.5}, {-20, 10, -2, 1.0 / 6.0}};

constexpr int kExp[8] = {0, 1, 2, 3, 0, 1, 2, 3};  // power of T in u_i

// Boundary values (relative to from.p, which the cost does not depend on) for one axis.
std::array<double, 8> boundary(const State& from, const State& to, int axis) {
  return {0.0, from.v[axis], from.a[axis], from.j[axis], to.p[axis] - from.p[axis], to.v[axis], to.a[axis], to.j[axis]};
}

bool finite_state(const State& s) { return s.p.allFinite() && s.v.allFinite() && s.a.allFinite() && s.j.allFinite(); }

Piece make_piece(const State& from, const State& to, double T) {
  Piece piece;
  piece.duration = T;
  piece.kind = PieceKind::kR3;
  if (!(T > 0) || !std::isfinite(T)) return piece;
  const double T2 = T * T, T3 = T2 * T;
  for (int axis = 0; axis < 3; ++axis) {
    const double p0 = from.p[axis], v0 = from.v[axis], a0 = from.a[axis], j0 = from.j[axis];
    // End-state residual of the start's cubic, in normalised time (m-th derivative times T^m).
    const double r[4] = {to.p[axis] - (p0 + v0 * T + a0 * T2 / 2 + j0 * T3 / 6),
                         (to.v[axis] - (v0 + a0 * T + j0 * T2 / 2)) * T, (to.a[axis] - (a0 + j0 * T)) * T2,
                         (to.j[axis] - j0) * T3};
    piece.coeffs(axis, 0) = p0;
    piece.coeffs(axis, 1) = v0;
    piece.coeffs(axis, 2) = a0 / 2;
    piece.coeffs(axis, 3) = j0 / 6;
    double Tk = T3 * T;
    for (int k = 0; k < 4; ++k, Tk *= T) {
      double x = 0.0;
      for (int m = 0; m < 4; ++m) x += kMinv[k][m] * r[m];
      piece.coeffs(axis, 4 + k) = x / Tk;
    }
  }
  return piece;
}

}  // namespace

double LqmtCost::snap_cost(double T) const {
  double s = 0.0;
  for (int k = 6; k >= 0; --k) s = s * T + P[k];  // Σ P_k T^k
  return s / std::pow(T, 7);
}

double LqmtCost::derivative(double T) const {
  double s = 0.0;
  for (int k = 6; k >= 0; --k) s = s * T + (k - 7) * P[k];
  return rho + s / std::pow(T, 8);
}

LqmtCost lqmt_cost(const State& from, const State& to, const LqmtOptions& opts) {
  LqmtCost c;
  c.rho = opts.rho;
  for (int axis = 0; axis < 3; ++axis) {
    const auto x = boundary(from, to, axis);
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j < 8; ++j) c.P[kExp[i] + kExp[j]] += kH[i][j] * x[i] * x[j];
  }
  return c;
}

Piece min_snap_fixed_time(const State& from, const State& to, double T) { return make_piece(from, to, T); }

double snap_cost(const Piece& piece) {
  const double T = piece.duration;
  double total = 0.0;
  for (int axis = 0; axis < 3; ++axis) {
    double s[4];
    poly::derivative_coeffs(piece, axis, 4, s);
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 4; ++k) total += s[i] * s[k] * std::pow(T, i + k + 1) / (i + k + 1);
  }
  return total;
}

Expected<double> lqmt_optimal_time(const State& from, const State& to, const LqmtOptions& opts) {
  if (!(opts.rho > 0) || !std::isfinite(opts.rho)) return InvalidArgument("lqmt: rho = ", opts.rho, " must be > 0");
  if (!finite_state(from) || !finite_state(to)) return InvalidArgument("lqmt: boundary states must be finite");
  const LqmtCost cost = lqmt_cost(from, to, opts);
  double pmax = 0.0;
  for (double p : cost.P) pmax = std::max(pmax, std::abs(p));
  if (!(pmax > 0.0)) {
    return InvalidArgument("lqmt: start and goal states coincide at rest; the optimum is T -> 0");
  }
  // ρ·T⁸ + Σ_k (k−7)·P_k·T^k = 0; every root lies within Fujiwara's bound 2·max |c_k/c_8|^(1/(8−k)).
  std::array<double, 9> c{};
  double bound = 0.0;
  for (int k = 0; k <= 6; ++k) {
    c[k] = (k - 7) * cost.P[k];
    bound = std::max(bound, std::pow(std::abs(c[k]) / opts.rho, 1.0 / (8 - k)));
  }
  c[8] = opts.rho;
  bound *= 2.0;
  std::vector<double> roots;
  roots.reserve(poly::kMaxDegree);
  poly::real_roots(c, 0.0, bound, roots);
  double best_T = std::numeric_limits<double>::quiet_NaN(), best_J = std::numeric_limits<double>::infinity();
  for (double T : roots) {
    if (!(T > 0)) continue;
    // Newton polish on dJ/dT = 0 (J'' from a central difference of J').
    for (int it = 0; it < 3; ++it) {
      const double h = 1e-6 * T, d = cost.derivative(T);
      const double dd = (cost.derivative(T + h) - cost.derivative(T - h)) / (2 * h);
      if (!(dd > 0)) break;
      const double Tn = T - d / dd;
      if (!(Tn > 0) || std::abs(cost.derivative(Tn)) >= std::abs(d)) break;
      T = Tn;
    }
    const double J = cost(T);
    if (J < best_J) {
      best_J = J;
      best_T = T;
    }
  }
  if (!std::isfinite(best_T)) {
    // Should not happen (J → ∞ at both ends, so a stationary point exists); a log-grid search
    // keeps us honest if the eigenvalue solver ever misses it.
    for (double T = 1e-4; T < std::max(1e4, bound); T *= 1.01) {
      const double J = cost(T);
      if (J < best_J) {
        best_J = J;
        best_T = T;
      }
    }
    if (!std::isfinite(best_T)) return Error(ErrorCode::kFailed, "lqmt: no positive stationary duration found");
  }
  return best_T;
}

Expected<Piece> lqmt(const State& from, const State& to, const LqmtOptions& opts) {
  auto T = lqmt_optimal_time(from, to, opts);
  if (!T) return T.status();
  return make_piece(from, to, *T);
}

Expected<Piece> lqmt_feasible(const State& from, const State& to, const KinematicLimits& limits,
                              const LqmtFeasibleOptions& opts) {
  if (!(limits.v_max_mps > 0) || !(limits.a_max_mps2 > 0))
    return InvalidArgument("lqmt_feasible: v_max and a_max must be > 0");
  auto T0 = lqmt_optimal_time(from, to, opts.lqmt);
  if (!T0) return T0.status();
  const auto violation = [&](const Piece& p) -> const char* {
    if (poly::max_derivative_norm(p, 1) > limits.v_max_mps) return "v_max";
    if (poly::max_derivative_norm(p, 2) > limits.a_max_mps2) return "a_max";
    if (limits.j_max_mps3 > 0 && poly::max_derivative_norm(p, 3) > limits.j_max_mps3) return "j_max";
    return nullptr;
  };
  Piece piece = make_piece(from, to, *T0);
  const char* why = violation(piece);
  if (!why) return piece;
  double lo = *T0, hi = *T0;
  Piece good;
  bool found = false;
  while (hi < opts.max_time_factor * *T0) {
    lo = hi;
    hi *= 1.25;
    good = make_piece(from, to, hi);
    why = violation(good);
    if (!why) {
      found = true;
      break;
    }
  }
  if (!found) {
    return Error(ErrorCode::kFailed, "lqmt_feasible: ", why, " is violated for every duration up to ",
                 opts.max_time_factor, " x T* = ", hi, " s");
  }
  while (hi - lo > opts.time_tol_s) {
    const double mid = 0.5 * (lo + hi);
    Piece p = make_piece(from, to, mid);
    if (violation(p)) {
      lo = mid;
    } else {
      hi = mid;
      good = p;
    }
  }
  return good;
}

}  // namespace tn::traj
