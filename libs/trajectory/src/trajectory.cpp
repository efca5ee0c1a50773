#include "tn/trajectory/trajectory.hpp"

#include <algorithm>
#include <array>

namespace tn::traj {

const char* to_string(PieceKind kind) { return kind == PieceKind::kSE3 ? "SE3" : "R3"; }

Eigen::Vector3d Piece::derivative(double t, int d) const {
  // Horner's scheme on the d-th derivative's coefficients.
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  for (int k = kOrder; k >= d; --k) {
    double f = 1.0;
    for (int m = 0; m < d; ++m) f *= static_cast<double>(k - m);
    r = r * t + f * coeffs.col(k);
  }
  return r;
}

State Piece::state(double t) const { return {position(t), velocity(t), acceleration(t), jerk(t)}; }

double Trajectory::duration() const {
  double s = 0;
  for (const auto& p : pieces_) s += p.duration;
  return s;
}

double Trajectory::length() const {
  // 8-point Gauss–Legendre on 16 sub-intervals per piece: exact enough for smooth pieces.
  static constexpr std::array<double, 4> x = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                              0.9602898564975363};
  static constexpr std::array<double, 4> w = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                              0.1012285362903763};
  double len = 0;
  for (const auto& p : pieces_) {
    const int n = 16;
    const double h = p.duration / n;
    for (int s = 0; s < n; ++s) {
      const double mid = (s + 0.5) * h, half = 0.5 * h;
      for (int k = 0; k < 4; ++k) {
        len += w[k] * half * (p.velocity(mid + half * x[k]).norm() + p.velocity(mid - half * x[k]).norm());
      }
    }
  }
  return len;
}

std::pair<std::size_t, double> Trajectory::locate(double t) const {
  if (pieces_.empty()) return {0, 0.0};
  t = std::max(0.0, t);
  for (std::size_t i = 0; i < pieces_.size(); ++i) {
    if (t <= pieces_[i].duration || i + 1 == pieces_.size()) return {i, std::min(t, pieces_[i].duration)};
    t -= pieces_[i].duration;
  }
  return {pieces_.size() - 1, pieces_.back().duration};
}

Eigen::Vector3d Trajectory::derivative(double t, int d) const {
  if (pieces_.empty()) return Eigen::Vector3d::Zero();
  const auto [i, lt] = locate(t);
  return pieces_[i].derivative(lt, d);
}

State Trajectory::state(double t) const {
  if (pieces_.empty()) return {};
  const auto [i, lt] = locate(t);
  return pieces_[i].state(lt);
}

}  // namespace tn::traj
