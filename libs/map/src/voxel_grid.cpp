#include "tn/map/voxel_grid.hpp"

#include <bit>
#include <cmath>

namespace tn::map {

VoxelGrid::VoxelGrid(const Eigen::Vector3d& min_corner, const Eigen::Vector3d& max_corner, double resolution)
    : origin_(min_corner), res_(resolution), inv_res_(1.0 / resolution) {
  for (int a = 0; a < 3; ++a) {
    const double extent = std::max(0.0, max_corner[a] - min_corner[a]);
    size_[a] = std::max(1, static_cast<int>(std::ceil(extent * inv_res_ - 1e-9)));
  }
  bits_.assign((num_cells() + 63) / 64, 0);
}

Index3 VoxelGrid::to_index(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d q = (p - origin_) * inv_res_;
  return Index3(static_cast<int>(std::floor(q.x())), static_cast<int>(std::floor(q.y())),
                static_cast<int>(std::floor(q.z())));
}

Index3 VoxelGrid::unlinear(std::size_t l) const {
  const std::size_t sx = size_.x(), sy = size_.y();
  return Index3(static_cast<int>(l % sx), static_cast<int>((l / sx) % sy), static_cast<int>(l / (sx * sy)));
}

void VoxelGrid::set(const Index3& i, bool occ) {
  if (!in_bounds(i)) return;
  const std::size_t l = linear(i);
  const std::uint64_t m = std::uint64_t{1} << (l & 63);
  if (occ) {
    bits_[l >> 6] |= m;
  } else {
    bits_[l >> 6] &= ~m;
  }
}

void VoxelGrid::clear() { std::fill(bits_.begin(), bits_.end(), 0); }

VoxelGrid VoxelGrid::inflated(int cells) const {
  if (cells <= 0) return *this;
  VoxelGrid out = *this;
  // Separable dilation: a cube of half-width `cells` is the product of three 1-D dilations.
  const int sx = size_.x(), sy = size_.y(), sz = size_.z();
  auto dilate_axis = [&](VoxelGrid& g, int axis) {
    VoxelGrid src = g;
    const int n = size_[axis];
    for (int z = 0; z < sz; ++z)
      for (int y = 0; y < sy; ++y)
        for (int x = 0; x < sx; ++x) {
          Index3 i(x, y, z);
          if (!src.test(src.linear(i))) continue;
          for (int d = -cells; d <= cells; ++d) {
            Index3 j = i;
            j[axis] += d;
            if (j[axis] >= 0 && j[axis] < n) g.set(j, true);
          }
        }
  };
  dilate_axis(out, 0);
  dilate_axis(out, 1);
  dilate_axis(out, 2);
  return out;
}

std::size_t VoxelGrid::count_occupied() const {
  std::size_t n = 0;
  for (auto w : bits_) n += static_cast<std::size_t>(std::popcount(w));
  return n;
}

std::vector<Eigen::Vector3d> VoxelGrid::occupied_centers() const {
  std::vector<Eigen::Vector3d> out;
  for (std::size_t w = 0; w < bits_.size(); ++w) {
    std::uint64_t word = bits_[w];
    while (word) {
      const int b = std::countr_zero(word);
      word &= word - 1;
      const std::size_t l = w * 64 + static_cast<std::size_t>(b);
      if (l < num_cells()) out.push_back(to_center(unlinear(l)));
    }
  }
  return out;
}

}  // namespace tn::map
