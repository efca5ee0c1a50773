#include "tn/map/voxel_grid.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

#include "bits.hpp"

namespace tn::map {

VoxelGrid::VoxelGrid(const Eigen::Vector3d& min_corner, const Eigen::Vector3d& max_corner, double resolution) {
  assign(min_corner, max_corner, resolution);
}

void VoxelGrid::assign(const Eigen::Vector3d& min_corner, const Eigen::Vector3d& max_corner, double resolution) {
  origin_ = min_corner;
  res_ = resolution;
  inv_res_ = 1.0 / resolution;
  for (int a = 0; a < 3; ++a) {
    const double extent = std::max(0.0, max_corner[a] - min_corner[a]);
    size_[a] = std::max(1, static_cast<int>(std::ceil(extent * inv_res_ - 1e-9)));
  }
  bits_.assign((num_cells() + 63) / 64, 0);
}

Index3 VoxelGrid::to_index(const Eigen::Vector3d& p) const {
  // Saturates far-away points (and maps NaN to a negative index) instead of overflowing the cast:
  // either way the index is out of bounds, hence occupied.
  constexpr double kMax = 1 << 30;
  auto cell = [&](double q) {
    const double f = std::floor(q);
    if (!(f > -kMax)) return -static_cast<int>(kMax);
    if (f > kMax) return static_cast<int>(kMax);
    return static_cast<int>(f);
  };
  const Eigen::Vector3d q = (p - origin_) * inv_res_;
  return Index3(cell(q.x()), cell(q.y()), cell(q.z()));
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

namespace {
// 64 bits of `v` starting at bit `pos` (bits past the end read as 0).
inline std::uint64_t load_bits(const std::vector<std::uint64_t>& v, std::size_t pos) {
  const std::size_t w = pos >> 6;
  const unsigned o = pos & 63;
  if (w >= v.size()) return 0;
  std::uint64_t r = v[w] >> o;
  if (o != 0 && w + 1 < v.size()) r |= v[w + 1] << (64 - o);
  return r;
}
// ORs the low `n` bits of `val` into `v` at bit `pos`.
inline void or_bits(std::vector<std::uint64_t>& v, std::size_t pos, std::uint64_t val, unsigned n) {
  if (n < 64) val &= (std::uint64_t{1} << n) - 1;
  const std::size_t w = pos >> 6;
  const unsigned o = pos & 63;
  v[w] |= val << o;
  if (o != 0 && o + n > 64) v[w + 1] |= val >> (64 - o);
}
}  // namespace

VoxelGrid VoxelGrid::inflated(int cells) const {
  VoxelGrid out;
  std::vector<std::uint64_t> scratch;
  inflated_into(cells, out, scratch);
  return out;
}

void VoxelGrid::inflated_into(int cells, VoxelGrid& out, std::vector<std::uint64_t>& scratch) const {
  out.origin_ = origin_;
  out.res_ = res_;
  out.inv_res_ = inv_res_;
  out.size_ = size_;
  if (cells <= 0 || empty()) {
    out.bits_.assign(bits_.begin(), bits_.end());
    return;
  }
  // Separable dilation (a cube of half-width `cells` is the product of three 1-D dilations), done
  // on whole 64-bit words: rows along x are first copied into word-aligned storage.
  const std::size_t sx = size_.x(), sy = size_.y(), sz = size_.z();
  const std::size_t W = (sx + 63) / 64;  // words per row
  const std::size_t nrows = sy * sz;
  const unsigned tail = static_cast<unsigned>(sx - (W - 1) * 64);  // valid bits in a row's last word
  const std::uint64_t tail_mask = tail == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << tail) - 1;
  scratch.resize(2 * W * nrows);
  std::uint64_t* a = scratch.data();
  std::uint64_t* b = a + W * nrows;
  for (std::size_t r = 0; r < nrows; ++r) {
    for (std::size_t w = 0; w < W; ++w) a[r * W + w] = load_bits(bits_, r * sx + w * 64);
    a[r * W + W - 1] &= tail_mask;
  }
  // x: `cells` passes of a radius-1 dilation within each row.
  for (int pass = 0; pass < cells; ++pass) {
    for (std::size_t r = 0; r < nrows; ++r) {
      const std::uint64_t* in = &a[r * W];
      std::uint64_t* dst = &b[r * W];
      for (std::size_t w = 0; w < W; ++w) {
        std::uint64_t v = in[w] | (in[w] << 1) | (in[w] >> 1);
        if (w > 0) v |= in[w - 1] >> 63;
        if (w + 1 < W) v |= in[w + 1] << 63;
        dst[w] = v;
      }
      dst[W - 1] &= tail_mask;
    }
    std::swap(a, b);
  }
  // y: OR of rows y-cells .. y+cells within each z plane.
  for (std::size_t z = 0; z < sz; ++z) {
    for (std::size_t y = 0; y < sy; ++y) {
      std::uint64_t* dst = &b[(z * sy + y) * W];
      const std::size_t y0 = y >= static_cast<std::size_t>(cells) ? y - cells : 0;
      const std::size_t y1 = std::min(sy - 1, y + cells);
      std::fill(dst, dst + W, 0);
      for (std::size_t yy = y0; yy <= y1; ++yy) {
        const std::uint64_t* in = &a[(z * sy + yy) * W];
        for (std::size_t w = 0; w < W; ++w) dst[w] |= in[w];
      }
    }
  }
  // z: OR of planes z-cells .. z+cells.
  const std::size_t plane = sy * W;
  for (std::size_t z = 0; z < sz; ++z) {
    std::uint64_t* dst = &a[z * plane];
    const std::size_t z0 = z >= static_cast<std::size_t>(cells) ? z - cells : 0;
    const std::size_t z1 = std::min(sz - 1, z + cells);
    std::fill(dst, dst + plane, 0);
    for (std::size_t zz = z0; zz <= z1; ++zz) {
      const std::uint64_t* in = &b[zz * plane];
      for (std::size_t k = 0; k < plane; ++k) dst[k] |= in[k];
    }
  }
  out.bits_.assign(bits_.size(), 0);
  for (std::size_t r = 0; r < nrows; ++r) {
    for (std::size_t w = 0; w < W; ++w) {
      const unsigned n = w + 1 < W ? 64u : tail;
      or_bits(out.bits_, r * sx + w * 64, a[r * W + w], n);
    }
  }
}

std::size_t VoxelGrid::count_occupied() const {
  std::size_t n = 0;
  for (auto w : bits_) n += static_cast<std::size_t>(detail::popcount64(w));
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
