// Seidel's randomized incremental LP for d <= 4 (idea: R. Seidel 1991; the hyperplane projection
// through a Householder basis is the usual way to implement it, e.g. in GCOPTER's sdlp — our own
// implementation). Each recursion level works in the local coordinates z of the hyperplane of the
// constraint that was violated: y = y0 + Q z with Q an orthonormal basis of that hyperplane.
#include "tn/corridor/lp.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <vector>

namespace tn::corridor {

const char* to_string(LpStatus s) {
  switch (s) {
    case LpStatus::kOptimal:
      return "optimal";
    case LpStatus::kInfeasible:
      return "infeasible";
    case LpStatus::kUnbounded:
      return "unbounded";
  }
  return "?";
}

namespace {

constexpr int kMaxDim = 4;
constexpr double kTinyNormal = 1e-12;

struct Level {
  std::vector<double> a;  // m × dim, row-major
  std::vector<double> b;
  int m = 0;
};

class Seidel {
 public:
  Seidel(int dim, double box, double tol) : dim_(dim), box_(box), tol_(tol) {}

  std::vector<Level>& levels() { return levels_; }

  // Maximise c·z over the constraints of level `k` (dimension k, m rows) inside |z_j| <= box_.
  bool solve(int k, const double* c, double* z) {
    Level& L = levels_[k];
    if (k == 1) return solve_1d(L, c[0], z);
    for (int j = 0; j < k; ++j) z[j] = c[j] > 0 ? box_ : (c[j] < 0 ? -box_ : 0.0);
    for (int i = 0; i < L.m; ++i) {
      const double* ai = &L.a[static_cast<std::size_t>(i) * k];
      const double bi = L.b[i];
      double ax = 0, an2 = 0;
      for (int j = 0; j < k; ++j) {
        ax += ai[j] * z[j];
        an2 += ai[j] * ai[j];
      }
      const double an = std::sqrt(an2);
      if (ax <= bi + tol_ * (1.0 + std::abs(bi))) continue;
      if (an < kTinyNormal) return false;  // 0 <= b violated
      // Orthonormal basis of a_i^⊥ from a Householder reflection; y0 = closest point of the plane.
      double u[kMaxDim] = {};
      int p = 0;
      for (int j = 0; j < k; ++j) {
        u[j] = ai[j] / an;
        if (std::abs(u[j]) > std::abs(u[p])) p = j;
      }
      double v[kMaxDim] = {};
      for (int j = 0; j < k; ++j) v[j] = u[j];
      v[p] += u[p] >= 0 ? 1.0 : -1.0;
      double vv = 0;
      for (int j = 0; j < k; ++j) vv += v[j] * v[j];
      // Q columns: H e_q for q != p, H = I - 2 v v^T / vv.
      double Q[kMaxDim][kMaxDim - 1];
      for (int q = 0, col = 0; q < k; ++q) {
        if (q == p) continue;
        for (int j = 0; j < k; ++j) Q[j][col] = (j == q ? 1.0 : 0.0) - 2.0 * v[j] * v[q] / vv;
        ++col;
      }
      double y0[kMaxDim];
      for (int j = 0; j < k; ++j) y0[j] = u[j] * (bi / an);
      // Project constraints 0..i-1 and the objective.
      Level& S = levels_[k - 1];
      S.m = i;
      const int ks = k - 1;
      if (S.a.size() < static_cast<std::size_t>(i) * ks) S.a.resize(static_cast<std::size_t>(i) * ks);
      if (S.b.size() < static_cast<std::size_t>(i)) S.b.resize(i);
      for (int r = 0; r < i; ++r) {
        const double* ar = &L.a[static_cast<std::size_t>(r) * k];
        double ay0 = 0;
        for (int j = 0; j < k; ++j) ay0 += ar[j] * y0[j];
        for (int col = 0; col < ks; ++col) {
          double s = 0;
          for (int j = 0; j < k; ++j) s += ar[j] * Q[j][col];
          S.a[static_cast<std::size_t>(r) * ks + col] = s;
        }
        S.b[r] = L.b[r] - ay0;
      }
      double cs[kMaxDim - 1];
      for (int col = 0; col < ks; ++col) {
        double s = 0;
        for (int j = 0; j < k; ++j) s += c[j] * Q[j][col];
        cs[col] = s;
      }
      double zs[kMaxDim - 1];
      if (!solve(ks, cs, zs)) return false;
      for (int j = 0; j < k; ++j) {
        double s = y0[j];
        for (int col = 0; col < ks; ++col) s += Q[j][col] * zs[col];
        z[j] = s;
      }
      // Move-to-front: a constraint that was violated once tends to bind; checking it first makes
      // later violations (and projections) rarer. The processed set {0..i} is unchanged.
      if (i > 0) {
        std::rotate(L.a.begin(), L.a.begin() + static_cast<std::ptrdiff_t>(i) * k,
                    L.a.begin() + static_cast<std::ptrdiff_t>(i + 1) * k);
        std::rotate(L.b.begin(), L.b.begin() + i, L.b.begin() + i + 1);
      }
    }
    return true;
  }

