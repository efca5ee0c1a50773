#pragma once
// A square banded matrix with an in-place LU factorisation without pivoting, as MINCO needs: its
// constraint matrix is block-banded with bandwidth 2s and a non-zero diagonal by construction
// (Wang et al. 2022, Sec. IV). Storage is (lower + upper + 1) · n doubles; no allocation after
// `resize`. Solves take several right-hand sides at once (one per column).

#include <Eigen/Core>

namespace tn::optim {

class BandedMatrix {
 public:
  /// Allocates an n×n matrix with `lower` sub- and `upper` super-diagonals, all zero.
  void resize(int n, int lower, int upper);
  void set_zero();
  int size() const { return n_; }

  /// Entry (i, j); must lie inside the band (|j − i| within the bandwidths).
  double& operator()(int i, int j) { return data_[static_cast<Eigen::Index>(i) * width_ + (j - i + lower_)]; }
  double operator()(int i, int j) const { return data_[static_cast<Eigen::Index>(i) * width_ + (j - i + lower_)]; }

  /// In-place Doolittle LU (unit lower L, upper U), no pivoting. Returns false on a zero pivot.
  bool factorize();
  /// After `factorize`: overwrites b (n × k) with A⁻¹ b.
  void solve(Eigen::Ref<Eigen::MatrixXd> b) const;
  /// After `factorize`: overwrites b (n × k) with A⁻ᵀ b.
  void solve_transposed(Eigen::Ref<Eigen::MatrixXd> b) const;

 private:
  int n_ = 0, lower_ = 0, upper_ = 0, width_ = 1;
  Eigen::VectorXd data_;
};

}  // namespace tn::optim
