#include "tn/optim/banded.hpp"

#include <algorithm>
#include <cmath>

namespace tn::optim {

void BandedMatrix::resize(int n, int lower, int upper) {
  n_ = n;
  lower_ = lower;
  upper_ = upper;
  width_ = lower + upper + 1;
  data_.setZero(static_cast<Eigen::Index>(n) * width_);
}

void BandedMatrix::set_zero() { data_.setZero(); }

bool BandedMatrix::factorize() {
  auto& a = *this;
  for (int k = 0; k < n_; ++k) {
    const double pivot = a(k, k);
    if (pivot == 0.0 || !std::isfinite(pivot)) return false;
    const int i_end = std::min(k + lower_, n_ - 1);
    const int j_end = std::min(k + upper_, n_ - 1);
    for (int i = k + 1; i <= i_end; ++i) {
      // Without pivoting the fill stays inside the band: row i only reaches column i + upper ≥ j_end.
      const double l = a(i, k) / pivot;
      a(i, k) = l;
      if (l == 0.0) continue;
      for (int j = k + 1; j <= j_end; ++j) a(i, j) -= l * a(k, j);
    }
  }
  return true;
}

void BandedMatrix::solve(Eigen::Ref<Eigen::MatrixXd> b) const {
  const auto& a = *this;
  const Eigen::Index cols = b.cols();
  for (int i = 0; i < n_; ++i) {  // L y = b (unit diagonal)
    for (int j = std::max(0, i - lower_); j < i; ++j) {
      const double l = a(i, j);
      if (l != 0.0)
        for (Eigen::Index c = 0; c < cols; ++c) b(i, c) -= l * b(j, c);
    }
  }
  for (int i = n_ - 1; i >= 0; --i) {  // U x = y
    const int j_end = std::min(i + upper_, n_ - 1);
    for (int j = i + 1; j <= j_end; ++j) {
      const double u = a(i, j);
      if (u != 0.0)
        for (Eigen::Index c = 0; c < cols; ++c) b(i, c) -= u * b(j, c);
    }
    const double inv = 1.0 / a(i, i);
    for (Eigen::Index c = 0; c < cols; ++c) b(i, c) *= inv;
  }
}

void BandedMatrix::solve_transposed(Eigen::Ref<Eigen::MatrixXd> b) const {
  // Aᵀ = Uᵀ Lᵀ: first Uᵀ z = b (lower triangular), then Lᵀ x = z (unit upper triangular).
  const auto& a = *this;
  const Eigen::Index cols = b.cols();
  for (int i = 0; i < n_; ++i) {
    for (int j = std::max(0, i - upper_); j < i; ++j) {
      const double u = a(j, i);
      if (u != 0.0)
        for (Eigen::Index c = 0; c < cols; ++c) b(i, c) -= u * b(j, c);
    }
    const double inv = 1.0 / a(i, i);
    for (Eigen::Index c = 0; c < cols; ++c) b(i, c) *= inv;
  }
  for (int i = n_ - 1; i >= 0; --i) {
    const int j_end = std::min(i + lower_, n_ - 1);
    for (int j = i + 1; j <= j_end; ++j) {
      const double l = a(j, i);
      if (l != 0.0)
        for (Eigen::Index c = 0; c < cols; ++c) b(i, c) -= l * b(j, c);
    }
  }
}

}  // namespace tn::optim
