#include "tn/map/planning_map.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <tuple>

#include "bits.hpp"
#include "tn/core/clock.hpp"

namespace tn::map {

namespace {

inline std::size_t words_for(std::size_t bits) { return (bits + 63) / 64; }

inline int floor_div(long long a, int k) {
  const long long q = a / k;
  return static_cast<int>((a % k != 0 && (a < 0) != (k < 0)) ? q - 1 : q);
}

// ORs bits [from, from + len) of `src` into `dst` from bit `to` (both ranges inside their arrays).
void or_bits(const std::uint64_t* src, std::size_t from, std::size_t len, std::uint64_t* dst, std::size_t to) {
  while (len > 0) {
    const unsigned k = len < 64 ? static_cast<unsigned>(len) : 64u;
    const std::size_t w = from >> 6;
    const unsigned o = from & 63;
    std::uint64_t v = src[w] >> o;
    if (o != 0 && o + k > 64) v |= src[w + 1] << (64 - o);
    if (k < 64) v &= (std::uint64_t{1} << k) - 1;
    const std::size_t dw = to >> 6;
    const unsigned d = to & 63;
    dst[dw] |= v << d;
    if (d != 0 && d + k > 64) dst[dw + 1] |= v >> (64 - d);
    from += k;
    to += k;
    len -= k;
  }
}

// r[w] = set bits in words [0, w) of v.
void rank_table(const std::vector<std::uint64_t>& v, std::vector<std::uint32_t>& r) {
  r.resize(v.size() + 1);
  std::uint32_t c = 0;
  for (std::size_t w = 0; w < v.size(); ++w) {
    r[w] = c;
    c += static_cast<std::uint32_t>(detail::popcount64(v[w]));
  }
  r[v.size()] = c;
}
inline std::size_t rank_of(const std::vector<std::uint64_t>& v, const std::vector<std::uint32_t>& r, std::size_t l) {
  return r[l >> 6] + static_cast<std::size_t>(detail::popcount64(v[l >> 6] & ((std::uint64_t{1} << (l & 63)) - 1)));
}

// For a window-sized bit array (x fastest), word by word in order: the bits of the cells on the
// window's faces x = 0, x = nx − 1, y = 0 and y = ny − 1 (from running positions of those cells,
// so no division per word).
class FaceMasks {
 public:
  explicit FaceMasks(const Eigen::Vector3i& dims)
      : nx_(dims.x()),
        nxy_(static_cast<long long>(dims.x()) * dims.y()),
        x1_(dims.x() - 1),
        y1_(static_cast<long long>(dims.y() - 1) * dims.x()) {}
  // Masks of word w; call for w = 0, 1, 2, ... in order.
  void next(std::size_t w, std::uint64_t& mx0, std::uint64_t& mx1, std::uint64_t& my0, std::uint64_t& my1) {
    const long long l0 = static_cast<long long>(w) * 64, l1 = l0 + 64;
    mx0 = mx1 = 0;
    for (; x0_ < l1; x0_ += nx_) mx0 |= std::uint64_t{1} << (x0_ - l0);
    for (; x1_ < l1; x1_ += nx_) mx1 |= std::uint64_t{1} << (x1_ - l0);
    my0 = runs(y0_, l0);
    my1 = runs(y1_, l0);
  }

 private:
  // Bits of [l0, l0 + 64) in the rows of nx cells starting at run, run + nxy, ...
  std::uint64_t runs(long long& run, long long l0) const {
    std::uint64_t m = 0;
    while (run < l0 + 64) {
      const long long a = std::max(run, l0), b = std::min(run + nx_, l0 + 64);
      const unsigned len = static_cast<unsigned>(b - a), off = static_cast<unsigned>(a - l0);
      m |= (len == 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << len) - 1)) << off;
      if (run + nx_ > l0 + 64) break;  // the row goes on into the next word
      run += nxy_;
    }
    return m;
  }
  long long nx_, nxy_;
  long long x0_ = 0, x1_, y0_ = 0, y1_;
};

// The x-face pattern repeats every nx / gcd(nx, 64) words, the y-face pattern every
// nx·ny / gcd(nx·ny, 64) (tables clipped to the window's W words).
}  // namespace

