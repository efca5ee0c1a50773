#include "tn/map/occupancy.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "bits.hpp"
#include "tn/map/planning_map.hpp"

namespace tn::map {

namespace {

constexpr std::int8_t kUnknown = std::numeric_limits<std::int8_t>::min();
constexpr double kMaxCoord = 1e6;  // [m]; keeps lattice indices far from int overflow

std::int8_t quantize(double v) {
  return static_cast<std::int8_t>(std::clamp(std::lround(v * kLogOddsScale), -127L, 127L));
}

// std::llround without the libm call (the same result for |x| < 2^62): truncate, then away from
// zero at a half. x − trunc(x) is exact.
inline std::int64_t round_half_away(double x) {
  const auto t = static_cast<std::int64_t>(x);
  const double f = x - static_cast<double>(t);
  return t + (f >= 0.5) - (f <= -0.5);
}

// Python-style modulo (result in [0, n)).
inline int mod(long long a, int n) {
  const long long r = a % n;
  return static_cast<int>(r < 0 ? r + n : r);
}

inline std::size_t words_for(std::size_t bits) { return (bits + 63) / 64; }
inline void set_bit(std::vector<std::uint64_t>& v, std::size_t l) { v[l >> 6] |= std::uint64_t{1} << (l & 63); }
inline bool get_bit(const std::vector<std::uint64_t>& v, std::size_t l) { return (v[l >> 6] >> (l & 63)) & 1u; }

// Cell counts of a grid over [origin, max_corner] at `res`, computed exactly as VoxelGrid does.
Eigen::Vector3i grid_dims(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double res) {
  Eigen::Vector3i n;
  for (int a = 0; a < 3; ++a)
    n[a] = std::max(1, static_cast<int>(std::ceil(std::max(0.0, hi[a] - lo[a]) * (1.0 / res) - 1e-9)));
  return n;
}

// For max-pooling HRM cells (edge h, n of them) into LRM cells (edge r ≥ h, m of them): the HRM
// range [lo, hi) each LRM cell overlaps and whether it sticks out of the window.
struct PoolAxis {
  std::vector<int> lo, hi;
  std::vector<std::uint8_t> partial;
};
void make_pool_axis(int n, int m, double h, double r, PoolAxis& p) {
  p.lo.resize(m);
  p.hi.resize(m);
  p.partial.resize(m);
  const double k = r / h;
  for (int i = 0; i < m; ++i) {
    const int lo = static_cast<int>(std::floor(i * k + 1e-9));
    const int hi = static_cast<int>(std::ceil((i + 1) * k - 1e-9));
    p.lo[i] = std::min(lo, n);
    p.hi[i] = std::min(hi, n);
    p.partial[i] = hi > n || p.lo[i] >= p.hi[i];
  }
}

inline std::uint8_t pool(const std::uint8_t* v, int lo, int hi, std::size_t stride, bool partial) {
  std::uint8_t m = partial ? 1 : 0;
  for (int i = lo; i < hi && m < 2; ++i) m = std::max(m, v[i * stride]);
  return m;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Options

Status OccupancyOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("window_size", window_size_m, Range::Closed(0.5, 500), "m"));
  TN_RETURN_IF_ERROR(node.get("resolution", resolution_m, Range::Closed(0.01, 2), "m"));
  TN_RETURN_IF_ERROR(node.get("lrm_resolution", lrm_resolution_m, Range::Closed(0.01, 5), "m"));
  TN_RETURN_IF_ERROR(node.get("log_odds_hit", log_odds_hit, Range::OpenClosed(0, 3.9), ""));
  TN_RETURN_IF_ERROR(node.get("log_odds_miss", log_odds_miss, Range::ClosedOpen(-3.9, 0), ""));
  TN_RETURN_IF_ERROR(node.get("log_odds_min", log_odds_min, Range::ClosedOpen(-3.9, 0), ""));
  TN_RETURN_IF_ERROR(node.get("log_odds_max", log_odds_max, Range::OpenClosed(0, 3.9), ""));
  TN_RETURN_IF_ERROR(node.get("occupied_threshold", occupied_threshold, Range::Closed(-3.9, 3.9), ""));
  TN_RETURN_IF_ERROR(node.get("free_threshold", free_threshold, Range::Closed(-3.9, 3.9), ""));
  TN_RETURN_IF_ERROR(node.get("range_cap", range_cap_m, Range::OpenClosed(0, 1000), "m"));
  TN_RETURN_IF_ERROR(node.get("min_range", min_range_m, Range::Closed(0, 1000), "m"));
  TN_RETURN_IF_ERROR(node.get("clear_no_return", clear_no_return));
  TN_RETURN_IF_ERROR(node.get("ray_early_stop_cells", ray_early_stop_cells, Range::Closed(0, 1000)));
  TN_RETURN_IF_ERROR(node.get("recenter_distance", recenter_distance_m, Range::Closed(0, 100), "m"));
  TN_RETURN_IF_ERROR(node.get("surface_points", surface_points));
  const Status s = validate();
  if (!s.ok()) return InvalidArgument(node.where(), ": ", s.message());
  return Status::Ok();
}

Status OccupancyOptions::validate() const {
  const char* w = "occupancy options: ";
  if (!window_size_m.allFinite() || (window_size_m.array() < 0.5).any() || (window_size_m.array() > 500).any())
    return InvalidArgument(w, "window_size (", window_size_m.transpose(), ") m must lie in [0.5, 500] per axis");
  if (!(resolution_m >= 0.01 && resolution_m <= 2))
    return InvalidArgument(w, "resolution = ", resolution_m, " m is outside [0.01, 2]");
  if (!(lrm_resolution_m >= resolution_m && lrm_resolution_m <= 5))
    return InvalidArgument(w, "lrm_resolution = ", lrm_resolution_m, " m is outside [resolution = ", resolution_m,
                           ", 5]");
  if (!(log_odds_hit > 0 && log_odds_hit <= 3.9) || quantize(log_odds_hit) < 1)
    return InvalidArgument(w, "log_odds_hit = ", log_odds_hit, " must lie in [", 1 / kLogOddsScale, ", 3.9]");
  if (!(log_odds_miss < 0 && log_odds_miss >= -3.9) || quantize(log_odds_miss) > -1)
    return InvalidArgument(w, "log_odds_miss = ", log_odds_miss, " must lie in [-3.9, ", -1 / kLogOddsScale, "]");
  if (!(log_odds_min < 0 && log_odds_min >= -3.9))
    return InvalidArgument(w, "log_odds_min = ", log_odds_min, " is outside [-3.9, 0)");
  if (!(log_odds_max > 0 && log_odds_max <= 3.9))
    return InvalidArgument(w, "log_odds_max = ", log_odds_max, " is outside (0, 3.9]");
  if (!(free_threshold >= log_odds_min && free_threshold < occupied_threshold && occupied_threshold <= log_odds_max) ||
      quantize(free_threshold) >= quantize(occupied_threshold))
    return InvalidArgument(w, "need log_odds_min (", log_odds_min, ") <= free_threshold (", free_threshold,
                           ") < occupied_threshold (", occupied_threshold, ") <= log_odds_max (", log_odds_max, ")");
  if (!(range_cap_m > 0 && range_cap_m <= 1000))
    return InvalidArgument(w, "range_cap = ", range_cap_m, " m is outside (0, 1000]");
  if (!(min_range_m >= 0 && min_range_m < range_cap_m))
    return InvalidArgument(w, "min_range = ", min_range_m, " m must lie in [0, range_cap = ", range_cap_m, ")");
  if (ray_early_stop_cells < 0 || ray_early_stop_cells > 1000)
    return InvalidArgument(w, "ray_early_stop_cells = ", ray_early_stop_cells, " is outside [0, 1000]");
  if (!(recenter_distance_m >= 0 && recenter_distance_m <= 100))
    return InvalidArgument(w, "recenter_distance = ", recenter_distance_m, " m is outside [0, 100]");
  const Eigen::Vector3i n = grid_dims(Eigen::Vector3d::Zero(), window_size_m, resolution_m);
  const double cells = static_cast<double>(n.x()) * n.y() * n.z();
  if (cells > static_cast<double>(max_cells))
    return InvalidArgument(w, "window of ", cells, " cells exceeds max_cells = ", max_cells,
                           "; shrink window_size or coarsen resolution");
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// Snapshot

Status OccupancySnapshot::validate() const {
  const char* w = "occupancy snapshot: ";
  if (!(resolution_m > 0) || !std::isfinite(resolution_m) || !(lrm_resolution_m >= resolution_m) ||
      !std::isfinite(lrm_resolution_m))
    return InvalidArgument(w, "resolutions h = ", resolution_m, " m, r = ", lrm_resolution_m,
                           " m must be finite with 0 < h <= r");
  if ((dims.array() < 1).any() || (dims.array() > (1 << 20)).any())
    return InvalidArgument(w, "dims (", dims.transpose(), ") must lie in [1, 2^20]");
  if (!origin.allFinite() || (origin - origin_cell.cast<double>() * resolution_m).cwiseAbs().maxCoeff() > 1e-6)
    return InvalidArgument(w, "origin (", origin.transpose(), ") != origin_cell·resolution");
  const std::size_t n = static_cast<std::size_t>(dims.x()) * dims.y() * dims.z();
  if (occupied.size() != words_for(n) || known.size() != words_for(n))
    return InvalidArgument(w, "HRM bit arrays hold ", occupied.size(), " and ", known.size(), " words; ", words_for(n),
                           " expected for dims (", dims.transpose(), ")");
  if (lrm_dims != grid_dims(origin, max_corner(), lrm_resolution_m))
    return InvalidArgument(w, "lrm_dims (", lrm_dims.transpose(), ") do not match the window at r = ", lrm_resolution_m,
                           " m");
  const std::size_t nl = static_cast<std::size_t>(lrm_dims.x()) * lrm_dims.y() * lrm_dims.z();
  if (lrm_occupied.size() != words_for(nl) || lrm_known.size() != words_for(nl))
    return InvalidArgument(w, "LRM bit arrays hold ", lrm_occupied.size(), " and ", lrm_known.size(), " words; ",
                           words_for(nl), " expected");
  auto check = [&](const std::vector<std::uint64_t>& occ, const std::vector<std::uint64_t>& kn, std::size_t cells,
                   const char* name) -> Status {
    for (std::size_t i = 0; i < occ.size(); ++i)
      if (occ[i] & ~kn[i]) return InvalidArgument(w, name, " occupied bits are not a subset of the known bits");
    const unsigned tail = cells & 63;
    if (tail != 0) {
      const std::uint64_t mask = ~((std::uint64_t{1} << tail) - 1);
      if ((occ.back() | kn.back()) & mask) return InvalidArgument(w, name, " bits past the last cell are set");
    }
    return Status::Ok();
  };
  TN_RETURN_IF_ERROR(check(occupied, known, n, "HRM"));
  TN_RETURN_IF_ERROR(check(lrm_occupied, lrm_known, nl, "LRM"));
  if (!surface.empty()) {
    std::size_t occ = 0;
    for (std::uint64_t word : occupied) occ += static_cast<std::size_t>(detail::popcount64(word));
    if (surface.size() != 3 * occ)
      return InvalidArgument(w, "surface holds ", surface.size(), " values; 3 per occupied HRM cell = ", 3 * occ,
                             " expected (or none)");
    for (std::int8_t q : surface)
      if (q == -128) return InvalidArgument(w, "surface value -128 is outside [-127, 127]");
  }
  return Status::Ok();
}

namespace {
CellState state_of(const std::vector<std::uint64_t>& occ, const std::vector<std::uint64_t>& kn,
                   const Eigen::Vector3i& dims, const Eigen::Vector3i& c) {
  if ((c.array() < 0).any() || (c.array() >= dims.array()).any()) return CellState::kUnknown;
  const std::size_t l = (static_cast<std::size_t>(c.z()) * dims.y() + c.y()) * dims.x() + c.x();
  if ((l >> 6) >= kn.size() || !get_bit(kn, l)) return CellState::kUnknown;
  return get_bit(occ, l) ? CellState::kOccupied : CellState::kFree;
}
}  // namespace

CellState OccupancySnapshot::state(const Eigen::Vector3i& cell) const { return state_of(occupied, known, dims, cell); }
CellState OccupancySnapshot::lrm_state(const Eigen::Vector3i& cell) const {
  return state_of(lrm_occupied, lrm_known, lrm_dims, cell);
}

// ---------------------------------------------------------------------------------------------
// Map

Expected<OccupancyMap> OccupancyMap::create(const OccupancyOptions& options, const Eigen::Vector3d& center) {
  TN_RETURN_IF_ERROR(options.validate());
  OccupancyMap m;
  m.opt_ = options;
  m.inv_res_ = 1.0 / options.resolution_m;
  m.dims_ = grid_dims(Eigen::Vector3d::Zero(), options.window_size_m, options.resolution_m);
  m.q_hit_ = quantize(options.log_odds_hit);
  m.q_miss_ = quantize(options.log_odds_miss);
  m.q_min_ = quantize(options.log_odds_min);
  m.q_max_ = quantize(options.log_odds_max);
  m.q_occ_ = quantize(options.occupied_threshold);
  m.q_free_ = quantize(options.free_threshold);
  m.miss_lut_.resize(256);
  for (int v = -128; v < 128; ++v) {
    const int nv = std::max((v == kUnknown ? 0 : v) + m.q_miss_, static_cast<int>(m.q_min_));
    m.miss_lut_[static_cast<std::uint8_t>(v)] =
        static_cast<std::uint16_t>(static_cast<std::uint8_t>(nv) | (m.state_bits(v) != m.state_bits(nv) ? 0x100 : 0));
  }
  m.storage_dims_ = ((m.dims_.array() + 3) / 4 * 4).matrix();
  const Eigen::Vector3i nb = m.storage_dims_ / 4;  // bricks per axis
  m.sx_.resize(m.storage_dims_.x());
  m.sy_.resize(m.storage_dims_.y());
  m.sz_.resize(m.storage_dims_.z());
  for (int i = 0; i < m.storage_dims_.x(); ++i) m.sx_[i] = static_cast<std::size_t>(i >> 2) * 64 + (i & 3);
  for (int i = 0; i < m.storage_dims_.y(); ++i) m.sy_[i] = static_cast<std::size_t>(i >> 2) * nb.x() * 64 + (i & 3) * 4;
  for (int i = 0; i < m.storage_dims_.z(); ++i)
    m.sz_[i] = static_cast<std::size_t>(i >> 2) * nb.x() * nb.y() * 64 + (i & 3) * 16;
  const std::size_t bricks = static_cast<std::size_t>(nb.x()) * nb.y() * nb.z();
  m.cells_.assign(bricks * 64, kUnknown);
  if (options.surface_points) {
    m.surf_.assign(bricks * 64 * 3, 0);
    m.surf_n_.assign(bricks * 64, 0);
  }
  m.touched_.assign(bricks, 0);
  m.marks_.assign(bricks * 64, 0);
  m.dirty_.assign(bricks, 0);
  m.hit_.assign(bricks, 0);
  m.row_words_ = words_for(static_cast<std::size_t>(m.storage_dims_.x()));
  const std::size_t state_words = m.row_words_ * m.storage_dims_.y() * m.storage_dims_.z();
  m.known_bits_.assign(state_words, 0);
  m.occ_bits_.assign(state_words, 0);
  if (!center.allFinite() || center.cwiseAbs().maxCoeff() > kMaxCoord)
    return InvalidArgument("occupancy map: initial centre (", center.transpose(), ") must be finite, within ",
                           kMaxCoord, " m");
  for (int a = 0; a < 3; ++a) m.origin_cell_[a] = static_cast<int>(std::floor(center[a] * m.inv_res_)) - m.dims_[a] / 2;
  m.rebuild_wrap_tables();
  return m;
}

void OccupancyMap::rebuild_wrap_tables() {
  wx_.resize(dims_.x());
  wy_.resize(dims_.y());
  wz_.resize(dims_.z());
  const Eigen::Vector3i& N = storage_dims_;
  for (int i = 0; i < dims_.x(); ++i) wx_[i] = sx_[mod(static_cast<long long>(origin_cell_.x()) + i, N.x())];
  for (int i = 0; i < dims_.y(); ++i) wy_[i] = sy_[mod(static_cast<long long>(origin_cell_.y()) + i, N.y())];
  for (int i = 0; i < dims_.z(); ++i) wz_[i] = sz_[mod(static_cast<long long>(origin_cell_.z()) + i, N.z())];
  wx_rev_.assign(wx_.rbegin(), wx_.rend());
  wy_rev_.assign(wy_.rbegin(), wy_.rend());
  wz_rev_.assign(wz_.rbegin(), wz_.rend());
  rx_.resize(dims_.x());
  ry_.resize(dims_.y());
  rz_.resize(dims_.z());
  for (int i = 0; i < dims_.x(); ++i) rx_[i] = mod(static_cast<long long>(origin_cell_.x()) + i, N.x());
  for (int i = 0; i < dims_.y(); ++i)
    ry_[i] = static_cast<std::size_t>(mod(static_cast<long long>(origin_cell_.y()) + i, N.y())) * row_words_;
  for (int i = 0; i < dims_.z(); ++i)
    rz_[i] = static_cast<std::size_t>(mod(static_cast<long long>(origin_cell_.z()) + i, N.z())) * N.y() * row_words_;
}

void OccupancyMap::set_state_bits_storage(int sx, int sy, int sz, int v) {
  const std::size_t w =
      (static_cast<std::size_t>(sz) * storage_dims_.y() + sy) * row_words_ + (static_cast<unsigned>(sx) >> 6);
  const std::uint64_t bit = std::uint64_t{1} << (sx & 63);
  const unsigned st = state_bits(v);
  known_bits_[w] = (st & 1u) ? known_bits_[w] | bit : known_bits_[w] & ~bit;
  occ_bits_[w] = (st & 2u) ? occ_bits_[w] | bit : occ_bits_[w] & ~bit;
}

void OccupancyMap::set_state_bits(int x, int y, int z, int v) {
  const std::size_t w = rz_[z] + ry_[y] + (static_cast<unsigned>(rx_[x]) >> 6);
  const std::uint64_t bit = std::uint64_t{1} << (rx_[x] & 63);
  const unsigned st = state_bits(v);
  known_bits_[w] = (st & 1u) ? known_bits_[w] | bit : known_bits_[w] & ~bit;
  occ_bits_[w] = (st & 2u) ? occ_bits_[w] | bit : occ_bits_[w] & ~bit;
}

void OccupancyMap::clear() {
  std::fill(cells_.begin(), cells_.end(), kUnknown);
  std::fill(surf_n_.begin(), surf_n_.end(), 0);
  std::fill(known_bits_.begin(), known_bits_.end(), 0);
  std::fill(occ_bits_.begin(), occ_bits_.end(), 0);
}

namespace {
constexpr int kSurfaceWindow = 8;  // the mean follows the last ~8 hits (a moved obstacle, new views)

// Ray directions binned on the faces of a cube (6 faces × 32 × 32 bins, Morton order within a
// face, so that neighbouring bins are mostly adjacent on the sphere).
constexpr std::size_t kDirectionBins = 6 * 1024;
constexpr std::uint32_t kNoBin = 0xffffffffu;
inline std::uint32_t spread5(std::uint32_t v) {  // bits edcba → 0e0d0c0b0a
  std::uint32_t r = 0;
  for (unsigned b = 0; b < 5; ++b) r |= ((v >> b) & 1u) << (2 * b);
  return r;
}
inline std::uint32_t direction_bin(const Eigen::Vector3d& d) {
  const double ax = std::abs(d.x()), ay = std::abs(d.y()), az = std::abs(d.z());
  std::uint32_t face;
  double m, u, v;
  if (ax >= ay && ax >= az) {
    face = d.x() >= 0 ? 0 : 1;
    m = ax, u = d.y(), v = d.z();
  } else if (ay >= az) {
    face = d.y() >= 0 ? 2 : 3;
    m = ay, u = d.x(), v = d.z();
  } else {
    face = d.z() >= 0 ? 4 : 5;
    m = az, u = d.x(), v = d.y();
  }
  if (!(m > 0)) return 0;
  const double k = 16.0 / m;  // u / m ∈ [-1, 1] → [0, 32]
  const auto iu = static_cast<std::uint32_t>(std::clamp(static_cast<int>(u * k + 16.0), 0, 31));
  const auto iv = static_cast<std::uint32_t>(std::clamp(static_cast<int>(v * k + 16.0), 0, 31));
  return face << 10 | spread5(iu) | spread5(iv) << 1;
}
}  // namespace

void OccupancyMap::add_surface_sample(std::size_t l, const Eigen::Vector3d& p, const Eigen::Vector3i& local) {
  std::uint8_t& n = surf_n_[l];
  if (n < kSurfaceWindow) ++n;
  std::int8_t* m = surf_.data() + 3 * l;
  for (int a = 0; a < 3; ++a) {
    const double u = std::clamp(p[a] * inv_res_ - (origin_cell_[a] + local[a]), 0.0, 1.0);
    const double x = u * 254.0 - 127.0;
    m[a] = static_cast<std::int8_t>(std::clamp<std::int64_t>(round_half_away(m[a] + (x - m[a]) / n), -127, 127));
  }
}

bool OccupancyMap::local_cell(const Eigen::Vector3d& p, Eigen::Vector3i& local) const {
  if (!p.allFinite()) return false;
  for (int a = 0; a < 3; ++a) {
    const double q = std::floor(p[a] * inv_res_) - origin_cell_[a];
    if (!(q >= 0) || q >= dims_[a]) return false;
    local[a] = static_cast<int>(q);
  }
  return true;
}

CellState OccupancyMap::state(const Eigen::Vector3d& p) const {
  Eigen::Vector3i c;
  if (!local_cell(p, c)) return CellState::kUnknown;
  const std::int8_t v = cells_[storage_index(c)];
  if (v == kUnknown) return CellState::kUnknown;
  if (v >= q_occ_) return CellState::kOccupied;
  if (v <= q_free_) return CellState::kFree;
  return CellState::kUnknown;
}

std::size_t OccupancyMap::free_unknown_ball(const Eigen::Vector3d& center, double radius_m) {
  if (!center.allFinite() || !(radius_m > 0) || !std::isfinite(radius_m)) return 0;
  const double h = opt_.resolution_m;
  const int n = static_cast<int>(std::ceil(radius_m / h)) + 1;
  const Eigen::Vector3i c0 = (center / h).array().floor().cast<int>();
  std::size_t changed = 0;
  for (int dz = -n; dz <= n; ++dz)
    for (int dy = -n; dy <= n; ++dy)
      for (int dx = -n; dx <= n; ++dx) {
        const Eigen::Vector3i w = c0 + Eigen::Vector3i(dx, dy, dz);
        const Eigen::Vector3d p = (w.cast<double>() + Eigen::Vector3d::Constant(0.5)) * h;
        if ((p - center).norm() > radius_m) continue;
        Eigen::Vector3i local;
        if (!local_cell(p, local)) continue;
        std::int8_t& v = cells_[storage_index(local)];
        if (v != kUnknown) continue;
        v = q_free_;
        set_state_bits(local.x(), local.y(), local.z(), v);
        ++changed;
      }
  return changed;
}

double OccupancyMap::log_odds(const Eigen::Vector3d& p) const {
  Eigen::Vector3i c;
  if (!local_cell(p, c)) return std::numeric_limits<double>::quiet_NaN();
  const std::int8_t v = cells_[storage_index(c)];
  if (v == kUnknown) return std::numeric_limits<double>::quiet_NaN();
  return v / kLogOddsScale;
}

// ---------------------------------------------------------------------------------------------
// Ray casting (Amanatides & Woo 1987) in window-local cell units (cell (i,j,k) = [i, i+1) × ...).
//
// Exact clearing works in two phases: every ray marks the cells it traverses (mark_ray: a byte
// store per cell and one per brick, nothing read back, so the walk runs at the speed of its DDA
// chain), then apply_misses() gives each marked cell that was not hit one miss, brick by brick.
// The result does not depend on the order of the rays.
// With ray_early_stop_cells each ray is walked on its own and checks the cells as it goes.

namespace {

// if (x < m) { x = xn; p = pn; } without a branch: compilers turn the conditional into one, which
// mispredicts on every diagonal ray.
[[gnu::always_inline]] inline void select_lt(std::int64_t& x, std::int64_t xn, const std::size_t*& p,
                                             const std::size_t* pn, std::int64_t m) {
#if defined(__x86_64__)
  asm("cmpq %[m], %[x]\n\tcmovlq %[xn], %[x]\n\tcmovlq %[pn], %[p]"
      : [x] "+r"(x), [p] "+r"(p)
      : [m] "r"(m), [xn] "r"(xn), [pn] "r"(pn)
      : "cc");
#else
  const bool b = x < m;
  x = b ? xn : x;
  p = b ? pn : p;
#endif
}

// The DDA state of one ray: per axis a pointer into the window's offset table, walked in the ray's
// direction (so a step is +1 entry), and the next boundary parameter t biased as 3t + axis, so that
// the next axis to step is the strict minimum (ties go to x, then y, as the classic DDA's order).
struct Walk {
  const std::size_t *px, *py, *pz;
  std::int64_t x, y, z, dx, dy, dz;
  [[gnu::always_inline]] std::size_t offset() const { return *pz + *py + *px; }
  [[gnu::always_inline]] void step() {
    const std::int64_t myz = std::min(y, z), mxz = std::min(x, z), mxy = std::min(x, y);
    select_lt(x, x + dx, px, px + 1, myz);
    select_lt(y, y + dy, py, py + 1, mxz);
    select_lt(z, z + dz, pz, pz + 1, mxy);
  }
};

}  // namespace

bool OccupancyMap::prepare_ray(const Eigen::Vector3d& o, const Eigen::Vector3d& e, bool skip_first, bool skip_last,
                               DdaRay& r) const {
  const Eigen::Vector3d d = e - o;
  if (d.squaredNorm() == 0.0) return false;
  // Clip t ∈ [0, 1] to the window box [0, dims] (slab method).
  double t0 = 0.0, t1 = 1.0;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (!(o[a] >= 0.0 && o[a] < dims_[a])) return false;
      continue;
    }
    double ta = -o[a] / d[a], tb = (dims_[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t0 < t1)) return false;
  skip_first = skip_first && t0 <= 0.0;  // the ray starts inside the window, in its hit cell
  skip_last = skip_last && t1 >= 1.0;    // the ray ends inside the window, in its hit cell

  int c[3], step[3];
  double t_max[3], t_delta[3];
  for (int a = 0; a < 3; ++a) {
    const double s = o[a] + t0 * d[a];
    c[a] = std::clamp(static_cast<int>(std::floor(s)), 0, dims_[a] - 1);
    if (d[a] > 0) {
      step[a] = 1;
      t_delta[a] = 1.0 / d[a];
      t_max[a] = (c[a] + 1 - o[a]) * t_delta[a];
    } else if (d[a] < 0) {
      step[a] = -1;
      t_delta[a] = -1.0 / d[a];
      t_max[a] = (o[a] - c[a]) * t_delta[a];
    } else {
      step[a] = 0;
      t_delta[a] = std::numeric_limits<double>::infinity();
      t_max[a] = std::numeric_limits<double>::infinity();
    }
  }
  // Integer DDA: the ray parameters t ∈ [0, 1] in fixed point (2^40 per unit, so rounding moves a
  // boundary by < 1e-8 cells over any ray that fits the window), so that the loop-carried chain is
  // a few 1-cycle integer operations instead of floating-point min/compare/add latencies.
  constexpr double kFix = 1099511627776.0;  // 2^40
  constexpr std::int64_t kInf = std::int64_t{1} << 60;
  auto fix = [&](double t) { return t >= 1e5 ? kInf : round_half_away(t * kFix); };
  const std::vector<std::size_t>* fwd[3] = {&wx_, &wy_, &wz_};
  const std::vector<std::size_t>* rev[3] = {&wx_rev_, &wy_rev_, &wz_rev_};
  std::int64_t t[3], dt[3], k[3];
  const std::int64_t end = fix(t1);
  for (int a = 0; a < 3; ++a) {
    r.base[a] = step[a] < 0 ? rev[a]->data() : fwd[a]->data();
    r.first[a] = r.base[a] + (step[a] < 0 ? dims_[a] - 1 - c[a] : c[a]);
    r.c[a] = c[a];
    r.s[a] = step[a];
    t[a] = fix(t_max[a]);
    dt[a] = fix(t_delta[a]);
    // The walk takes exactly the boundary crossings with t < end: k[a] of them along axis a,
    // whatever the order of ties.
    k[a] = t[a] < end ? (end - 1 - t[a]) / dt[a] + 1 : 0;
  }
  r.x = 3 * t[0], r.y = 3 * t[1] + 1, r.z = 3 * t[2] + 2;
  r.dx = 3 * dt[0], r.dy = 3 * dt[1], r.dz = 3 * dt[2];
  r.todo = 1 + k[0] + k[1] + k[2] - (skip_last ? 1 : 0);
  r.skip_first = skip_first;
  // Clipping keeps the walk in the window up to fixed-point rounding at the exit face; a ray whose
  // crossings would step out (that rounding) takes the bounds-checked walk.
  r.checked = false;
  for (int a = 0; a < 3; ++a) r.checked |= k[a] > (step[a] > 0 ? dims_[a] - 1 - c[a] : c[a]);
  return r.todo - (skip_first ? 1 : 0) > 0;
}

namespace {
Walk start_walk(const OccupancyMap::DdaRay& r) {
  return Walk{r.first[0], r.first[1], r.first[2], r.x, r.y, r.z, r.dx, r.dy, r.dz};
}
// Whether the walk is still inside the window (for checked rays).
bool walk_inside(const Walk& w, const OccupancyMap::DdaRay& r, const Eigen::Vector3i& dims) {
  return static_cast<std::size_t>(w.px - r.base[0]) < static_cast<std::size_t>(dims.x()) &&
         static_cast<std::size_t>(w.py - r.base[1]) < static_cast<std::size_t>(dims.y()) &&
         static_cast<std::size_t>(w.pz - r.base[2]) < static_cast<std::size_t>(dims.z());
}
// Window-local coordinate along axis a of the walk's current cell.
int walk_coord(const Walk& w, const OccupancyMap::DdaRay& r, int a) {
  const std::size_t* p = a == 0 ? w.px : a == 1 ? w.py : w.pz;
  return r.c[a] + (r.s[a] < 0 ? -1 : 1) * static_cast<int>(p - r.first[a]);
}
}  // namespace

void OccupancyMap::mark_ray(const DdaRay& r, ScanInsertStats& st) {
  std::uint8_t* const marks = marks_.data();
  std::uint8_t* const dirty = dirty_.data();
  Walk w = start_walk(r);
  std::int64_t todo = r.todo;
  if (r.skip_first) {
    w.step();
    --todo;
  }
  if (r.checked) {
    std::int64_t k = 0;
    for (; k < todo && walk_inside(w, r, dims_); ++k) {
      const std::size_t l = w.offset();
      marks[l] = 1;
      dirty[l >> 6] = 1;
      w.step();
    }
    st.cells_visited += static_cast<std::size_t>(k);
    return;
  }
  st.cells_visited += static_cast<std::size_t>(todo);
  for (; todo > 0; --todo) {
    const std::size_t l = w.offset();
    marks[l] = 1;
    dirty[l >> 6] = 1;
    w.step();  // past the last cell it moves one entry past its table's end: never read
  }
}

// Exact clearing, phase 2: one miss for every marked cell that was not hit in this scan, brick by
// brick in storage order; clears the marks.
void OccupancyMap::apply_misses(ScanInsertStats& st) {
  std::uint8_t* const marks = marks_.data();
  std::uint8_t* const cells = reinterpret_cast<std::uint8_t*>(cells_.data());
  const std::uint16_t* const lut = miss_lut_.data();
  const std::size_t bricks = dirty_.size();
  const std::size_t nbx = static_cast<std::size_t>(storage_dims_.x() / 4);
  const std::size_t nby = static_cast<std::size_t>(storage_dims_.y() / 4);
  // 8 bytes of 0/1 → 8 bits: the product puts byte i's bit at bit 56 + i, with no carries.
  constexpr std::uint64_t kGather = 0x0102040810204080ull;
  std::size_t updated = 0;
  for (std::size_t b = 0; b < bricks; ++b) {
    if (!dirty_[b]) continue;
    dirty_[b] = 0;
    std::uint8_t* m = marks + b * 64;
    std::uint64_t mask = 0;
    for (unsigned j = 0; j < 8; ++j) {
      std::uint64_t v;
      std::memcpy(&v, m + 8 * j, 8);
      mask |= ((v * kGather) >> 56) << (8 * j);
    }
    std::memset(m, 0, 64);
    mask &= ~hit_[b];
    updated += static_cast<std::size_t>(detail::popcount64(mask));
    std::uint8_t* c = cells + b * 64;
    while (mask) {
      const unsigned i = static_cast<unsigned>(std::countr_zero(mask));
      mask &= mask - 1;
      const unsigned e = lut[c[i]];
      c[i] = static_cast<std::uint8_t>(e);
      if (e & 0x100u) [[unlikely]] {
        // Storage coordinates of cell i of brick b.
        const std::size_t bx = b % nbx, by = (b / nbx) % nby, bz = b / (nbx * nby);
        set_state_bits_storage(static_cast<int>(bx * 4 + (i & 3)), static_cast<int>(by * 4 + ((i >> 2) & 3)),
                               static_cast<int>(bz * 4 + (i >> 4)), static_cast<std::int8_t>(e & 0xffu));
      }
    }
  }
  st.cells_updated += updated;
}

// Approximate clearing (ray_early_stop_cells > 0): one ray, checking the cells as it goes. Cells
// traversed get a miss, except cells already updated in this scan; the ray stops after
// `ray_early_stop_cells` consecutive cells that other rays already cleared.
void OccupancyMap::walk_ray_early_stop(const DdaRay& r, ScanInsertStats& st) {
  std::uint64_t* const touched = touched_.data();
  const std::uint64_t* const hit = hit_.data();
  std::uint8_t* const cells = reinterpret_cast<std::uint8_t*>(cells_.data());
  const std::uint16_t* const lut = miss_lut_.data();
  Walk w = start_walk(r);
  std::int64_t todo = r.todo;
  if (r.skip_first) {
    w.step();
    --todo;
  }
  int run = 0;
  for (; todo > 0; --todo) {
    if (!walk_inside(w, r, dims_)) break;
    const std::size_t l = w.offset();
    ++st.cells_visited;
    const std::uint64_t bit = std::uint64_t{1} << (l & 63);
    if (touched[l >> 6] & bit) {
      if (!(hit[l >> 6] & bit) && ++run >= opt_.ray_early_stop_cells) break;
    } else {
      run = 0;
      touched[l >> 6] |= bit;
      const unsigned e = lut[cells[l]];
      cells[l] = static_cast<std::uint8_t>(e);
      ++st.cells_updated;
      if (e & 0x100u)
        set_state_bits(walk_coord(w, r, 0), walk_coord(w, r, 1), walk_coord(w, r, 2),
                       static_cast<std::int8_t>(e & 0xffu));
    }
    w.step();
  }
}

Expected<ScanInsertStats> OccupancyMap::insert_scan(const Eigen::Vector3d& sensor_origin_world,
                                                    const PointCloud& points_world, TimeNs stamp) {
  if (!sensor_origin_world.allFinite() || sensor_origin_world.cwiseAbs().maxCoeff() > kMaxCoord)
    return InvalidArgument("occupancy map: sensor origin (", sensor_origin_world.transpose(),
                           ") must be finite, within ", kMaxCoord, " m");
  ScanInsertStats st;
  st.rays = points_world.size();
  const bool early_stop = opt_.ray_early_stop_cells > 0;
  if (early_stop) std::fill(touched_.begin(), touched_.end(), 0);  // exact clearing needs only hit_
  std::fill(hit_.begin(), hit_.end(), 0);
  const Eigen::Vector3d& o = sensor_origin_world;
  const double cap2 = opt_.range_cap_m * opt_.range_cap_m, min2 = opt_.min_range_m * opt_.min_range_m;
  const Eigen::Vector3d shift = origin_cell_.cast<double>();
  const Eigen::Vector3d o_local = o * inv_res_ - shift;

  // Pass 1: hits (so that a hit wins over a miss from another ray in the same scan), in the order
  // given (a cell's running surface mean depends on it). First the cells, then the updates with
  // the cells a few hits ahead prefetched: hit cells are scattered, their lines mostly not cached.
  hits_.clear();
  for (std::size_t i = 0; i < points_world.size(); ++i) {
    const Eigen::Vector3d& p = points_world[i];
    if (!p.allFinite()) {
      ++st.ignored;
      continue;
    }
    const double d2 = (p - o).squaredNorm();
    if (d2 < min2) {
      ++st.ignored;
      continue;
    }
    if (d2 > cap2) {
      ++st.no_return;
      continue;
    }
    Eigen::Vector3i c;
    if (!local_cell(p, c)) continue;
    hits_.push_back(HitCell{storage_index(c), static_cast<std::uint32_t>(i), {c.x(), c.y(), c.z()}});
  }
  st.hits = hits_.size();
  const bool surface = !surf_n_.empty();
  constexpr std::size_t kAhead = 8;
  for (std::size_t k = 0; k < hits_.size(); ++k) {
    if (k + kAhead < hits_.size()) {
      const std::size_t la = hits_[k + kAhead].storage;
      __builtin_prefetch(cells_.data() + la, 1);
      if (surface) {
        __builtin_prefetch(surf_.data() + 3 * la, 1);
        __builtin_prefetch(surf_n_.data() + la, 1);
      }
    }
    const HitCell& h = hits_[k];
    const std::size_t l = h.storage;
    const Eigen::Vector3i c(h.local[0], h.local[1], h.local[2]);
    if (surface) add_surface_sample(l, points_world[h.point], c);
    if (get_bit(hit_, l)) continue;
    set_bit(hit_, l);
    if (early_stop) set_bit(touched_, l);
    const int old = cells_[l];
    const int nv = std::min((old == kUnknown ? 0 : old) + q_hit_, static_cast<int>(q_max_));
    cells_[l] = static_cast<std::int8_t>(nv);
    if (state_bits(old) != state_bits(nv)) set_state_bits(c.x(), c.y(), c.z(), nv);
    ++st.cells_updated;
  }
  // Pass 2: misses along the rays. Exact clearing takes them in the order of their direction bins
  // (see direction_bin), so that consecutive rays traverse neighbouring cells while those are
  // still in the cache (the result does not depend on the order: every cell takes at most one
  // update per scan, a hit wins). With ray_early_stop_cells the order decides which cells are
  // left out, so those rays keep the order given.
  const std::size_t n = points_world.size();
  ray_order_.clear();
  if (early_stop) {
    for (std::size_t i = 0; i < n; ++i) ray_order_.push_back(static_cast<std::uint32_t>(i));
  } else {
    ray_bin_.resize(n);
    bin_start_.assign(kDirectionBins + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d& p = points_world[i];
      std::uint32_t bin = kNoBin;
      if (p.allFinite()) {
        const double d2 = (p - o).squaredNorm();
        if (d2 >= min2 && (d2 <= cap2 || opt_.clear_no_return)) bin = direction_bin(p - o);
      }
      ray_bin_[i] = bin;
      if (bin != kNoBin) ++bin_start_[bin + 1];
    }
    for (std::size_t b = 0; b < kDirectionBins; ++b) bin_start_[b + 1] += bin_start_[b];
    ray_order_.resize(bin_start_[kDirectionBins]);
    for (std::size_t i = 0; i < n; ++i)
      if (ray_bin_[i] != kNoBin) ray_order_[bin_start_[ray_bin_[i]]++] = static_cast<std::uint32_t>(i);
  }
  DdaRay ray;
  for (const std::uint32_t i : ray_order_) {
    const Eigen::Vector3d& p = points_world[i];
    if (!p.allFinite()) continue;
    const double d2 = (p - o).squaredNorm();
    if (d2 < min2 || (d2 > cap2 && !opt_.clear_no_return)) continue;
    bool ok;
    if (d2 > cap2) {
      const Eigen::Vector3d e = (o + (p - o) * (opt_.range_cap_m / std::sqrt(d2))) * inv_res_ - shift;
      ok = early_stop ? prepare_ray(e, o_local, false, false, ray) : prepare_ray(o_local, e, false, false, ray);
    } else if (early_stop) {
      ok = prepare_ray(p * inv_res_ - shift, o_local, true, false, ray);
    } else {
      ok = prepare_ray(o_local, p * inv_res_ - shift, false, true, ray);
    }
    if (!ok) continue;
    if (early_stop) {
      walk_ray_early_stop(ray, st);
    } else {
      mark_ray(ray, st);
    }
  }
  if (!early_stop) apply_misses(st);
  stamp_ = stamp;
  return st;
}

Expected<ScanInsertStats> OccupancyMap::insert_scan(const Eigen::Vector3d& t_world_sensor,
                                                    const Eigen::Quaterniond& q_world_sensor,
                                                    const PointCloud& points_sensor, TimeNs stamp) {
  const double qn = q_world_sensor.norm();
  if (!(qn > 1e-9) || !std::isfinite(qn))
    return InvalidArgument("occupancy map: sensor orientation quaternion has norm ", qn);
  const Eigen::Matrix3d R = q_world_sensor.normalized().toRotationMatrix();
  world_buf_.resize(points_sensor.size());
  for (std::size_t i = 0; i < points_sensor.size(); ++i) world_buf_[i] = R * points_sensor[i] + t_world_sensor;
  return insert_scan(t_world_sensor, world_buf_, stamp);
}

// Resets every cell whose storage coordinate along `axis` is in [first, first + count) (mod the
// storage size).
void OccupancyMap::reset_slab(int axis, int first, int count) {
  const std::vector<std::size_t>* tab[3] = {&sx_, &sy_, &sz_};
  const std::vector<std::size_t>& ta = *tab[axis];
  const std::vector<std::size_t>& tb = *tab[(axis + 1) % 3];
  const std::vector<std::size_t>& tc = *tab[(axis + 2) % 3];
  std::int8_t* cells = cells_.data();
  for (int k = 0; k < count; ++k) {
    const std::size_t base = ta[(first + k) % storage_dims_[axis]];
    for (const std::size_t c : tc)
      for (const std::size_t b : tb) cells[base + b + c] = kUnknown;
    if (!surf_n_.empty())
      for (const std::size_t c : tc)
        for (const std::size_t b : tb) surf_n_[base + b + c] = 0;
  }
  // The state bits of the slab: bits of every row (x), whole rows (y) or whole planes of rows (z).
  const std::size_t W = row_words_, Ny = storage_dims_.y(), Nz = storage_dims_.z();
  for (int k = 0; k < count; ++k) {
    const std::size_t c = static_cast<std::size_t>((first + k) % storage_dims_[axis]);
    if (axis == 0) {
      const std::uint64_t keep = ~(std::uint64_t{1} << (c & 63));
      for (std::size_t w = c >> 6; w < known_bits_.size(); w += W) {
        known_bits_[w] &= keep;
        occ_bits_[w] &= keep;
      }
    } else if (axis == 1) {
      for (std::size_t z = 0; z < Nz; ++z) {
        const std::size_t w0 = (z * Ny + c) * W;
        std::fill_n(known_bits_.begin() + static_cast<std::ptrdiff_t>(w0), W, 0);
        std::fill_n(occ_bits_.begin() + static_cast<std::ptrdiff_t>(w0), W, 0);
      }
    } else {
      const std::size_t w0 = c * Ny * W;
      std::fill_n(known_bits_.begin() + static_cast<std::ptrdiff_t>(w0), Ny * W, 0);
      std::fill_n(occ_bits_.begin() + static_cast<std::ptrdiff_t>(w0), Ny * W, 0);
    }
  }
}

Expected<bool> OccupancyMap::slide_to(const Eigen::Vector3d& center) {
  if (!center.allFinite() || center.cwiseAbs().maxCoeff() > kMaxCoord)
    return InvalidArgument("occupancy map: window centre (", center.transpose(), ") must be finite, within ", kMaxCoord,
                           " m");
  if (opt_.recenter_distance_m > 0) {
    const Eigen::Vector3d mid = 0.5 * (origin() + max_corner());
    if ((center - mid).cwiseAbs().maxCoeff() <= opt_.recenter_distance_m) return false;
  }
  Eigen::Vector3i target;
  for (int a = 0; a < 3; ++a) target[a] = static_cast<int>(std::floor(center[a] * inv_res_)) - dims_[a] / 2;
  if (target == origin_cell_) return false;
  const Eigen::Vector3i s = target - origin_cell_;
  if ((s.array().abs() >= dims_.array()).any()) {
    clear();  // no overlap
  } else {
    for (int a = 0; a < 3; ++a) {
      if (s[a] > 0) {
        reset_slab(a, mod(origin_cell_[a], storage_dims_[a]), s[a]);
      } else if (s[a] < 0) {
        reset_slab(a, mod(static_cast<long long>(origin_cell_[a]) + dims_[a] + s[a], storage_dims_[a]), -s[a]);
      }
    }
  }
  origin_cell_ = target;
  rebuild_wrap_tables();
  return true;
}

namespace {
// A snapshot's window (stamp, placement, HRM and LRM sizes) with its HRM layers zeroed and no
// surface.
void begin_snapshot(const OccupancyMap& m, OccupancySnapshot& out) {
  out.stamp = m.stamp();
  out.origin_cell = m.origin_cell();
  out.resolution_m = m.resolution();
  out.origin = m.origin();
  out.dims = m.dims();
  const std::size_t n = static_cast<std::size_t>(out.dims.x()) * out.dims.y() * out.dims.z();
  out.occupied.assign(words_for(n), 0);
  out.known.assign(words_for(n), 0);
  out.surface.clear();
  out.lrm_resolution_m = m.options().lrm_resolution_m;
  out.lrm_dims = grid_dims(out.origin, out.max_corner(), out.lrm_resolution_m);
}

// The HRM-to-LRM pooling of each axis of `out`'s window.
void make_pool_axes(const OccupancySnapshot& out, PoolAxis& px, PoolAxis& py, PoolAxis& pz) {
  const double h = out.resolution_m, r = out.lrm_resolution_m;
  make_pool_axis(out.dims.x(), out.lrm_dims.x(), h, r, px);
  make_pool_axis(out.dims.y(), out.lrm_dims.y(), h, r, py);
  make_pool_axis(out.dims.z(), out.lrm_dims.z(), h, r, pz);
}
}  // namespace

OccupancySnapshot OccupancyMap::snapshot() const {
  OccupancySnapshot s;
  snapshot(s);
  return s;
}

namespace {

// Bit helpers over word arrays (bit l = bit (l & 63) of word l >> 6).
// The `n` ≤ 64 bits of `src` from bit `pos`, in the low bits (the caller guarantees they exist).
inline std::uint64_t load_run(const std::uint64_t* src, std::size_t pos, unsigned n) {
  const std::size_t w = pos >> 6;
  const unsigned o = pos & 63;
  std::uint64_t v = src[w] >> o;
  if (o != 0 && o + n > 64) v |= src[w + 1] << (64 - o);
  return n < 64 ? v & ((std::uint64_t{1} << n) - 1) : v;
}
// ORs the low `n` ≤ 64 bits of `v` (higher bits zero) into `dst` at bit `pos`.
inline void or_run(std::uint64_t* dst, std::size_t pos, std::uint64_t v, unsigned n) {
  const std::size_t w = pos >> 6;
  const unsigned o = pos & 63;
  dst[w] |= v << o;
  if (o != 0 && o + n > 64) dst[w + 1] |= v >> (64 - o);
}
// ORs bits [from, from + len) of `src` into `dst` from bit `to`.
inline void or_bits(const std::uint64_t* src, std::size_t from, std::size_t len, std::uint64_t* dst, std::size_t to) {
  while (len > 0) {
    const unsigned n = len < 64 ? static_cast<unsigned>(len) : 64u;
    or_run(dst, to, load_run(src, from, n), n);
    from += n;
    to += n;
    len -= n;
  }
}
// Bits [start, start + len) of a ring of `ring` bits (start < ring, len ≤ ring), in ring order,
// ORed into `dst` from bit `to`.
inline void or_ring_bits(const std::uint64_t* src, std::size_t ring, std::size_t start, std::size_t len,
                         std::uint64_t* dst, std::size_t to) {
  const std::size_t first = std::min(len, ring - start);
  or_bits(src, start, first, dst, to);
  if (len > first) or_bits(src, 0, len - first, dst, to + first);
}
// Whether any bit / every bit of [lo, hi) is set (false / true for an empty range).
inline bool any_in(const std::uint64_t* v, std::size_t lo, std::size_t hi) {
  for (std::size_t p = lo; p < hi;) {
    const unsigned n = hi - p < 64 ? static_cast<unsigned>(hi - p) : 64u;
    if (load_run(v, p, n) != 0) return true;
    p += n;
  }
  return false;
}
inline bool all_in(const std::uint64_t* v, std::size_t lo, std::size_t hi) {
  for (std::size_t p = lo; p < hi;) {
    const unsigned n = hi - p < 64 ? static_cast<unsigned>(hi - p) : 64u;
    const std::uint64_t m = n < 64 ? (std::uint64_t{1} << n) - 1 : ~std::uint64_t{0};
    if (load_run(v, p, n) != m) return false;
    p += n;
  }
  return true;
}

}  // namespace

void OccupancyMap::snapshot(OccupancySnapshot& out) const {
  const int nx = dims_.x(), ny = dims_.y(), nz = dims_.z();
  begin_snapshot(*this, out);
  const bool surface = !surf_n_.empty();
  const std::size_t ring = static_cast<std::size_t>(storage_dims_.x()), ox = static_cast<std::size_t>(rx_[0]);
  const std::size_t first = std::min<std::size_t>(nx, ring - ox);  // window x [0, first) is storage x [ox, ring)

  // HRM: each window row is a stretch of its storage row (two when it wraps around the ring).
  std::size_t pos = 0;
  for (int z = 0; z < nz; ++z) {
    for (int y = 0; y < ny; ++y, pos += nx) {
      const std::size_t row = rz_[z] + ry_[y];
      const std::uint64_t* kn = known_bits_.data() + row;
      const std::uint64_t* oc = occ_bits_.data() + row;
      or_ring_bits(kn, ring, ox, nx, out.known.data(), pos);
      or_ring_bits(oc, ring, ox, nx, out.occupied.data(), pos);
      if (!surface) continue;
      // Occupied cells in x order: storage x in [ox, ox + first), then [0, nx - first).
      auto emit = [&](std::size_t s0, std::size_t len, int x0) {
        for (std::size_t p = s0; p < s0 + len;) {
          const unsigned k = s0 + len - p < 64 ? static_cast<unsigned>(s0 + len - p) : 64u;
          std::uint64_t b = load_run(oc, p, k);
          while (b) {
            const int x = x0 + static_cast<int>(p - s0) + std::countr_zero(b);
            b &= b - 1;
            // Occupied means hit since the cell was last reset, so its mean is set (surf_n_ ≥ 1).
            const std::int8_t* q = surf_.data() + 3 * (wz_[z] + wy_[y] + wx_[x]);
            out.surface.insert(out.surface.end(), q, q + 3);
          }
          p += k;
        }
      };
      emit(ox, first, 0);
      if (static_cast<std::size_t>(nx) > first) emit(0, nx - first, static_cast<int>(first));
    }
  }

  // LRM: max-pooled per axis on whole words (z, then y), then along x on the window-ordered rows.
  // Per LRM cell: occupied if any overlapped HRM cell is, free if all are free and it lies inside
  // the window, else unknown (as OccupancySnapshot documents).
  const int mx = out.lrm_dims.x(), my = out.lrm_dims.y(), mz = out.lrm_dims.z();
  PoolAxis px, py, pz;
  make_pool_axes(out, px, py, pz);
  const std::size_t nl = static_cast<std::size_t>(mx) * my * mz;
  out.lrm_occupied.assign(words_for(nl), 0);
  out.lrm_known.assign(words_for(nl), 0);
  const std::size_t W = row_words_, WX = words_for(static_cast<std::size_t>(nx));
  pool_occ_.resize(static_cast<std::size_t>(ny) * W);   // per window y: OR over the LRM cell's z range
  pool_free_.resize(static_cast<std::size_t>(ny) * W);  // AND of the free bits
  pool_row_occ_.resize(W);
  pool_row_free_.resize(W);
  pool_win_occ_.resize(WX);
  pool_win_free_.resize(WX);
  std::size_t L = 0;
  for (int Z = 0; Z < mz; ++Z) {
    for (int y = 0; y < ny; ++y) {
      std::uint64_t* po = pool_occ_.data() + static_cast<std::size_t>(y) * W;
      std::uint64_t* pf = pool_free_.data() + static_cast<std::size_t>(y) * W;
      std::fill_n(po, W, 0);
      std::fill_n(pf, W, pz.lo[Z] < pz.hi[Z] ? ~std::uint64_t{0} : 0);
      for (int z = pz.lo[Z]; z < pz.hi[Z]; ++z) {
        const std::size_t row = rz_[z] + ry_[y];
        for (std::size_t w = 0; w < W; ++w) {
          const std::uint64_t o = occ_bits_[row + w];
          po[w] |= o;
          pf[w] &= known_bits_[row + w] & ~o;
        }
      }
    }
    for (int Y = 0; Y < my; ++Y) {
      std::fill_n(pool_row_occ_.data(), W, 0);
      std::fill_n(pool_row_free_.data(), W, py.lo[Y] < py.hi[Y] ? ~std::uint64_t{0} : 0);
      for (int y = py.lo[Y]; y < py.hi[Y]; ++y)
        for (std::size_t w = 0; w < W; ++w) {
          pool_row_occ_[w] |= pool_occ_[static_cast<std::size_t>(y) * W + w];
          pool_row_free_[w] &= pool_free_[static_cast<std::size_t>(y) * W + w];
        }
      std::fill(pool_win_occ_.begin(), pool_win_occ_.end(), 0);
      std::fill(pool_win_free_.begin(), pool_win_free_.end(), 0);
      or_ring_bits(pool_row_occ_.data(), ring, ox, nx, pool_win_occ_.data(), 0);
      or_ring_bits(pool_row_free_.data(), ring, ox, nx, pool_win_free_.data(), 0);
      const bool partial_yz = pz.partial[Z] || py.partial[Y];
      for (int X = 0; X < mx; ++X, ++L) {
        const std::size_t lo = px.lo[X], hi = px.hi[X];
        if (any_in(pool_win_occ_.data(), lo, hi)) {
          set_bit(out.lrm_known, L);
          set_bit(out.lrm_occupied, L);
        } else if (!partial_yz && !px.partial[X] && all_in(pool_win_free_.data(), lo, hi)) {
          set_bit(out.lrm_known, L);
        }
      }
    }
  }
}

void OccupancyMap::snapshot_from_log_odds(OccupancySnapshot& out) const {
  const int nx = dims_.x(), ny = dims_.y(), nz = dims_.z();
  begin_snapshot(*this, out);
  const bool surface = !surf_n_.empty();
  const int mx = out.lrm_dims.x(), my = out.lrm_dims.y(), mz = out.lrm_dims.z();
  PoolAxis px, py, pz;
  make_pool_axes(out, px, py, pz);

  // State bytes: 0 free, 1 unknown, 2 occupied (the pooling order).
  std::uint8_t lut[256];
  for (int v = -128; v < 128; ++v) lut[v + 128] = v == kUnknown ? 1 : v >= q_occ_ ? 2 : v <= q_free_ ? 0 : 1;

  row_.resize(nx);
  pool_x_.resize(static_cast<std::size_t>(ny) * mx);
  pool_xy_.resize(static_cast<std::size_t>(my) * mx);
  pool_xyz_.assign(static_cast<std::size_t>(mz) * my * mx, 0);
  // Bits are packed a word at a time, branch-free, across row ends (rows are not word aligned).
  std::size_t wi = 0;
  unsigned nb = 0;
  std::uint64_t kw = 0, ow = 0;
  int Z0 = 0;
  for (int z = 0; z < nz; ++z) {
    for (int y = 0; y < ny; ++y) {
      const std::int8_t* src = cells_.data() + wz_[z] + wy_[y];
      for (int x = 0; x < nx; ++x) {
        const std::uint8_t st = lut[src[wx_[x]] + 128];
        row_[x] = st;
        kw |= static_cast<std::uint64_t>(st != 1) << nb;
        ow |= static_cast<std::uint64_t>(st == 2) << nb;
        if (surface && st == 2) {
          // Occupied means hit since the cell was last reset, so its mean is set (surf_n_ ≥ 1).
          const std::int8_t* q = surf_.data() + 3 * (wz_[z] + wy_[y] + wx_[x]);
          out.surface.insert(out.surface.end(), q, q + 3);
        }
        if (++nb == 64) {
          out.known[wi] = kw;
          out.occupied[wi] = ow;
          ++wi;
          kw = ow = 0;
          nb = 0;
        }
      }
      std::uint8_t* px_row = pool_x_.data() + static_cast<std::size_t>(y) * mx;
      for (int X = 0; X < mx; ++X) px_row[X] = pool(row_.data(), px.lo[X], px.hi[X], 1, px.partial[X]);
    }
    for (int Y = 0; Y < my; ++Y)
      for (int X = 0; X < mx; ++X)
        pool_xy_[static_cast<std::size_t>(Y) * mx + X] =
            pool(pool_x_.data() + X, py.lo[Y], py.hi[Y], static_cast<std::size_t>(mx), py.partial[Y]);
    while (Z0 < mz && pz.hi[Z0] <= z) ++Z0;
    for (int Z = Z0; Z < mz && pz.lo[Z] <= z; ++Z) {
      if (z >= pz.hi[Z]) continue;
      std::uint8_t* dst = pool_xyz_.data() + static_cast<std::size_t>(Z) * my * mx;
      for (std::size_t i = 0; i < pool_xy_.size(); ++i) dst[i] = std::max(dst[i], pool_xy_[i]);
    }
  }
  if (nb != 0) {
    out.known[wi] = kw;
    out.occupied[wi] = ow;
  }
  const std::size_t nl = pool_xyz_.size();
  out.lrm_occupied.assign(words_for(nl), 0);
  out.lrm_known.assign(words_for(nl), 0);
  std::size_t L = 0;
  for (int Z = 0; Z < mz; ++Z)
    for (int Y = 0; Y < my; ++Y)
      for (int X = 0; X < mx; ++X, ++L) {
        std::uint8_t st = pool_xyz_[L];
        if (pz.partial[Z]) st = std::max<std::uint8_t>(st, 1);
        if (st != 1) set_bit(out.lrm_known, L);
        if (st == 2) set_bit(out.lrm_occupied, L);
      }
}

Expected<DualMap> OccupancyMap::to_dual_map(const VehicleConfig& vehicle,
                                            const OccupancyPlanningOptions& options) const {
  return dual_map_from_snapshot(snapshot(), vehicle, options);
}

// ---------------------------------------------------------------------------------------------
// Planning map

Expected<DualMap> dual_map_from_snapshot(const OccupancySnapshot& s, const VehicleConfig& vehicle,
                                         const OccupancyPlanningOptions& options) {
  (void)vehicle;  // the resolutions come from the snapshot
  auto b = PlanningMapBuilder::create(options);
  if (!b) return b.status();
  TN_RETURN_IF_ERROR(b->update(s));
  return b->release();
}

}  // namespace tn::map
