#include "tn/optim/minco.hpp"

#include <array>
#include <cmath>

namespace tn::optim {
namespace {

constexpr int kD = Minco::kDim;

/// β⁽ᵈ⁾(t)_k = k!/(k−d)! t^{k−d} for k ≥ d, else 0.
inline void basis(double t, int d, double* out) {
  for (int k = 0; k < kD; ++k) {
    if (k < d) {
      out[k] = 0.0;
      continue;
    }
    double f = 1.0;
    for (int m = 0; m < d; ++m) f *= static_cast<double>(k - m);
    double p = 1.0;
    for (int m = 0; m < k - d; ++m) p *= t;
    out[k] = f * p;
  }
}

/// t⁰ … t⁷.
inline std::array<double, 8> powers(double t) {
  std::array<double, 8> tp;
  tp[0] = 1.0;
  for (int m = 1; m < 8; ++m) tp[m] = tp[m - 1] * t;
  return tp;
}

inline double factorial(int d) {
  double f = 1.0;
  for (int m = 2; m <= d; ++m) f *= m;
  return f;
}

/// d-th derivative of piece i at local time t from an 8M × 3 coefficient block.
inline Eigen::Vector3d piece_derivative(const Eigen::Matrix<double, Eigen::Dynamic, 3>& c, int i, double t, int d) {
  double b[kD];
  basis(t, d, b);
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  for (int k = d; k < kD; ++k) r += b[k] * c.row(kD * i + k).transpose();
  return r;
}

}  // namespace

Status Minco::set_conditions(const traj::State& head, const traj::State& tail, int pieces) {
  if (pieces < 1) return InvalidArgument("Minco::set_conditions: pieces = ", pieces, " must be >= 1");
  pieces_ = pieces;
  head_ = head;
  tail_ = tail;
  const int n = kD * pieces;
  T_.setOnes(pieces);
  A_.resize(n, kD, kD);
  c_.setZero(n, 3);
  adj_.setZero(n, 3);
  return Status::Ok();
}

Status Minco::set_parameters(const Eigen::Matrix3Xd& inner, const Eigen::VectorXd& durations) {
  const int m = pieces_;
  if (m < 1) return InvalidArgument("Minco::set_parameters: call set_conditions first");
  if (inner.cols() != m - 1 || durations.size() != m)
    return InvalidArgument("Minco::set_parameters: expected ", m - 1, " inner waypoints and ", m, " durations, got ",
                           inner.cols(), " and ", durations.size());
  for (int i = 0; i < m; ++i)
    if (!(durations[i] > 0.0) || !std::isfinite(durations[i]))
      return InvalidArgument("Minco::set_parameters: duration[", i, "] = ", durations[i], " must be > 0");
  T_ = durations;
  A_.set_zero();
  c_.setZero();

  // Head rows 0..3: p, v, a, j at t = 0 of piece 0.
  for (int d = 0; d < 4; ++d) A_(d, d) = factorial(d);
  c_.row(0) = head_.p.transpose();
  c_.row(1) = head_.v.transpose();
  c_.row(2) = head_.a.transpose();
  c_.row(3) = head_.j.transpose();

  double b[kD];
  for (int i = 0; i + 1 < m; ++i) {
    const int r = kD * i + 4, ci = kD * i, cn = kD * (i + 1);
    // Rows r..r+2: continuity of derivatives 4, 5, 6 (kept first so the diagonal stays non-zero).
    for (int d = 4; d <= 6; ++d) {
      basis(durations[i], d, b);
      for (int k = d; k < kD; ++k) A_(r + d - 4, ci + k) = b[k];
      A_(r + d - 4, cn + d) = -factorial(d);
    }
    // Row r+3: the waypoint.
    basis(durations[i], 0, b);
    for (int k = 0; k < kD; ++k) A_(r + 3, ci + k) = b[k];
    c_.row(r + 3) = inner.col(i).transpose();
    // Rows r+4..r+7: continuity of derivatives 0..3.
    for (int d = 0; d <= 3; ++d) {
      basis(durations[i], d, b);
      for (int k = d; k < kD; ++k) A_(r + 4 + d, ci + k) = b[k];
      A_(r + 4 + d, cn + d) = -factorial(d);
    }
  }
  // Tail rows: p, v, a, j at the end of the last piece.
  {
    const int r = kD * m - 4, ci = kD * (m - 1);
    for (int d = 0; d <= 3; ++d) {
      basis(durations[m - 1], d, b);
      for (int k = d; k < kD; ++k) A_(r + d, ci + k) = b[k];
    }
    c_.row(r + 0) = tail_.p.transpose();
    c_.row(r + 1) = tail_.v.transpose();
    c_.row(r + 2) = tail_.a.transpose();
    c_.row(r + 3) = tail_.j.transpose();
  }
  if (!A_.factorize()) return Error(ErrorCode::kFailed, "Minco::set_parameters: singular system");
  A_.solve(c_);
  return Status::Ok();
}

traj::Trajectory Minco::trajectory(traj::PieceKind kind) const {
  std::vector<traj::Piece> pieces(static_cast<std::size_t>(pieces_));
  for (int i = 0; i < pieces_; ++i) {
    auto& p = pieces[static_cast<std::size_t>(i)];
    p.duration = T_[i];
    p.kind = kind;
    p.coeffs = c_.middleRows<kD>(kD * i).transpose();
  }
  return traj::Trajectory(std::move(pieces));
}

namespace {
constexpr double kSnapFactor[4] = {24.0, 120.0, 360.0, 840.0};  // k!/(k−4)!, k = 4..7
}

double Minco::energy() const {
  double e = 0.0;
  for (int i = 0; i < pieces_; ++i) {
    const double t = T_[i];
    const std::array<double, 8> tp = powers(t);
    for (int k = 4; k < kD; ++k) {
      for (int l = 4; l < kD; ++l) {
        const int pw = k + l - 7;
        e += kSnapFactor[k - 4] * kSnapFactor[l - 4] * tp[pw] / pw * c_.row(kD * i + k).dot(c_.row(kD * i + l));
      }
    }
  }
  return e;
}

void Minco::add_energy_gradient(double weight, Eigen::Matrix<double, Eigen::Dynamic, 3>& grad_c,
                                Eigen::VectorXd& grad_T) const {
  for (int i = 0; i < pieces_; ++i) {
    const double t = T_[i];
    const std::array<double, 8> tp = powers(t);
    for (int k = 4; k < kD; ++k) {
      Eigen::RowVector3d g = Eigen::RowVector3d::Zero();
      for (int l = 4; l < kD; ++l) {
        const int pw = k + l - 7;
        g += (kSnapFactor[k - 4] * kSnapFactor[l - 4] * tp[pw] / pw) * c_.row(kD * i + l);
      }
      grad_c.row(kD * i + k) += 2.0 * weight * g;
    }
    grad_T[i] += weight * piece_derivative(c_, i, t, 4).squaredNorm();
  }
}

void Minco::propagate_gradient(const Eigen::Matrix<double, Eigen::Dynamic, 3>& grad_c, const Eigen::VectorXd& grad_T,
                               MincoGradient& out) const {
  const int m = pieces_;
  // c = M⁻¹ b  ⇒  ∂J/∂b = M⁻ᵀ ∂J/∂c =: G;  ∂J/∂T_i = ∂J/∂T_i|explicit − Gᵀ (∂M/∂T_i) c.
  adj_ = grad_c;
  A_.solve_transposed(adj_);
  out.inner.resize(3, m - 1);
  out.T = grad_T;
  for (int i = 0; i < 4; ++i) out.head.col(i) = adj_.row(i).transpose();
  for (int i = 0; i < 4; ++i) out.tail.col(i) = adj_.row(kD * m - 4 + i).transpose();

  // The rows that involve T_i all have the form Σ_k β⁽ᵈ⁾_k(T_i) c_{i,k} = p_i⁽ᵈ⁾(T_i); their T-derivative
  // times c is p_i⁽ᵈ⁺¹⁾(T_i).
  for (int i = 0; i < m; ++i) {
    const double t = T_[i];
    Eigen::Vector3d d[8];
    for (int k = 1; k <= 7; ++k) d[k] = piece_derivative(c_, i, t, k);
    double s = 0.0;
    if (i + 1 < m) {
      const int r = kD * i + 4;
      for (int dd = 4; dd <= 6; ++dd) s += adj_.row(r + dd - 4).dot(d[dd + 1]);
      s += adj_.row(r + 3).dot(d[1]);
      for (int dd = 0; dd <= 3; ++dd) s += adj_.row(r + 4 + dd).dot(d[dd + 1]);
      out.inner.col(i) = adj_.row(r + 3).transpose();
    } else {
      const int r = kD * m - 4;
      for (int dd = 0; dd <= 3; ++dd) s += adj_.row(r + dd).dot(d[dd + 1]);
    }
    out.T[i] -= s;
  }
}

}  // namespace tn::optim