void detail::FaceTables::build(const Eigen::Vector3i& d) {
  if (d == dims && !tab.empty()) return;
  dims = d;
  const std::size_t nx = static_cast<std::size_t>(d.x()), nxy = nx * static_cast<std::size_t>(d.y());
  const std::size_t W = words_for(nxy * static_cast<std::size_t>(d.z()));
  px = std::max<std::size_t>(1, std::min(W, nx / std::gcd(nx, std::size_t{64})));
  py = std::max<std::size_t>(1, std::min(W, nxy / std::gcd(nxy, std::size_t{64})));
  tab.assign(2 * px + 2 * py, 0);
  FaceMasks faces(d);
  for (std::size_t w = 0; w < std::max(px, py); ++w) {
    std::uint64_t mx0, mx1, my0, my1;
    faces.next(w, mx0, mx1, my0, my1);
    if (w < px) {
      tab[w] = mx0;
      tab[px + w] = mx1;
    }
    if (w < py) {
      tab[2 * px + w] = my0;
      tab[2 * px + py + w] = my1;
    }
  }
}

namespace {

class FaceCursor {
 public:
  explicit FaceCursor(const detail::FaceTables& t)
      : x0_(t.tab.data()), x1_(x0_ + t.px), y0_(x1_ + t.px), y1_(y0_ + t.py), px_(t.px), py_(t.py) {}
  // Masks of word w; call for w = 0, 1, 2, ... in order.
  void next(std::uint64_t& mx0, std::uint64_t& mx1, std::uint64_t& my0, std::uint64_t& my1) {
    mx0 = x0_[ix_];
    mx1 = x1_[ix_];
    my0 = y0_[iy_];
    my1 = y1_[iy_];
    if (++ix_ == px_) ix_ = 0;
    if (++iy_ == py_) iy_ = 0;
  }

