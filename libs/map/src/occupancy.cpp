#include "tn/map/occupancy.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace tn::map {

namespace {

constexpr std::int8_t kUnknown = std::numeric_limits<std::int8_t>::min();
constexpr double kMaxCoord = 1e6;  // [m]; keeps lattice indices far from int overflow

std::int8_t quantize(double v) {
  return static_cast<std::int8_t>(std::clamp(std::lround(v * kLogOddsScale), -127L, 127L));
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
    for (std::uint64_t word : occupied) occ += static_cast<std::size_t>(std::popcount(word));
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
  m.hit_.assign(bricks, 0);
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
}

void OccupancyMap::clear() {
  std::fill(cells_.begin(), cells_.end(), kUnknown);
  std::fill(surf_n_.begin(), surf_n_.end(), 0);
}

namespace {
constexpr int kSurfaceWindow = 8;  // the mean follows the last ~8 hits (a moved obstacle, new views)
}  // namespace

void OccupancyMap::add_surface_sample(std::size_t l, const Eigen::Vector3d& p, const Eigen::Vector3i& local) {
  std::uint8_t& n = surf_n_[l];
  if (n < kSurfaceWindow) ++n;
  std::int8_t* m = surf_.data() + 3 * l;
  for (int a = 0; a < 3; ++a) {
    const double u = std::clamp(p[a] * inv_res_ - (origin_cell_[a] + local[a]), 0.0, 1.0);
    const double x = u * 254.0 - 127.0;
    m[a] = static_cast<std::int8_t>(std::clamp(std::lround(m[a] + (x - m[a]) / n), -127L, 127L));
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

// One ray in window-local cell units (cell (i,j,k) = [i, i+1) × ...), from o to e. Cells traversed
// get a miss, except: the cell where the ray starts if `skip_first` and it starts inside the window;
// the cell where it ends if `skip_last` and it ends inside the window; cells hit in this scan. With
// `early_stop` the ray stops at the first cell already given a miss in this scan.
void OccupancyMap::cast_ray(const Eigen::Vector3d& o, const Eigen::Vector3d& e, bool skip_first, bool skip_last,
                            bool early_stop, ScanInsertStats& st) {
  const Eigen::Vector3d d = e - o;
  if (d.squaredNorm() == 0.0) return;
  // Clip t ∈ [0, 1] to the window box [0, dims] (slab method).
  double t0 = 0.0, t1 = 1.0;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (!(o[a] >= 0.0 && o[a] < dims_[a])) return;
      continue;
    }
    double ta = -o[a] / d[a], tb = (dims_[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t0 < t1)) return;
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
  const std::size_t* wx = wx_.data();
  const std::size_t* wy = wy_.data();
  const std::size_t* wz = wz_.data();
  std::uint64_t* touched = touched_.data();
  const std::uint64_t* hit = hit_.data();
  std::int8_t* cells = cells_.data();
  const int q_miss = q_miss_, q_min = q_min_;
  std::size_t visited = 0, updated = 0;
  // Returns false to stop the ray (early stop after `stop_run` consecutive cells already cleared in
  // this scan).
  const int stop_run = early_stop ? opt_.ray_early_stop_cells : std::numeric_limits<int>::max();
  int run = 0;
  auto miss = [&](std::size_t l) {
    const std::uint64_t bit = std::uint64_t{1} << (l & 63);
    std::uint64_t& w = touched[l >> 6];
    if (w & bit) return (hit[l >> 6] & bit) != 0 || ++run < stop_run;
    run = 0;
    w |= bit;
    const int v = cells[l] == kUnknown ? 0 : cells[l];
    cells[l] = static_cast<std::int8_t>(std::max(v + q_miss, q_min));
    ++updated;
    return true;
  };
  // Integer DDA: the ray parameters t ∈ [0, 1] in fixed point (2^40 per unit, so rounding moves a
  // boundary by < 1e-8 cells over any ray that fits the window), scalars rather than arrays indexed
  // by the stepping axis, and a branch-free choice of that axis. The loop-carried chain is then a few
  // 1-cycle integer operations instead of floating-point min/compare/add latencies.
  constexpr double kFix = 1099511627776.0;  // 2^40
  constexpr std::int64_t kInf = std::int64_t{1} << 60;
  auto fix = [&](double t) { return t >= 1e5 ? kInf : static_cast<std::int64_t>(std::llround(t * kFix)); };
  int cx = c[0], cy = c[1], cz = c[2];
  const int sx = step[0], sy = step[1], sz = step[2];
  std::int64_t tx = fix(t_max[0]), ty = fix(t_max[1]), tz = fix(t_max[2]);
  const std::int64_t dx = fix(t_delta[0]), dy = fix(t_delta[1]), dz = fix(t_delta[2]);
  const std::int64_t end = fix(t1);
  const unsigned nx = dims_.x(), ny = dims_.y(), nz = dims_.z();
  bool first = true;
  while (true) {
    const std::size_t l = wz[cz] + wy[cy] + wx[cx];
    const std::int64_t tmin = std::min(tx, std::min(ty, tz));
    const bool last = tmin >= end;  // the ray ends (or leaves the window) inside this cell
    if (!(first && skip_first) && !(last && skip_last)) {
      ++visited;
      if (!miss(l)) break;
    }
    if (last) break;
    first = false;
    const bool bx = tx == tmin;
    const bool by = !bx && ty == tmin;
    const bool bz = !bx && !by;
    cx += bx ? sx : 0;
    cy += by ? sy : 0;
    cz += bz ? sz : 0;
    tx += bx ? dx : 0;
    ty += by ? dy : 0;
    tz += bz ? dz : 0;
    if ((static_cast<unsigned>(cx) >= nx) | (static_cast<unsigned>(cy) >= ny) | (static_cast<unsigned>(cz) >= nz))
      break;
  }
  st.cells_visited += visited;
  st.cells_updated += updated;
}

Expected<ScanInsertStats> OccupancyMap::insert_scan(const Eigen::Vector3d& sensor_origin_world,
                                                    const PointCloud& points_world, TimeNs stamp) {
  if (!sensor_origin_world.allFinite() || sensor_origin_world.cwiseAbs().maxCoeff() > kMaxCoord)
    return InvalidArgument("occupancy map: sensor origin (", sensor_origin_world.transpose(),
                           ") must be finite, within ", kMaxCoord, " m");
  ScanInsertStats st;
  st.rays = points_world.size();
  std::fill(touched_.begin(), touched_.end(), 0);
  std::fill(hit_.begin(), hit_.end(), 0);
  const Eigen::Vector3d& o = sensor_origin_world;
  const double cap2 = opt_.range_cap_m * opt_.range_cap_m, min2 = opt_.min_range_m * opt_.min_range_m;
  const Eigen::Vector3d shift = origin_cell_.cast<double>();
  const Eigen::Vector3d o_local = o * inv_res_ - shift;

  // Pass 1: hits (so that a hit wins over a miss from another ray in the same scan).
  for (const auto& p : points_world) {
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
    ++st.hits;
    const std::size_t l = storage_index(c);
    if (!surf_n_.empty()) add_surface_sample(l, p, c);
    if (get_bit(touched_, l)) continue;
    set_bit(touched_, l);
    set_bit(hit_, l);
    const int v = cells_[l] == kUnknown ? 0 : cells_[l];
    cells_[l] = static_cast<std::int8_t>(std::min(v + q_hit_, static_cast<int>(q_max_)));
    ++st.cells_updated;
  }
  // Pass 2: misses along the rays.
  for (const auto& p : points_world) {
    if (!p.allFinite()) continue;
    const double d2 = (p - o).squaredNorm();
    if (d2 < min2) continue;
    if (d2 > cap2) {
      if (!opt_.clear_no_return) continue;
      const Eigen::Vector3d e = (o + (p - o) * (opt_.range_cap_m / std::sqrt(d2))) * inv_res_ - shift;
      if (opt_.ray_early_stop_cells > 0) {
        cast_ray(e, o_local, false, false, true, st);
      } else {
        cast_ray(o_local, e, false, false, false, st);
      }
    } else if (opt_.ray_early_stop_cells > 0) {
      cast_ray(p * inv_res_ - shift, o_local, true, false, true, st);
    } else {
      cast_ray(o_local, p * inv_res_ - shift, false, true, false, st);
    }
  }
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

OccupancySnapshot OccupancyMap::snapshot() const {
  OccupancySnapshot s;
  snapshot(s);
  return s;
}

void OccupancyMap::snapshot(OccupancySnapshot& out) const {
  const int nx = dims_.x(), ny = dims_.y(), nz = dims_.z();
  out.stamp = stamp_;
  out.origin_cell = origin_cell_;
  out.resolution_m = opt_.resolution_m;
  out.origin = origin();
  out.dims = dims_;
  const std::size_t n = static_cast<std::size_t>(nx) * ny * nz;
  out.occupied.assign(words_for(n), 0);
  out.known.assign(words_for(n), 0);
  out.surface.clear();
  const bool surface = !surf_n_.empty();
  out.lrm_resolution_m = opt_.lrm_resolution_m;
  out.lrm_dims = grid_dims(out.origin, out.max_corner(), opt_.lrm_resolution_m);
  const int mx = out.lrm_dims.x(), my = out.lrm_dims.y(), mz = out.lrm_dims.z();
  PoolAxis px, py, pz;
  make_pool_axis(nx, mx, opt_.resolution_m, opt_.lrm_resolution_m, px);
  make_pool_axis(ny, my, opt_.resolution_m, opt_.lrm_resolution_m, py);
  make_pool_axis(nz, mz, opt_.resolution_m, opt_.lrm_resolution_m, pz);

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

namespace {

// Bit l of the result = bit (l - k) of v (k may be negative), zero where l - k is outside [0, n).
std::vector<std::uint64_t> shifted(const std::vector<std::uint64_t>& v, long long k, std::size_t n) {
  std::vector<std::uint64_t> r(v.size(), 0);
  auto load = [&](long long pos) -> std::uint64_t {  // 64 bits of v from bit pos (may be negative)
    if (pos <= -64 || pos >= static_cast<long long>(v.size()) * 64) return 0;
    if (pos < 0) return v[0] << static_cast<unsigned>(-pos);
    const std::size_t w = static_cast<std::size_t>(pos) >> 6;
    const unsigned o = static_cast<unsigned>(pos & 63);
    std::uint64_t x = v[w] >> o;
    if (o != 0 && w + 1 < v.size()) x |= v[w + 1] << (64 - o);
    return x;
  };
  for (std::size_t w = 0; w < r.size(); ++w) r[w] = load(static_cast<long long>(w) * 64 - k);
  const unsigned tail = n & 63;
  if (tail) r.back() &= (std::uint64_t{1} << tail) - 1;
  return r;
}

void set_run(std::vector<std::uint64_t>& v, std::size_t start, std::size_t len) {
  for (std::size_t i = start; i < start + len; ++i) set_bit(v, i);
}

void push_centers(const std::vector<std::uint64_t>& bits, const Eigen::Vector3i& dims, const Eigen::Vector3d& origin,
                  double h, PointCloud& out) {
  const std::size_t sx = dims.x(), sxy = sx * dims.y();
  for (std::size_t w = 0; w < bits.size(); ++w) {
    std::uint64_t b = bits[w];
    while (b) {
      const std::size_t l = w * 64 + static_cast<unsigned>(std::countr_zero(b));
      b &= b - 1;
      const Eigen::Vector3d c(static_cast<double>(l % sx), static_cast<double>((l / sx) % dims.y()),
                              static_cast<double>(l / sxy));
      out.push_back(origin + (c.array() + 0.5).matrix() * h);
    }
  }
}

Status fill_blocked(VoxelGrid& g, const Eigen::Vector3i& dims, const std::vector<std::uint64_t>& occ,
                    const std::vector<std::uint64_t>& known, const char* name) {
  if (g.size() != dims)
    return Error(ErrorCode::kInternal, "occupancy snapshot: ", name, " grid size (", g.size().transpose(),
                 ") != snapshot dims (", dims.transpose(), ")");
  auto& w = g.words();
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = occ[i] | ~known[i];
  const unsigned tail = g.num_cells() & 63;
  if (tail) w.back() &= (std::uint64_t{1} << tail) - 1;
  return Status::Ok();
}

}  // namespace

Expected<DualMap> dual_map_from_snapshot(const OccupancySnapshot& s, const VehicleConfig& vehicle,
                                         const OccupancyPlanningOptions& options) {
  (void)vehicle;  // the resolutions come from the snapshot
  const Stopwatch sw;
  TN_RETURN_IF_ERROR(s.validate());
  const DualMapOptions& d = options.dual;
  auto same = [](double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); };
  if (d.hrm_resolution_m != 0 && !same(d.hrm_resolution_m, s.resolution_m))
    return InvalidArgument("occupancy planning map: hrm_resolution ", d.hrm_resolution_m,
                           " m differs from the snapshot's ", s.resolution_m, " m (use 0 to take the snapshot's)");
  if (d.lrm_resolution_m != 0 && !same(d.lrm_resolution_m, s.lrm_resolution_m))
    return InvalidArgument("occupancy planning map: lrm_resolution ", d.lrm_resolution_m,
                           " m differs from the snapshot's ", s.lrm_resolution_m, " m (use 0 to take the snapshot's)");
  if (d.inflation_cells < 0 || d.inflation_cells > 10)
    return InvalidArgument("occupancy planning map: inflation_cells = ", d.inflation_cells, " is outside [0, 10]");
  if (!(d.point_bucket_m > 0)) return InvalidArgument("occupancy planning map: point_bucket must be > 0 m");

  DualMap m;
  m.bounds = Aabb{s.origin, s.max_corner()};
  m.hrm_raw = VoxelGrid(m.bounds.min, m.bounds.max, s.resolution_m);
  m.lrm_raw = VoxelGrid(m.bounds.min, m.bounds.max, s.lrm_resolution_m);
  TN_RETURN_IF_ERROR(fill_blocked(m.hrm_raw, s.dims, s.occupied, s.known, "HRM"));
  TN_RETURN_IF_ERROR(fill_blocked(m.lrm_raw, s.lrm_dims, s.lrm_occupied, s.lrm_known, "LRM"));
  m.hrm = m.hrm_raw.inflated(d.inflation_cells);
  m.lrm = m.lrm_raw.inflated(d.inflation_cells);

  PointCloud pts;
  push_centers(s.occupied, s.dims, s.origin, s.resolution_m, pts);
  if (options.surface_points && !s.surface.empty()) {
    // The occupied cells' surface points (same order as their bits): centre + q/254 of a cell per axis.
    const double k = s.resolution_m / 254.0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const std::int8_t* q = s.surface.data() + 3 * i;
      pts[i] += Eigen::Vector3d(q[0], q[1], q[2]) * k;
    }
  }
  if (options.frontier_points) {
    // Unknown cells with a face neighbour that is free: shift the free bits by ±1 cell per axis,
    // masking cells on the faces that would wrap into the next row / plane.
    const std::size_t n = static_cast<std::size_t>(s.dims.x()) * s.dims.y() * s.dims.z();
    const std::size_t nx = s.dims.x(), ny = s.dims.y(), nz = s.dims.z();
    std::vector<std::uint64_t> freeb(s.known.size()), unknown(s.known.size());
    for (std::size_t i = 0; i < freeb.size(); ++i) {
      freeb[i] = s.known[i] & ~s.occupied[i];
      unknown[i] = ~s.known[i];
    }
    if (n & 63) unknown.back() &= (std::uint64_t{1} << (n & 63)) - 1;
    std::vector<std::uint64_t> x_last(freeb.size(), 0), x_first(freeb.size(), 0), y_last(freeb.size(), 0),
        y_first(freeb.size(), 0);
    for (std::size_t r = 0; r < ny * nz; ++r) {
      set_bit(x_first, r * nx);
      set_bit(x_last, r * nx + nx - 1);
    }
    for (std::size_t z = 0; z < nz; ++z) {
      set_run(y_first, z * nx * ny, nx);
      set_run(y_last, (z * ny + ny - 1) * nx, nx);
    }
    auto masked = [&](const std::vector<std::uint64_t>& mask) {
      std::vector<std::uint64_t> r(freeb.size());
      for (std::size_t i = 0; i < r.size(); ++i) r[i] = freeb[i] & ~mask[i];
      return r;
    };
    const long long sx = 1, sy = static_cast<long long>(nx), sz = static_cast<long long>(nx * ny);
    const auto a = shifted(masked(x_last), sx, n), b = shifted(masked(x_first), -sx, n);
    const auto c = shifted(masked(y_last), sy, n), e = shifted(masked(y_first), -sy, n);
    const auto f = shifted(freeb, sz, n), g = shifted(freeb, -sz, n);
    std::vector<std::uint64_t> frontier(freeb.size());
    for (std::size_t i = 0; i < frontier.size(); ++i)
      frontier[i] = unknown[i] & (a[i] | b[i] | c[i] | e[i] | f[i] | g[i]);
    push_centers(frontier, s.dims, s.origin, s.resolution_m, pts);
  }
  m.points = PointIndex(std::move(pts), d.point_bucket_m);
  m.build_time_s = sw.elapsed_s();
  return m;
}

}  // namespace tn::map
