#pragma once
// Piecewise 7th-order polynomial trajectories (s = 4: continuous up to jerk).
// Piece i: p(t) = Σ_k coeffs.col(k) · t^k, t ∈ [0, duration] its local time. ENU world frame, SI.

#include <Eigen/Core>
#include <vector>

namespace tn::traj {

inline constexpr int kOrder = 7;  ///< Polynomial degree.
inline constexpr int kNumCoeffs = kOrder + 1;
using Coeffs = Eigen::Matrix<double, 3, kNumCoeffs>;  ///< coeffs(axis, k) multiplies t^k.

enum class PieceKind { kR3, kSE3 };
const char* to_string(PieceKind kind);  ///< "R3" / "SE3"

/// Position and its first three derivatives.
struct State {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d j = Eigen::Vector3d::Zero();
};

struct Piece {
  double duration = 0.0;  ///< [s], > 0.
  PieceKind kind = PieceKind::kR3;
  Coeffs coeffs = Coeffs::Zero();

  /// d-th derivative (0..7) at local time t.
  Eigen::Vector3d derivative(double t, int d) const;
  Eigen::Vector3d position(double t) const { return derivative(t, 0); }
  Eigen::Vector3d velocity(double t) const { return derivative(t, 1); }
  Eigen::Vector3d acceleration(double t) const { return derivative(t, 2); }
  Eigen::Vector3d jerk(double t) const { return derivative(t, 3); }
  State state(double t) const;
};

class Trajectory {
 public:
  Trajectory() = default;
  explicit Trajectory(std::vector<Piece> pieces) : pieces_(std::move(pieces)) {}

  const std::vector<Piece>& pieces() const { return pieces_; }
  std::vector<Piece>& pieces() { return pieces_; }
  bool empty() const { return pieces_.empty(); }
  std::size_t size() const { return pieces_.size(); }
  void append(const Piece& p) { pieces_.push_back(p); }
  void append(const Trajectory& t) { pieces_.insert(pieces_.end(), t.pieces_.begin(), t.pieces_.end()); }

  double duration() const;  ///< Sum of piece durations [s].
  /// Arc length [m], integrated numerically (Gauss–Legendre per piece).
  double length() const;

  /// Piece index and local time for global time t (clamped to [0, duration]).
  std::pair<std::size_t, double> locate(double t) const;
  Eigen::Vector3d derivative(double t, int d) const;
  Eigen::Vector3d position(double t) const { return derivative(t, 0); }
  Eigen::Vector3d velocity(double t) const { return derivative(t, 1); }
  Eigen::Vector3d acceleration(double t) const { return derivative(t, 2); }
  Eigen::Vector3d jerk(double t) const { return derivative(t, 3); }
  State state(double t) const;

 private:
  std::vector<Piece> pieces_;
};

}  // namespace tn::traj