 private:
  const std::uint64_t *x0_, *x1_, *y0_, *y1_;
  std::size_t px_, py_, ix_ = 0, iy_ = 0;
};

inline std::uint64_t tail_mask(std::size_t n) {
  return (n & 63) ? (std::uint64_t{1} << (n & 63)) - 1 : ~std::uint64_t{0};
}

// A shift of a bit array by d bits as (word offset, bit offset): bits from position 64·w + d are
// words w + dq and w + dq + 1 shifted by o.
struct BitShift {
  std::ptrdiff_t dq;
  unsigned o;
};
inline BitShift bit_shift(long long d) { return {static_cast<std::ptrdiff_t>(d >> 6), static_cast<unsigned>(d & 63)}; }
// 64 bits of a zero-padded array from bit 64·w + d (the padding covers the shift; no bounds checks).
inline std::uint64_t load_shifted(const std::uint64_t* p, std::ptrdiff_t w, BitShift s) {
  const std::uint64_t* q = p + w + s.dq;
  return s.o ? (q[0] >> s.o) | (q[1] << (64 - s.o)) : q[0];
}
// Padding words that cover a shift by up to ±nxy bits.
inline std::size_t pad_words(long long nxy) { return static_cast<std::size_t>(nxy / 64) + 2; }

// VoxelGrid::inflated's result (every cell within `k` cells, Chebyshev, of an occupied cell; cells
// outside the window do not inflate inwards) as 3·k one-cell dilations along x, y, z on the linear
// bit array: neighbours loaded shifted by ±1 cell, ±1 row, ±1 plane, across-face neighbours masked
// out. Words that are all ones stay so (most of a window is unknown, hence occupied).
void inflate(const std::vector<std::uint64_t>& raw, const Eigen::Vector3i& dims, int k, std::vector<std::uint64_t>& out,
             std::vector<std::uint64_t>& a, std::vector<std::uint64_t>& b, const detail::FaceTables& ft) {
  const std::size_t W = raw.size(), n = static_cast<std::size_t>(dims.x()) * dims.y() * dims.z();
  out.resize(W);
  if (k <= 0) {
    std::copy(raw.begin(), raw.end(), out.begin());
    return;
  }
  const long long nx = dims.x(), nxy = nx * dims.y();
  // Ping-pong buffers with zero padding on both sides (outside the window reads as free).
  const std::size_t P = pad_words(nxy);
  for (auto* v : {&a, &b}) {
    v->resize(W + 2 * P);
    std::fill(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(P), 0);
    std::fill(v->end() - static_cast<std::ptrdiff_t>(P), v->end(), 0);
  }
  std::uint64_t* const pa = a.data() + P;
  std::uint64_t* const pb = b.data() + P;
  std::copy(raw.begin(), raw.end(), pa);
  const std::uint64_t tail = tail_mask(n);
  const std::uint64_t* src = pa;
  for (int axis = 0; axis < 3; ++axis) {
    const long long step = axis == 0 ? 1 : axis == 1 ? nx : nxy;
    const BitShift lo = bit_shift(-step), hi = bit_shift(step);
    for (int pass = 0; pass < k; ++pass) {
      const bool last = axis == 2 && pass == k - 1;
      std::uint64_t* dst = last ? out.data() : (src == pa ? pb : pa);
      FaceCursor faces(ft);
      for (std::size_t w = 0; w < W; ++w) {
        std::uint64_t m0 = 0, m1 = 0, my0 = 0, my1 = 0;
        if (axis < 2) faces.next(m0, m1, my0, my1);
        const std::uint64_t v = src[w];
        if (v == ~std::uint64_t{0}) {
          dst[w] = v;
          continue;
        }
        const std::ptrdiff_t iw = static_cast<std::ptrdiff_t>(w);
        std::uint64_t below = load_shifted(src, iw, lo), above = load_shifted(src, iw, hi);
        if (axis == 0) {
          below &= ~m0;
          above &= ~m1;
        } else if (axis == 1) {
          below &= ~my0;
          above &= ~my1;
        }
        dst[w] = v | below | above;
      }
      dst[W - 1] &= tail;
      src = dst;
    }
  }
}

// LSD radix sort on non-negative keys below 2^bits (stable).
template <class T, class Key>
void radix_sort(std::vector<T>& v, std::vector<T>& tmp, int bits, Key key, std::vector<std::uint32_t>& count) {
  constexpr int kDigit = 11;
  constexpr std::size_t kBuckets = std::size_t{1} << kDigit;
  if (v.size() < 2) return;
  tmp.resize(v.size());
  for (int shift = 0; shift < bits; shift += kDigit) {
    count.assign(kBuckets + 1, 0);
    for (const T& e : v) ++count[((static_cast<std::uint64_t>(key(e)) >> shift) & (kBuckets - 1)) + 1];
    for (std::size_t b = 0; b < kBuckets; ++b) count[b + 1] += count[b];
    for (const T& e : v) tmp[count[(static_cast<std::uint64_t>(key(e)) >> shift) & (kBuckets - 1)]++] = e;
    v.swap(tmp);
  }
}

// Walks the set bits of a window-sized bit array in order, with each cell's coordinates (the
// coordinates of a word's first bit are carried along, so no division per bit).
template <class F>
void for_each_bit(const Eigen::Vector3i& dims, std::size_t words, F&& get_word, auto&& visit) {
  const int nx = dims.x(), ny = dims.y();
  int x0 = 0, y0 = 0, z0 = 0;  // coordinates of bit 0 of word w
  for (std::size_t w = 0; w < words; ++w) {
    std::uint64_t b = get_word(w);
    while (b) {
      const int j = std::countr_zero(b);
      b &= b - 1;
      int x = x0 + j, y = y0, z = z0;
      while (x >= nx) {
        x -= nx;
        if (++y == ny) {
          y = 0;
          ++z;
        }
      }
      visit(w * 64 + static_cast<std::size_t>(j), x, y, z);
    }
    x0 += 64;
    while (x0 >= nx) {
      x0 -= nx;
      if (++y0 == ny) {
        y0 = 0;
        ++z0;
      }
    }
  }
}

}  // namespace

Expected<PlanningMapBuilder> PlanningMapBuilder::create(const OccupancyPlanningOptions& options) {
  const DualMapOptions& d = options.dual;
  if (d.inflation_cells < 0 || d.inflation_cells > 10)
    return InvalidArgument("occupancy planning map: inflation_cells = ", d.inflation_cells, " is outside [0, 10]");
  if (!(d.point_bucket_m > 0) || !std::isfinite(d.point_bucket_m))
    return InvalidArgument("occupancy planning map: point_bucket must be > 0 m");
  PlanningMapBuilder b;
  b.opt_ = options;
  return b;
}

