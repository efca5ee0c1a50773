#include "tn/trajectory/poly.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>

namespace tn::traj::poly {
namespace {

using CompanionMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDegree, kMaxDegree>;

constexpr int kMaxCandidates = 2 * kMaxDegree + 2;

// Critical times of |p^(d) + offset|² on [0, T] into a fixed buffer; returns the count.
int critical_times(const Piece& piece, int d, const Eigen::Vector3d& offset, std::array<double, kMaxCandidates>& buf) {
  int n = 0;
  const double T = piece.duration;
  buf[n++] = 0.0;
  buf[n++] = T;
  if (d < 0 || d >= kOrder || !(T > 0)) return n;
  // d/dt |f|² / 2 = Σ_axis f·f' with f = p^(d) + offset: degree (7−d) + (6−d).
  std::array<double, kNumCoeffs> f{}, fd{};
  std::array<double, 2 * kNumCoeffs> prod{};
  const int nf = kNumCoeffs - d, nfd = kNumCoeffs - d - 1;
  for (int axis = 0; axis < 3; ++axis) {
    derivative_coeffs(piece, axis, d, f.data());
    derivative_coeffs(piece, axis, d + 1, fd.data());
    f[0] += offset[axis];
    for (int i = 0; i < nf; ++i)
      for (int k = 0; k < nfd; ++k) prod[i + k] += f[i] * fd[k];
  }
  thread_local std::vector<double> roots;  // grows once to ≤ kMaxDegree entries
  roots.reserve(kMaxDegree);
  real_roots(std::span<const double>(prod.data(), nf + nfd - 1), 0.0, T, roots);
  for (double r : roots) buf[n++] = r;
  std::sort(buf.begin(), buf.begin() + n);
  return n;
}

template <typename Better>
double extreme_norm(const Piece& piece, int d, double* t_at, const Eigen::Vector3d& offset, Better better) {
  std::array<double, kMaxCandidates> buf;
  const int n = critical_times(piece, d, offset, buf);
  double best = (piece.derivative(buf[0], d) + offset).norm(), best_t = buf[0];
  for (int i = 1; i < n; ++i) {
    const double v = (piece.derivative(buf[i], d) + offset).norm();
    if (better(v, best)) {
      best = v;
      best_t = buf[i];
    }
  }
  if (t_at) *t_at = best_t;
  return best;
}

}  // namespace

double eval(std::span<const double> c, double t) {
  double r = 0.0;
  for (std::size_t k = c.size(); k-- > 0;) r = r * t + c[k];
  return r;
}

bool real_roots(std::span<const double> c, double lo, double hi, std::vector<double>& out) {
  out.clear();
  int n = static_cast<int>(c.size()) - 1;
  while (n > 0 && c[n] == 0.0) --n;
  if (n > kMaxDegree) return false;
  if (n <= 0 || !(hi > lo)) return true;
  // q(τ) = p(lo + w·τ), τ ∈ [0, 1]: a Taylor shift by lo then a scaling by w keeps the companion
  // matrix well conditioned for roots inside the interval.
  std::array<double, kMaxDegree + 1> b{};
  for (int k = 0; k <= n; ++k) b[k] = c[k];
  if (lo != 0.0) {
    for (int i = 0; i < n; ++i)
      for (int k = n - 1; k >= i; --k) b[k] += lo * b[k + 1];
  }
  const double w = hi - lo;
  double wk = 1.0, mag = 0.0;
  for (int k = 0; k <= n; ++k, wk *= w) {
    b[k] *= wk;
    mag = std::max(mag, std::abs(b[k]));
  }
  if (!(mag > 0.0) || !std::isfinite(mag)) return true;
  while (n > 0 && std::abs(b[n]) <= 1e-13 * mag) --n;
  if (n == 0) return true;
  const std::span<const double> q(b.data(), n + 1);

  std::array<double, kMaxDegree> tau{};
  int m = 0;
  if (n == 1) {
    tau[m++] = -b[0] / b[1];
  } else {
    CompanionMatrix C = CompanionMatrix::Zero(n, n);
    for (int i = 1; i < n; ++i) C(i, i - 1) = 1.0;
    for (int i = 0; i < n; ++i) C(i, n - 1) = -b[i] / b[n];
    Eigen::EigenSolver<CompanionMatrix> es(C, /*computeEigenvectors=*/false);
    if (es.info() != Eigen::Success) return true;
    const auto& ev = es.eigenvalues();
    for (int i = 0; i < n; ++i) {
      // Generous on the imaginary part: a near-double real root splits into a complex pair with
      // |Im| ~ sqrt(eps); an extra candidate is harmless, a missed one is not.
      if (std::abs(ev[i].imag()) <= 1e-5 * (1.0 + std::abs(ev[i]))) tau[m++] = ev[i].real();
    }
  }
  std::array<double, kMaxDegree> dq{};
  for (int k = 1; k <= n; ++k) dq[k - 1] = k * b[k];
  const std::span<const double> dqs(dq.data(), n);
  for (int i = 0; i < m; ++i) {
    double x = tau[i];
    if (x < -1e-6 || x > 1.0 + 1e-6) continue;
    x = std::clamp(x, 0.0, 1.0);
    double fx = eval(q, x);
    for (int it = 0; it < 4; ++it) {  // Newton polish, kept only while it improves
      const double dfx = eval(dqs, x);
      if (dfx == 0.0) break;
      const double xn = std::clamp(x - fx / dfx, 0.0, 1.0);
      const double fn = eval(q, xn);
      if (!(std::abs(fn) < std::abs(fx))) break;
      x = xn;
      fx = fn;
    }
    out.push_back(lo + w * x);
  }
  std::sort(out.begin(), out.end());
  return true;
}

int derivative_coeffs(const Piece& piece, int axis, int d, double* out) {
  if (d < 0 || d > kOrder) return 0;
  for (int k = d; k <= kOrder; ++k) {
    double f = 1.0;
    for (int m = 0; m < d; ++m) f *= static_cast<double>(k - m);
    out[k - d] = f * piece.coeffs(axis, k);
  }
  return kNumCoeffs - d;
}

double max_derivative_norm(const Piece& piece, int d, double* t_at, const Eigen::Vector3d& offset) {
  return extreme_norm(piece, d, t_at, offset, [](double a, double b) { return a > b; });
}

double min_derivative_norm(const Piece& piece, int d, double* t_at, const Eigen::Vector3d& offset) {
  return extreme_norm(piece, d, t_at, offset, [](double a, double b) { return a < b; });
}

double max_derivative_norm_bound(const Piece& piece, int d, int subdivisions) {
  if (d < 0 || d > kOrder) return 0.0;
  const int n = kOrder - d;  // degree of p^(d)
  const int S = std::max(1, subdivisions);
  const double h = piece.duration / S;
  // Binomial coefficients C(i, k), i ≤ 7.
  double C[kNumCoeffs][kNumCoeffs] = {};
  for (int i = 0; i <= n; ++i) {
    C[i][0] = 1.0;
    for (int k = 1; k <= i; ++k) C[i][k] = C[i - 1][k - 1] + (k < i ? C[i - 1][k] : 0.0);
  }
  std::array<Eigen::Vector3d, kNumCoeffs> c;  // monomial coefficients of p^(d) in t
  for (int k = 0; k <= n; ++k) {
    double f = 1.0;
    for (int m = 0; m < d; ++m) f *= static_cast<double>(k + d - m);
    c[k] = f * piece.coeffs.col(k + d);
  }
  double best = 0.0;
  for (int s = 0; s < S; ++s) {
    // Taylor shift to the sub-interval start, then scale to τ ∈ [0, 1].
    std::array<Eigen::Vector3d, kNumCoeffs> a = c;
    const double t0 = s * h;
    if (t0 != 0.0) {
      for (int i = 0; i < n; ++i)
        for (int k = n - 1; k >= i; --k) a[k] += t0 * a[k + 1];
    }
    double hk = 1.0;
    for (int k = 0; k <= n; ++k, hk *= h) a[k] *= hk;
    for (int i = 0; i <= n; ++i) {  // Bernstein control point b_i = Σ_{k≤i} C(i,k)/C(n,k)·a_k
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      for (int k = 0; k <= i; ++k) b += (C[i][k] / C[n][k]) * a[k];
      best = std::max(best, b.norm());
    }
  }
  return best * (1.0 + 1e-12);
}

void norm_critical_times(const Piece& piece, int d, const Eigen::Vector3d& offset, std::vector<double>& out) {
  std::array<double, kMaxCandidates> buf;
  const int n = critical_times(piece, d, offset, buf);
  out.assign(buf.begin(), buf.begin() + n);
}

}  // namespace tn::traj::poly
