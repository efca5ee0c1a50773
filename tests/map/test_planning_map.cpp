// PlanningMapBuilder: the incrementally updated planning map equals a full rebuild from each
// snapshot of a real flight (slides, cells turning occupied / free / unknown); the full build
// equals a cell-by-cell reference; point queries stay exact with points filed by cell.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <random>
#include <tuple>

#include "flight_maps.hpp"
#include "legacy_dual_map.hpp"
#include "tn/map/occupancy.hpp"
#include "tn/map/planning_map.hpp"

namespace tn::map {
namespace {

using V3 = Eigen::Vector3d;

void expect_same_map(const DualMap& a, const DualMap& b, const std::string& what) {
  EXPECT_EQ(a.bounds.min, b.bounds.min) << what;
  EXPECT_EQ(a.bounds.max, b.bounds.max) << what;
  for (const auto& [ga, gb, name] : {std::tuple{&a.hrm_raw, &b.hrm_raw, "hrm_raw"},
                                     {&a.hrm, &b.hrm, "hrm"},
                                     {&a.lrm_raw, &b.lrm_raw, "lrm_raw"},
                                     {&a.lrm, &b.lrm, "lrm"}}) {
    EXPECT_EQ(ga->size(), gb->size()) << what << " " << name;
    EXPECT_EQ(ga->origin(), gb->origin()) << what << " " << name;
    EXPECT_TRUE(ga->words() == gb->words()) << what << " " << name;
  }
  // The same points, and (the order being canonical) in the same order and buckets.
  EXPECT_TRUE(a.points.points() == b.points.points())
      << what << ": " << a.points.points().size() << " vs " << b.points.points().size() << " points";
  const auto& pa = a.points.points();
  const auto& pb = b.points.points();
  const std::size_t n = std::min(pa.size(), pb.size());
  const std::size_t first =
      static_cast<std::size_t>(std::mismatch(pa.begin(), pa.begin() + n, pb.begin()).first - pa.begin());
  if (first < n)
    ADD_FAILURE() << what << ": point " << first << " differs: " << pa[first].transpose() << " vs "
                  << pb[first].transpose();
  EXPECT_EQ(a.points.bucket_origin(), b.points.bucket_origin()) << what;
  EXPECT_EQ(a.points.bucket_dims(), b.points.bucket_dims()) << what;
}

maptest::FlightOptions small_flight() {
  maptest::FlightOptions fo;
  fo.world = "maze";
  fo.points_per_scan = 6000;
  fo.speed_mps = 3.0;
  fo.window_size_m = V3(7.9, 6.1, 2.3);  // dims 99 × 77 × 29: not multiples of the 3-cell buckets
  fo.recenter_distance_m = 0.25;
  return fo;
}

// The planning map a builder keeps up to date along a flight equals dual_map_from_snapshot() of
// every snapshot: after plain updates, slides (several per second), a clear of the map (no
// occupied cell left), a jump without overlap and back, and with the options' variants.
TEST(PlanningMap, IncrementalEqualsFullRebuildAlongAFlight) {
  struct Variant {
    bool frontier, surface;
    int inflation;
  };
  for (const Variant v : {Variant{true, true, 1}, Variant{false, false, 2}}) {
    SCOPED_TRACE(::testing::Message() << "frontier " << v.frontier << " surface " << v.surface);
    auto f = maptest::Flight::create(small_flight());
    ASSERT_TRUE(f.ok()) << f.status().to_string();
    OccupancyPlanningOptions po;
    po.frontier_points = v.frontier;
    po.surface_points = v.surface;
    po.dual.inflation_cells = v.inflation;
    auto b = PlanningMapBuilder::create(po);
    ASSERT_TRUE(b.ok());
    std::size_t incremental = 0, slid = 0, removed = 0, inserted = 0;
    std::array<std::size_t, 3> turned{};  // cells that turned occupied, free, unknown between snapshots
    OccupancySnapshot s, prev;
    for (int k = 0; k < 30; ++k) {
      ASSERT_TRUE(f->step().ok());
      OccupancyMap& m = f->map();
      if (k == 18) m.clear();
      if (k == 24) {
        ASSERT_TRUE(m.slide_to(m.origin() + V3(30, 0, 0)).ok());  // no overlap: a full build
      }
      m.snapshot(s);
      ASSERT_TRUE(b->update(s).ok());
      auto full = dual_map_from_snapshot(s, VehicleConfig{}, po);
      ASSERT_TRUE(full.ok()) << full.status().to_string();
      expect_same_map(b->map(), *full, "snapshot " + std::to_string(k));
      // The inflation is VoxelGrid::inflated's.
      EXPECT_TRUE(b->map().hrm.words() == b->map().hrm_raw.inflated(v.inflation).words()) << k;
      EXPECT_TRUE(b->map().lrm.words() == b->map().lrm_raw.inflated(v.inflation).words()) << k;
      const auto& st = b->last_update();
      EXPECT_EQ(st.points, full->points.points().size());
      EXPECT_EQ(st.full, k == 0 || k == 24 || k == 25) << k;  // 24, 25: there and back, no overlap
      incremental += !st.full;
      slid += !st.full && st.slid;
      removed += st.removed;
      inserted += st.inserted;
      if (k > 0 && prev.origin_cell == s.origin_cell) maptest::count_turned(prev, s, turned);
      prev = s;
    }
    EXPECT_EQ(incremental, 27u);
    EXPECT_GE(slid, 5u);
    EXPECT_GT(removed, 1000u);
    EXPECT_GT(inserted, 1000u);
    EXPECT_GT(turned[0], 0u);
    EXPECT_GT(turned[1], 0u);
    EXPECT_GT(turned[2], 0u);
  }
}

// Cell by cell, independent of the word-parallel code: raw = occupied or unknown, inflated =
// some raw cell within the Chebyshev radius, points = occupied cells at their surface points and
// unknown cells with a free face neighbour at their centres.
TEST(PlanningMap, FullBuildMatchesACellByCellReference) {
  auto f = maptest::Flight::create(small_flight());
  ASSERT_TRUE(f.ok());
  for (int k = 0; k < 6; ++k) ASSERT_TRUE(f->step().ok());
  const OccupancySnapshot s = f->map().snapshot();
  ASSERT_FALSE(s.surface.empty());
  auto d = dual_map_from_snapshot(s, VehicleConfig{});
  ASSERT_TRUE(d.ok());
  const Eigen::Vector3i n = s.dims;
  auto blocked = [&](int x, int y, int z) { return s.state({x, y, z}) != CellState::kFree; };
  std::size_t occupied = 0;
  PointCloud want;
  for (int z = 0; z < n.z(); ++z)
    for (int y = 0; y < n.y(); ++y)
      for (int x = 0; x < n.x(); ++x) {
        ASSERT_EQ(d->hrm_raw.occupied(Index3(x, y, z)), blocked(x, y, z));
        bool near = false;
        for (int dz = -1; dz <= 1 && !near; ++dz)
          for (int dy = -1; dy <= 1 && !near; ++dy)
            for (int dx = -1; dx <= 1 && !near; ++dx) {
              const Eigen::Vector3i c(x + dx, y + dy, z + dz);
              near = (c.array() >= 0).all() && (c.array() < n.array()).all() && blocked(c.x(), c.y(), c.z());
            }
        ASSERT_EQ(d->hrm.occupied(Index3(x, y, z)), near) << x << " " << y << " " << z;
        const V3 centre =
            ((s.origin_cell + Eigen::Vector3i(x, y, z)).cast<double>().array() + 0.5).matrix() * s.resolution_m;
        const CellState st = s.state({x, y, z});
        if (st == CellState::kOccupied) {
          const std::int8_t* q = s.surface.data() + 3 * occupied++;
          want.push_back(centre + V3(q[0], q[1], q[2]) * (s.resolution_m / 254.0));
        } else if (st == CellState::kUnknown) {
          bool frontier = false;
          for (const Eigen::Vector3i& e :
               {Eigen::Vector3i(1, 0, 0), Eigen::Vector3i(-1, 0, 0), Eigen::Vector3i(0, 1, 0),
                Eigen::Vector3i(0, -1, 0), Eigen::Vector3i(0, 0, 1), Eigen::Vector3i(0, 0, -1)})
            frontier |= s.state(Eigen::Vector3i(x, y, z) + e) == CellState::kFree;
          if (frontier) want.push_back(centre);
        }
      }
  for (int z = 0; z < s.lrm_dims.z(); ++z)
    for (int y = 0; y < s.lrm_dims.y(); ++y)
      for (int x = 0; x < s.lrm_dims.x(); ++x)
        ASSERT_EQ(d->lrm_raw.occupied(Index3(x, y, z)), s.lrm_state({x, y, z}) != CellState::kFree);
  EXPECT_GT(occupied, 100u);
  auto less = [](const V3& a, const V3& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  };
  PointCloud got = d->points.points();
  std::sort(got.begin(), got.end(), less);
  std::sort(want.begin(), want.end(), less);
  EXPECT_TRUE(got == want) << got.size() << " vs " << want.size();
}

// The same map as main's from-scratch build (legacy_dual_map.hpp, verbatim): the four grids bit for
// bit and the same obstacle points, up to rounding (main computed a centre from the window's
// origin, this build from the world cell, so the doubles may differ in the last bits) and order
// (main's PointIndex kept generation order, this one bucket order).
TEST(PlanningMap, FullBuildEqualsMainsBuild) {
  auto f = maptest::Flight::create(small_flight());
  ASSERT_TRUE(f.ok());
  std::size_t compared = 0, inexact = 0;
  for (int k = 0; k < 12; ++k) {
    ASSERT_TRUE(f->step().ok());
    if (k % 4 != 3) continue;
    const OccupancySnapshot s = f->map().snapshot();
    auto now = dual_map_from_snapshot(s, VehicleConfig{});
    auto main = legacy::legacy_dual_map_from_snapshot(s, VehicleConfig{}, {});
    ASSERT_TRUE(now.ok() && main.ok());
    EXPECT_TRUE(now->hrm_raw.words() == main->hrm_raw.words()) << k;
    EXPECT_TRUE(now->hrm.words() == main->hrm.words()) << k;
    EXPECT_TRUE(now->lrm_raw.words() == main->lrm_raw.words()) << k;
    EXPECT_TRUE(now->lrm.words() == main->lrm.words()) << k;
    // Sorted by position rounded to 1 µm, then compared within 1e-9 m.
    auto sorted = [](PointCloud p) {
      auto key = [](const V3& v) { return (v * 1e6).array().round().eval(); };
      std::sort(p.begin(), p.end(), [&](const V3& a, const V3& b) {
        const auto ka = key(a), kb = key(b);
        return std::lexicographical_compare(ka.data(), ka.data() + 3, kb.data(), kb.data() + 3);
      });
      return p;
    };
    const PointCloud a = sorted(now->points.points()), b = sorted(main->points.points());
    ASSERT_EQ(a.size(), b.size()) << k;
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_LT((a[i] - b[i]).norm(), 1e-9)
          << k << " point " << i << ": " << a[i].transpose() << " vs " << b[i].transpose();
      inexact += a[i] != b[i];
    }
    compared += a.size();
  }
  EXPECT_GT(compared, 10000u);
  std::printf("FullBuildEqualsMainsBuild: %zu points, %zu differ in the last bits\n", compared, inexact);
}

// Points filed by their cell's block can sit exactly on a bucket face (surface q = ±127); box,
// radius and nearest queries must find them as a brute-force scan does, also for query boxes whose
// faces coincide with the bucket faces.
TEST(PlanningMap, PointQueriesAreExactForPointsOnBucketFaces) {
  OccupancySnapshot s;
  s.resolution_m = 0.08;
  s.lrm_resolution_m = 0.25;
  s.origin_cell = Eigen::Vector3i(-7, 4, -2);
  s.origin = s.origin_cell.cast<double>() * s.resolution_m;
  s.dims = Eigen::Vector3i(20, 17, 9);
  const std::size_t n = static_cast<std::size_t>(s.dims.prod());
  s.occupied.assign((n + 63) / 64, 0);
  s.known.assign((n + 63) / 64, 0);
  std::mt19937 rng(4);
  std::uniform_int_distribution<int> state(0, 5), face(0, 2);
  for (std::size_t l = 0; l < n; ++l) {
    const int st = state(rng);  // 0, 1: unknown; 2, 3: free; 4, 5: occupied
    if (st >= 2) s.known[l >> 6] |= std::uint64_t{1} << (l & 63);
    if (st >= 4) {
      s.occupied[l >> 6] |= std::uint64_t{1} << (l & 63);
      for (int a = 0; a < 3; ++a)
        s.surface.push_back(static_cast<std::int8_t>(face(rng) == 0 ? -127 : face(rng) == 1 ? 127 : 0));
    }
  }
  // The LRM: everything unknown is consistent (its bits are not used by the points).
  s.lrm_dims = Eigen::Vector3i(7, 6, 3);
  s.lrm_occupied.assign(2, 0);
  s.lrm_known.assign(2, 0);
  ASSERT_TRUE(s.validate().ok()) << s.validate().to_string();
  auto d = dual_map_from_snapshot(s, VehicleConfig{});
  ASSERT_TRUE(d.ok()) << d.status().to_string();
  const PointIndex& idx = d->points;
  const PointCloud& pts = idx.points();
  ASSERT_GT(pts.size(), 500u);
  const double b = idx.bucket_size();
  EXPECT_NEAR(b, 0.24, 1e-12);
  std::uniform_real_distribution<double> u(0, 1);
  std::uniform_int_distribution<int> bucket(-1, 8);
  std::vector<std::uint32_t> out;
  for (int q = 0; q < 2000; ++q) {
    // Box corners on bucket faces half of the time.
    V3 lo, hi;
    for (int a = 0; a < 3; ++a) {
      const double base = idx.bucket_origin()[a];
      const double x0 = q % 2 ? base + bucket(rng) * b : s.origin[a] + u(rng) * s.dims[a] * s.resolution_m;
      lo[a] = x0;
      hi[a] = x0 + (q % 3 == 0 ? 0.0 : u(rng) * 0.6);
    }
    idx.box_query(lo, hi, out);
    std::vector<std::uint32_t> want;
    for (std::uint32_t i = 0; i < pts.size(); ++i)
      if ((pts[i].array() >= lo.array()).all() && (pts[i].array() <= hi.array()).all()) want.push_back(i);
    std::sort(out.begin(), out.end());
    ASSERT_EQ(out, want) << "box " << lo.transpose() << " / " << hi.transpose();
    const V3 c = 0.5 * (lo + hi);
    const double r = 0.05 + u(rng) * 0.3;
    idx.radius_query(c, r, out);
    want.clear();
    for (std::uint32_t i = 0; i < pts.size(); ++i)
      if ((pts[i] - c).squaredNorm() <= r * r) want.push_back(i);
    std::sort(out.begin(), out.end());
    ASSERT_EQ(out, want);
    std::uint32_t best = 0;
    double dist = 0;
    double brute = std::numeric_limits<double>::infinity();
    for (const V3& p : pts) brute = std::min(brute, (p - c).norm());
    if (idx.nearest(c, 1.0, best, dist)) {
      EXPECT_NEAR(dist, brute, 1e-12);
    } else {
      EXPECT_GT(brute, 1.0);
    }
  }
}

}  // namespace
}  // namespace tn::map