DualMap PlanningMapBuilder::release() {
  have_ = false;
  DualMap m = std::move(map_);
  map_ = DualMap{};
  keys_.clear();
  return m;
}

Status PlanningMapBuilder::check(const OccupancySnapshot& s) const {
  TN_RETURN_IF_ERROR(s.validate());
  const DualMapOptions& d = opt_.dual;
  auto same = [](double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); };
  if (d.hrm_resolution_m != 0 && !same(d.hrm_resolution_m, s.resolution_m))
    return InvalidArgument("occupancy planning map: hrm_resolution ", d.hrm_resolution_m,
                           " m differs from the snapshot's ", s.resolution_m, " m (use 0 to take the snapshot's)");
  if (d.lrm_resolution_m != 0 && !same(d.lrm_resolution_m, s.lrm_resolution_m))
    return InvalidArgument("occupancy planning map: lrm_resolution ", d.lrm_resolution_m,
                           " m differs from the snapshot's ", s.lrm_resolution_m, " m (use 0 to take the snapshot's)");
  return Status::Ok();
}

// Window geometry, bucket blocks and the key tables of the snapshot's frame.
void PlanningMapBuilder::set_frame(const OccupancySnapshot& s) {
  face_hrm_.build(s.dims);
  face_lrm_.build(s.lrm_dims);
  dims_ = s.dims;
  lrm_dims_ = s.lrm_dims;
  origin_cell_ = s.origin_cell;
  h_ = s.resolution_m;
  r_ = s.lrm_resolution_m;
  k_ = static_cast<int>(std::clamp(std::lround(opt_.dual.point_bucket_m / h_), 1L, 64L));
  for (int a = 0; a < 3; ++a) {
    block0_[a] = floor_div(origin_cell_[a], k_);
    blocks_[a] = (dims_[a] + k_ - 1) / k_ + 1;  // enough at any alignment of the window to the blocks
  }
  const int k3 = k_ * k_ * k_;
  ib_bits_ = std::bit_width(static_cast<unsigned>(k3 - 1));
  bx_bits_ = std::bit_width(static_cast<unsigned>(blocks_.x() - 1));
  by_bits_ = std::bit_width(static_cast<unsigned>(blocks_.y() - 1));
  auto table = [&](int a, int shift, int scale, std::vector<std::int64_t>& t) {
    t.resize(dims_[a]);
    for (int i = 0; i < dims_[a]; ++i) {
      const long long g = static_cast<long long>(origin_cell_[a]) + i;
      const int B = floor_div(g, k_);
      const long long in = g - static_cast<long long>(B) * k_;
      t[i] = (static_cast<std::int64_t>(B - block0_[a]) << shift) + in * scale;
    }
  };
  table(0, ib_bits_, 1, kx_);
  table(1, ib_bits_ + bx_bits_, k_, ky_);
  table(2, ib_bits_ + bx_bits_ + by_bits_, k_ * k_, kz_);
}

void PlanningMapBuilder::grids(const OccupancySnapshot& s) {
  map_.bounds = Aabb{s.origin, s.max_corner()};
  map_.frontier_at_centres = opt_.frontier_points;
  auto fill = [&](VoxelGrid& g, double res, const Eigen::Vector3i& dims, const std::vector<std::uint64_t>& occ,
                  const std::vector<std::uint64_t>& known) {
    g.assign(map_.bounds.min, map_.bounds.max, res);
    if (g.size() != dims) return false;
    auto& w = g.words();
    for (std::size_t i = 0; i < w.size(); ++i) w[i] = occ[i] | ~known[i];
    const unsigned tail = g.num_cells() & 63;
    if (tail) w.back() &= (std::uint64_t{1} << tail) - 1;
    return true;
  };
  grids_ok_ = fill(map_.hrm_raw, s.resolution_m, s.dims, s.occupied, s.known) &&
              fill(map_.lrm_raw, s.lrm_resolution_m, s.lrm_dims, s.lrm_occupied, s.lrm_known);
  if (!grids_ok_) return;
  for (auto [raw, inflated, dims] :
       {std::tuple{&map_.hrm_raw, &map_.hrm, s.dims}, {&map_.lrm_raw, &map_.lrm, s.lrm_dims}}) {
    inflated->assign(map_.bounds.min, map_.bounds.max, raw->resolution());
    inflate(raw->words(), dims, opt_.dual.inflation_cells, inflated->words(), inflate_a_, inflate_scratch_,
            raw == &map_.hrm_raw ? face_hrm_ : face_lrm_);
  }
}

