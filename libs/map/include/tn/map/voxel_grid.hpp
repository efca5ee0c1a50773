#pragma once
// A bit-packed 3-D occupancy grid over an axis-aligned box. Cell (i, j, k) covers
// [origin + (i, j, k)·res, origin + (i+1, j+1, k+1)·res). Queries are O(1); anything outside
// the bounds counts as occupied. Frame: ENU world, metres.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace tn::map {

using Index3 = Eigen::Vector3i;

class VoxelGrid {
 public:
  VoxelGrid() = default;
  /// A free grid covering [min_corner, max_corner] (rounded up to whole cells), `resolution` > 0 m.
  VoxelGrid(const Eigen::Vector3d& min_corner, const Eigen::Vector3d& max_corner, double resolution);
  /// Becomes VoxelGrid(min_corner, max_corner, resolution), reusing the storage.
  void assign(const Eigen::Vector3d& min_corner, const Eigen::Vector3d& max_corner, double resolution);

  double resolution() const { return res_; }
  const Eigen::Vector3d& origin() const { return origin_; }  ///< Min corner of cell (0,0,0).
  Eigen::Vector3d max_corner() const { return origin_ + size_.cast<double>() * res_; }
  const Eigen::Vector3i& size() const { return size_; }  ///< Cells per axis.
  std::size_t num_cells() const { return static_cast<std::size_t>(size_.x()) * size_.y() * size_.z(); }
  bool empty() const { return num_cells() == 0; }

  bool in_bounds(const Index3& i) const {
    return i.x() >= 0 && i.y() >= 0 && i.z() >= 0 && i.x() < size_.x() && i.y() < size_.y() && i.z() < size_.z();
  }
  bool in_bounds(const Eigen::Vector3d& p) const { return in_bounds(to_index(p)); }
  /// Cell containing p. Far-away points saturate and NaN maps to a negative index (never UB);
  /// either is out of bounds, hence occupied.
  Index3 to_index(const Eigen::Vector3d& p) const;
  Eigen::Vector3d to_center(const Index3& i) const {
    return origin_ + (i.cast<double>().array() + 0.5).matrix() * res_;
  }
  /// x varies fastest. Precondition: in_bounds(i).
  std::size_t linear(const Index3& i) const {
    return (static_cast<std::size_t>(i.z()) * size_.y() + i.y()) * size_.x() + i.x();
  }
  Index3 unlinear(std::size_t l) const;

  /// Occupied, or outside the bounds.
  bool occupied(const Index3& i) const { return !in_bounds(i) || test(linear(i)); }
  bool occupied(const Eigen::Vector3d& p) const { return occupied(to_index(p)); }
  /// By linear index; precondition l < num_cells().
  bool test(std::size_t l) const { return (bits_[l >> 6] >> (l & 63)) & 1u; }

  void set(const Index3& i, bool occ);  ///< No-op outside the bounds.
  void set(const Eigen::Vector3d& p, bool occ) { set(to_index(p), occ); }
  void clear();  ///< All free.

  /// A copy in which every cell within `cells` (Chebyshev distance, i.e. a cube) of an occupied
  /// cell is occupied. Cells outside the bounds do not inflate inwards. Word-parallel: O(cells/64·(1+cells)).
  VoxelGrid inflated(int cells) const;
  /// The same into `out` (reusing its storage and `scratch`'s: no allocation once they have grown).
  void inflated_into(int cells, VoxelGrid& out, std::vector<std::uint64_t>& scratch) const;

  std::size_t count_occupied() const;
  /// Centres of all occupied cells.
  std::vector<Eigen::Vector3d> occupied_centers() const;

  const std::vector<std::uint64_t>& words() const { return bits_; }
  std::vector<std::uint64_t>& words() { return bits_; }

 private:
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double res_ = 1.0;
  double inv_res_ = 1.0;
  Eigen::Vector3i size_ = Eigen::Vector3i::Zero();
  std::vector<std::uint64_t> bits_;
};

}  // namespace tn::map