 private:
  bool solve_1d(const Level& L, double c, double* z) const {
    double lo = -box_, hi = box_;
    for (int i = 0; i < L.m; ++i) {
      const double a = L.a[i], b = L.b[i];
      if (a > kTinyNormal) {
        hi = std::min(hi, b / a);
      } else if (a < -kTinyNormal) {
        lo = std::max(lo, b / a);
      } else if (b < -tol_ * (1.0 + std::abs(b))) {
        return false;
      }
    }
    if (lo > hi + tol_ * (1.0 + std::abs(hi))) return false;
    if (lo > hi) lo = hi = 0.5 * (lo + hi);
    z[0] = c > 0 ? hi : (c < 0 ? lo : std::clamp(0.0, lo, hi));
    return true;
  }

  int dim_;
  double box_, tol_;
  std::vector<Level> levels_{kMaxDim + 1};
};

LpResult solve_once(const Eigen::VectorXd& c, const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const LpOptions& o,
                    double bound) {
  const int d = static_cast<int>(c.size());
  LpResult res;
  res.x = Eigen::VectorXd::Zero(d);
  // Explicit box rows first (not shuffled), then the constraints in a seeded random order.
  std::vector<int> order(A.rows());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(o.seed);
  std::shuffle(order.begin(), order.end(), rng);
  // The implicit box of every level must contain the explicit box's image at every level: with
  // nested plane origins at most (2^d - 1)·bound·sqrt(d) from the original origin, 64·bound suffices.
  Seidel s(d, 64.0 * bound, o.feas_tol);
  Level& top = s.levels()[d];
  const int m = 2 * d + static_cast<int>(A.rows());
  top.m = m;
  top.a.assign(static_cast<std::size_t>(m) * d, 0.0);
  top.b.assign(m, 0.0);
  for (int j = 0; j < d; ++j) {
    top.a[static_cast<std::size_t>(2 * j) * d + j] = 1.0;
    top.b[2 * j] = bound;
    top.a[static_cast<std::size_t>(2 * j + 1) * d + j] = -1.0;
    top.b[2 * j + 1] = bound;
  }
  for (int r = 0; r < static_cast<int>(A.rows()); ++r) {
    const int row = 2 * d + r;
    for (int j = 0; j < d; ++j) top.a[static_cast<std::size_t>(row) * d + j] = A(order[r], j);
    top.b[row] = b(order[r]);
  }
  double cc[kMaxDim], z[kMaxDim];
  for (int j = 0; j < d; ++j) cc[j] = c(j);
  if (!s.solve(d, cc, z)) {
    res.status = LpStatus::kInfeasible;
    return res;
  }
  for (int j = 0; j < d; ++j) res.x(j) = z[j];
  res.value = c.dot(res.x);
  res.status = LpStatus::kOptimal;
  return res;
}

}  // namespace

LpResult solve_lp(const Eigen::VectorXd& c, const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                  const LpOptions& options) {
  LpResult res;
  const int d = static_cast<int>(c.size());
  if (d < 1 || d > kMaxDim || A.cols() != d || A.rows() != b.size() || !(options.bound > 0)) {
    res.status = LpStatus::kInfeasible;
    res.x = Eigen::VectorXd::Zero(std::max(d, 0));
    return res;
  }
  res = solve_once(c, A, b, options, options.bound);
  if (res.status != LpStatus::kOptimal) return res;
  // On the bounding box? Then the LP is unbounded iff doubling the box improves the optimum.
  if (res.x.cwiseAbs().maxCoeff() >= options.bound * (1 - 1e-9)) {
    const LpResult wide = solve_once(c, A, b, options, 2 * options.bound);
    if (wide.status == LpStatus::kOptimal &&
        wide.value > res.value + options.feas_tol * (1 + std::abs(res.value)) + 1e-9 * options.bound) {
      res.status = LpStatus::kUnbounded;
    }
  }
  return res;
}

}  // namespace tn::corridor