// The frontier: unknown cells with a face neighbour that is free, word-parallel: the free bits
// loaded shifted by ±1 cell, row and plane, neighbours across the window's faces masked out.
void PlanningMapBuilder::frontier(const OccupancySnapshot& s) {
  const std::size_t n = static_cast<std::size_t>(s.dims.x()) * s.dims.y() * s.dims.z();
  const std::size_t W = words_for(n);
  new_front_.assign(W, 0);
  if (!opt_.frontier_points) return;
  const long long nx = s.dims.x(), nxy = nx * s.dims.y();
  // The free bits with zero padding on both sides (outside the window is not free).
  const std::size_t P = pad_words(nxy);
  free_.resize(W + 2 * P);
  std::fill(free_.begin(), free_.begin() + static_cast<std::ptrdiff_t>(P), 0);
  std::fill(free_.end() - static_cast<std::ptrdiff_t>(P), free_.end(), 0);
  std::uint64_t* const f = free_.data() + P;
  for (std::size_t w = 0; w < W; ++w) f[w] = s.known[w] & ~s.occupied[w];
  const BitShift xm = bit_shift(-1), xp = bit_shift(1), ym = bit_shift(-nx), yp = bit_shift(nx), zm = bit_shift(-nxy),
                 zp = bit_shift(nxy);
  const std::uint64_t tail = tail_mask(n);
  FaceCursor faces(face_hrm_);
  for (std::size_t w = 0; w < W; ++w) {
    std::uint64_t mx0, mx1, my0, my1;
    faces.next(mx0, mx1, my0, my1);
    std::uint64_t unknown = ~s.known[w];
    if (w + 1 == W) unknown &= tail;
    if (!unknown) continue;
    const std::ptrdiff_t iw = static_cast<std::ptrdiff_t>(w);
    const std::uint64_t nb = (load_shifted(f, iw, xm) & ~mx0) | (load_shifted(f, iw, xp) & ~mx1) |
                             (load_shifted(f, iw, ym) & ~my0) | (load_shifted(f, iw, yp) & ~my1) |
                             load_shifted(f, iw, zm) | load_shifted(f, iw, zp);
    new_front_[w] = unknown & nb;
  }
}

Eigen::Vector3d PlanningMapBuilder::point(const OccupancySnapshot& s, int x, int y, int z, std::size_t occ_rank) const {
  // From the world cell, not the window's origin, so that a point computed before a slide is the
  // same double as one computed after it.
  const Eigen::Vector3d g = (s.origin_cell + Eigen::Vector3i(x, y, z)).cast<double>();
  Eigen::Vector3d p = (g.array() + 0.5).matrix() * s.resolution_m;
  if (occ_rank != kNoRank && use_surface_) {
    const std::int8_t* q = s.surface.data() + 3 * occ_rank;
    p += Eigen::Vector3d(q[0], q[1], q[2]) * (s.resolution_m / 254.0);
  }
  return p;
}

// The points that change: removals (keys of the previous frame) and insertions (this frame).
void PlanningMapBuilder::changes(const OccupancySnapshot& s, bool incremental) {
  removals_.clear();
  inserts_.clear();
  const std::size_t W = s.occupied.size();
  const std::uint64_t* occ = s.occupied.data();
  const std::uint64_t* front = new_front_.data();
  if (!incremental) {
    // Every point; the occupied ones take the surface points in order.
    std::size_t rank = 0;
    for_each_bit(
        dims_, W, [&](std::size_t w) { return occ[w] | front[w]; },
        [&](std::size_t l, int x, int y, int z) {
          const bool o = (occ[l >> 6] >> (l & 63)) & 1u;
          inserts_.push_back({key_new(x, y, z), point(s, x, y, z, o ? rank++ : kNoRank)});
        });
  } else {
    // The previous frame's occupied and point bits moved into this frame (cells that left are gone).
    const Eigen::Vector3i d = s.origin_cell - prev_origin_;
    const bool slid = d != Eigen::Vector3i::Zero();
    const std::uint64_t *pocc = occ_.data(), *ppts = nullptr;
    tmp_.resize(W);
    for (std::size_t w = 0; w < W; ++w) tmp_[w] = occ_[w] | front_[w];
    if (!slid) {
      ppts = tmp_.data();
    } else {
      old_occ_.assign(W, 0);
      old_pts_.assign(W, 0);
      const int nx = dims_.x(), ny = dims_.y(), nz = dims_.z();
      const int x0 = std::max(0, -d.x()), x1 = std::min(nx, nx - d.x());
      for (int z = std::max(0, -d.z()); z < std::min(nz, nz - d.z()); ++z)
        for (int y = std::max(0, -d.y()); y < std::min(ny, ny - d.y()); ++y) {
          if (x1 <= x0) continue;
          const std::size_t to = (static_cast<std::size_t>(z) * ny + y) * nx + x0;
          const std::size_t from = (static_cast<std::size_t>(z + d.z()) * ny + (y + d.y())) * nx + (x0 + d.x());
          or_bits(occ_.data(), from, static_cast<std::size_t>(x1 - x0), old_occ_.data(), to);
          or_bits(tmp_.data(), from, static_cast<std::size_t>(x1 - x0), old_pts_.data(), to);
        }
      pocc = old_occ_.data();
      ppts = old_pts_.data();
      if (use_surface_) rank_table(occ_, occ_rank_);
      // Points of cells that left the window: the previous frame's keys.
      const std::size_t nxs = static_cast<std::size_t>(nx);
      for (int z = 0; z < nz; ++z)
        for (int y = 0; y < ny; ++y) {
          const bool row_left = z - d.z() < 0 || z - d.z() >= nz || y - d.y() < 0 || y - d.y() >= ny;
          const std::size_t row = (static_cast<std::size_t>(z) * ny + y) * nxs;
          auto visit = [&](int xa, int xb) {  // previous-frame cells x ∈ [xa, xb) of this row
            for (int x = xa; x < xb;) {
              const std::size_t l = row + static_cast<std::size_t>(x);
              const std::uint64_t word = tmp_[l >> 6] >> (l & 63);
              if (word == 0) {
                x += 64 - static_cast<int>(l & 63);
                continue;
              }
              x += std::countr_zero(word);
              if (x < xb) removals_.push_back(key_old(x, y, z));
              ++x;
            }
          };
          if (row_left) {
            visit(0, nx);
          } else {
            visit(0, std::min(nx, d.x()));       // x − d.x < 0
            visit(std::max(0, nx + d.x()), nx);  // x − d.x ≥ nx
          }
        }
    }
    // Cells inside both windows. Only these need a look: points that appear or disappear, that
    // change kind (occupied ↔ frontier), and occupied cells in both whose surface point may have
    // moved. Surface ranks (index among the occupied cells) come from running per-word counts.
    // Without a slide, a word whose occupied bits are unchanged and whose cells' surface values
    // (contiguous in both arrays, ranks aligned) compare equal is skipped: most of the map.
    const std::int64_t shift = frame_shift_;
    const long long dlin = static_cast<long long>(d.x()) + static_cast<long long>(d.y()) * dims_.x() +
                           static_cast<long long>(d.z()) * dims_.x() * dims_.y();
    std::size_t run_new = 0, run_old = 0, base_new = 0, base_old = 0;
    for_each_bit(
        dims_, W,
        [&](std::size_t w) {
          const std::uint64_t pn = occ[w] | front[w], po = ppts[w];
          std::uint64_t both = occ[w] & pocc[w];
          base_new = run_new;
          base_old = run_old;
          if (use_surface_) {
            const std::size_t c = static_cast<std::size_t>(detail::popcount64(occ[w]));
            run_new += c;
            if (!slid) {
              run_old += static_cast<std::size_t>(detail::popcount64(pocc[w]));
              if (occ[w] == pocc[w] && c > 0 &&
                  std::memcmp(s.surface.data() + 3 * base_new, surf_.data() + 3 * base_old, 3 * c) == 0)
                both = 0;
            }
          } else {
            both = 0;
          }
          return (pn ^ po) | (pn & po & (occ[w] ^ pocc[w])) | both;
        },
        [&](std::size_t l, int x, int y, int z) {
          const std::size_t w = l >> 6;
          const std::uint64_t bit = std::uint64_t{1} << (l & 63);
          const bool occ_now = (occ[w] & bit) != 0, occ_before = (pocc[w] & bit) != 0;
          const bool now = occ_now || (front[w] & bit) != 0, before = (ppts[w] & bit) != 0;
          std::size_t rn = kNoRank;
          if (occ_now)
            rn = use_surface_ ? base_new + static_cast<std::size_t>(detail::popcount64(occ[w] & (bit - 1))) : 0;
          bool moved = now && before && occ_now != occ_before;
          if (occ_now && occ_before && use_surface_) {
            const std::size_t ro =
                slid ? rank_of(occ_, occ_rank_, static_cast<std::size_t>(static_cast<long long>(l) + dlin))
                     : base_old + static_cast<std::size_t>(detail::popcount64(pocc[w] & (bit - 1)));
            const std::int8_t* qa = s.surface.data() + 3 * rn;
            const std::int8_t* qb = surf_.data() + 3 * ro;
            moved = qa[0] != qb[0] || qa[1] != qb[1] || qa[2] != qb[2];
          }
          const std::int64_t key = key_new(x, y, z);
          if (before && (!now || moved)) removals_.push_back(key + shift);
          if (now && (!before || moved)) inserts_.push_back({key, point(s, x, y, z, rn)});
        });
  }
  const int bits = ib_bits_ + bx_bits_ + by_bits_ + std::bit_width(static_cast<unsigned>(blocks_.z() - 1));
  radix_sort(
      removals_, rem_tmp_, bits, [](std::int64_t k) { return k; }, radix_count_);
  radix_sort(
      inserts_, ins_tmp_, bits, [](const Insert& e) { return e.key; }, radix_count_);
}

// The new sorted points: the previous ones (keys moved into this frame) without the removals,
// merged with the insertions. False if a removal matches no point (a bug: the caller rebuilds).
bool PlanningMapBuilder::merge() {
  const PointCloud& old_pts = map_.points.points_;
  const std::size_t n_old = keys_.size(), n_rem = removals_.size(), n_ins = inserts_.size();
  if (n_rem > n_old) return false;
  const std::size_t total = n_old - n_rem + n_ins;
  next_keys_.resize(total);
  next_points_.resize(total);
  const std::int64_t shift = frame_shift_;
  constexpr std::int64_t kNone = std::numeric_limits<std::int64_t>::max();
  std::size_t i = 0, r = 0, j = 0, o = 0;
  while (true) {
    // The next removal or insertion, as a key of the previous frame; the old points before it are
    // copied as one run.
    const std::int64_t rem = r < n_rem ? removals_[r] : kNone;
    const std::int64_t ins = j < n_ins ? inserts_[j].key + shift : kNone;
    const std::int64_t next = std::min(rem, ins);
    std::size_t e = i;  // runs are short (a few points): a linear scan over the keys
    while (e < n_old && keys_[e] < next) ++e;
    if (o + (e - i) > total) return false;
    for (std::size_t q = i; q < e; ++q) next_keys_[o + q - i] = keys_[q] - shift;
    std::copy(old_pts.begin() + static_cast<std::ptrdiff_t>(i), old_pts.begin() + static_cast<std::ptrdiff_t>(e),
              next_points_.begin() + static_cast<std::ptrdiff_t>(o));
    o += e - i;
    i = e;
    if (next == kNone) break;
    if (rem == next) {
      if (i == n_old || keys_[i] != rem) return false;  // a removal that matches no point
      ++i;
      ++r;
      continue;
    }
    if (i < n_old && keys_[i] == ins) return false;  // a cell cannot have two points
    if (o == total) return false;
    next_keys_[o] = inserts_[j].key;
    next_points_[o] = inserts_[j].p;
    ++o;
    ++j;
  }
  if (o != total) return false;
  keys_.swap(next_keys_);
  map_.points.points_.swap(next_points_);
  return true;
}

// The index around the sorted points: bucket grid of the frame's blocks, CSR starts from the keys.
void PlanningMapBuilder::finish_index() {
  PointIndex& pi = map_.points;
  pi.bucket_ = k_ * h_;
  pi.inv_bucket_ = 1.0 / pi.bucket_;
  pi.origin_ = (block0_.cast<double>() * k_) * h_;
  pi.dims_ = blocks_;
  pi.order_.clear();
  const std::size_t nb = static_cast<std::size_t>(blocks_.x()) * blocks_.y() * blocks_.z();
  pi.start_.assign(nb + 1, 0);
  const std::uint64_t mx = (std::uint64_t{1} << bx_bits_) - 1, my = (std::uint64_t{1} << by_bits_) - 1;
  const std::size_t bxs = static_cast<std::size_t>(blocks_.x()), bys = static_cast<std::size_t>(blocks_.y());
  for (const std::int64_t key : keys_) {
    const std::uint64_t u = static_cast<std::uint64_t>(key) >> ib_bits_;
    const std::size_t b = ((u >> (bx_bits_ + by_bits_)) * bys + ((u >> bx_bits_) & my)) * bxs + (u & mx);
    ++pi.start_[b + 1];
  }
  for (std::size_t b = 0; b < nb; ++b) pi.start_[b + 1] += pi.start_[b];
}

Status PlanningMapBuilder::update(const OccupancySnapshot& s) {
  const Stopwatch sw;
  TN_RETURN_IF_ERROR(check(s));
  // Surface points in use; a snapshot without occupied cells has none either way (keep the mode).
  bool surface = opt_.surface_points && !s.surface.empty();
  if (have_ && s.surface.empty() &&
      std::none_of(s.occupied.begin(), s.occupied.end(), [](std::uint64_t w) { return w != 0; }))
    surface = use_surface_;
  bool incremental = have_ && s.dims == dims_ && s.lrm_dims == lrm_dims_ && s.resolution_m == h_ &&
                     s.lrm_resolution_m == r_ && surface == use_surface_;
  if (incremental) {
    const Eigen::Vector3i d = s.origin_cell - origin_cell_;
    incremental = (d.array().abs() < dims_.array()).all();  // the windows overlap
  }
  stats_ = UpdateStats{};
  stats_.slid = have_ && s.origin_cell != origin_cell_;
  prev_origin_ = origin_cell_;
  const Eigen::Vector3i prev_block0 = block0_;
  kx_.swap(okx_);
  ky_.swap(oky_);
  kz_.swap(okz_);
  set_frame(s);
  use_surface_ = surface;
  // The key of a cell in the previous frame = its key in this one + frame_shift_ (same layout).
  const Eigen::Vector3i db = block0_ - prev_block0;
  frame_shift_ = incremental ? (static_cast<std::int64_t>(db.z()) << (ib_bits_ + bx_bits_ + by_bits_)) +
                                   (static_cast<std::int64_t>(db.y()) << (ib_bits_ + bx_bits_)) +
                                   (static_cast<std::int64_t>(db.x()) << ib_bits_)
                             : 0;
  if (ib_bits_ + bx_bits_ + by_bits_ + std::bit_width(static_cast<unsigned>(blocks_.z() - 1)) > 62) {
    have_ = false;
    return InvalidArgument("occupancy planning map: window of ", dims_.transpose(), " cells is too large for the ", k_,
                           "-cell point buckets");
  }
  grids(s);
  if (!grids_ok_) {
    have_ = false;
    return Error(ErrorCode::kInternal, "occupancy snapshot: grid sizes at h = ", s.resolution_m,
                 " m / r = ", s.lrm_resolution_m, " m do not match the snapshot dims (", s.dims.transpose(), ") / (",
                 s.lrm_dims.transpose(), ")");
  }
  frontier(s);
  if (!incremental) {
    keys_.clear();
    map_.points.points_.clear();
  }
  changes(s, incremental);
  if (!merge()) {
    // Cannot happen if the bookkeeping is right; recover with a full build rather than a wrong map.
    keys_.clear();
    map_.points.points_.clear();
    incremental = false;
    changes(s, false);
    (void)merge();
  }
  finish_index();
  stats_.full = !incremental;
  stats_.points = keys_.size();
  stats_.removed = removals_.size();
  stats_.inserted = inserts_.size();
  // This snapshot becomes the previous one.
  occ_.assign(s.occupied.begin(), s.occupied.end());
  front_.swap(new_front_);
  if (use_surface_) surf_.assign(s.surface.begin(), s.surface.end());
  have_ = true;
  stats_.seconds = sw.elapsed_s();
  map_.build_time_s = stats_.seconds;
  return Status::Ok();
}

}  // namespace tn::map
