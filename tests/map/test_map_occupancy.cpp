// OccupancyMap: ray casting (hits, misses, unknown), log-odds thresholds, sliding, snapshots, the
// planning DualMap and its rebuild from snapshot bits.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <random>

#include "flight_maps.hpp"
#include "tn/core/config.hpp"
#include "tn/map/occupancy.hpp"

namespace tn::map {
namespace {

using V3 = Eigen::Vector3d;

// A 4 × 4 × 2 m window at 0.1 m centred on the world origin: cells span [-2, 2) × [-2, 2) × [-1, 1).
OccupancyOptions small_options() {
  OccupancyOptions o;
  o.window_size_m = V3(4, 4, 2);
  o.resolution_m = 0.1;
  o.lrm_resolution_m = 0.25;
  return o;
}

OccupancyMap make_map(const OccupancyOptions& o = small_options(), const V3& c = V3::Zero()) {
  auto m = OccupancyMap::create(o, c);
  EXPECT_TRUE(m.ok()) << m.status().to_string();
  return std::move(*m);
}

void insert(OccupancyMap& m, const V3& origin, const PointCloud& pts, TimeNs stamp = 0) {
  auto st = m.insert_scan(origin, pts, stamp);
  ASSERT_TRUE(st.ok()) << st.status().to_string();
}

// A scan of the plane x = wall_x seen from `o`: a grid of directions, each ray-cast analytically.
PointCloud wall_scan(const V3& o, double wall_x, int n_az = 60, int n_el = 25) {
  PointCloud pts;
  for (int i = 0; i < n_az; ++i)
    for (int j = 0; j < n_el; ++j) {
      const double az = -0.6 + 1.2 * i / (n_az - 1), el = -0.3 + 0.6 * j / (n_el - 1);
      const V3 d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      pts.push_back(o + d * ((wall_x - o.x()) / d.x()));
    }
  return pts;
}

TEST(OccupancyOptions, DefaultsValidAndLoadChecksRelations) {
  EXPECT_TRUE(OccupancyOptions{}.validate().ok());
  auto node = ConfigNode::parse("resolution: 0.1\nwindow_size: [10, 10, 4]\nrange_cap: 30\n", "occ.yaml");
  ASSERT_TRUE(node.ok());
  OccupancyOptions o;
  ASSERT_TRUE(o.load(*node).ok());
  EXPECT_EQ(o.resolution_m, 0.1);
  EXPECT_EQ(o.window_size_m, V3(10, 10, 4));
  EXPECT_EQ(o.range_cap_m, 30.0);
  auto bad = ConfigNode::parse("free_threshold: 0.8\n", "occ.yaml");  // above occupied_threshold 0.5
  ASSERT_TRUE(bad.ok());
  OccupancyOptions b;
  const Status s = b.load(*bad);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("free_threshold"), std::string::npos) << s.message();
  OccupancyOptions huge;
  huge.window_size_m = V3(500, 500, 500);
  huge.resolution_m = 0.01;
  EXPECT_FALSE(OccupancyMap::create(huge).ok());
  OccupancyOptions lrm_fine = small_options();
  lrm_fine.lrm_resolution_m = 0.05;  // finer than the HRM
  EXPECT_FALSE(OccupancyMap::create(lrm_fine).ok());
}

TEST(OccupancyMap, WindowIsLatticeAligned) {
  const OccupancyMap m = make_map(small_options(), V3(0.33, -0.07, 0.0));
  EXPECT_EQ(m.dims(), Eigen::Vector3i(40, 40, 20));
  // floor(3.3) - 20 = -17, floor(-0.7) - 20 = -21, 0 - 10.
  EXPECT_EQ(m.origin_cell(), Eigen::Vector3i(-17, -21, -10));
  EXPECT_NEAR(m.origin().x(), -1.7, 1e-12);
}

TEST(OccupancyMap, SingleRayHitFreeAndUnknownBehind) {
  OccupancyMap m = make_map();
  const V3 o(-1.05, 0.05, 0.05), hit(0.95, 0.05, 0.05);
  auto st = m.insert_scan(o, {hit}, 42);
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->rays, 1u);
  EXPECT_EQ(st->hits, 1u);
  EXPECT_EQ(st->cells_visited, 20u);  // x cells -1.1 … 0.8, the hit cell excluded
  EXPECT_EQ(st->cells_updated, 21u);
  EXPECT_EQ(m.stamp(), 42);
  EXPECT_EQ(m.state(hit), CellState::kOccupied);
  EXPECT_NEAR(m.log_odds(hit), 27 / kLogOddsScale, 1e-12);  // 0.85 quantised
  for (double x = -1.05; x < 0.9; x += 0.1) {
    EXPECT_EQ(m.state(V3(x, 0.05, 0.05)), CellState::kFree) << x;
    EXPECT_NEAR(m.log_odds(V3(x, 0.05, 0.05)), -13 / kLogOddsScale, 1e-12) << x;
  }
  for (double x = 1.05; x < 2.0; x += 0.1) EXPECT_EQ(m.state(V3(x, 0.05, 0.05)), CellState::kUnknown) << x;
  EXPECT_EQ(m.state(V3(-1.15, 0.05, 0.05)), CellState::kUnknown);  // behind the sensor
  EXPECT_EQ(m.state(V3(0.05, 0.15, 0.05)), CellState::kUnknown);   // beside the ray
  EXPECT_TRUE(std::isnan(m.log_odds(V3(0.05, 0.15, 0.05))));
  EXPECT_EQ(m.state(V3(5, 0, 0)), CellState::kUnknown);  // outside the window
}

TEST(OccupancyMap, DiagonalRayVisitsAConnectedChainOfCells) {
  OccupancyMap m = make_map();
  const V3 o(-1.23, -0.71, -0.42), hit(1.37, 0.88, 0.61);
  insert(m, o, {hit});
  const OccupancySnapshot s = m.snapshot();
  // Every sample along the open segment lies in a free cell (a 6-connected chain), and the count
  // of free cells equals the number of lattice planes crossed.
  for (int k = 1; k < 1000; ++k) {
    const V3 p = o + (hit - o) * (k / 1000.0);
    if ((p * 10).array().floor().matrix() == (hit * 10).array().floor().matrix()) continue;
    EXPECT_EQ(m.state(p), CellState::kFree) << p.transpose();
  }
  int crossings = 0;
  for (int a = 0; a < 3; ++a)
    crossings += std::abs(static_cast<int>(std::floor(hit[a] * 10)) - static_cast<int>(std::floor(o[a] * 10)));
  std::size_t n_free = 0, n_occ = 0;
  for (int z = 0; z < s.dims.z(); ++z)
    for (int y = 0; y < s.dims.y(); ++y)
      for (int x = 0; x < s.dims.x(); ++x) {
        const CellState c = s.state({x, y, z});
        n_free += c == CellState::kFree;
        n_occ += c == CellState::kOccupied;
      }
  EXPECT_EQ(n_occ, 1u);
  EXPECT_EQ(n_free, static_cast<std::size_t>(crossings));  // crossings + 1 cells, minus the hit cell
}

TEST(OccupancyMap, RangeCapClearsOnlyUpToTheCap) {
  OccupancyOptions o = small_options();
  o.range_cap_m = 1.0;
  OccupancyMap m = make_map(o);
  const V3 s(-1.55, 0.05, 0.05);
  auto st = m.insert_scan(s, {V3(1.55, 0.05, 0.05)}, 0);  // 3.1 m away: a no-return ray
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->no_return, 1u);
  EXPECT_EQ(st->hits, 0u);
  EXPECT_EQ(m.state(V3(-1.05, 0.05, 0.05)), CellState::kFree);
  EXPECT_EQ(m.state(V3(-0.6, 0.05, 0.05)), CellState::kFree);  // the cell containing the cap point
  EXPECT_EQ(m.state(V3(-0.45, 0.05, 0.05)), CellState::kUnknown);
  EXPECT_EQ(m.state(V3(1.55, 0.05, 0.05)), CellState::kUnknown);

  o.clear_no_return = false;
  OccupancyMap n = make_map(o);
  insert(n, s, {V3(1.55, 0.05, 0.05)});
  EXPECT_EQ(n.state(V3(-1.05, 0.05, 0.05)), CellState::kUnknown);
}

TEST(OccupancyMap, IgnoresNonFiniteAndNearPointsAndRejectsBadOrigin) {
  OccupancyOptions o = small_options();
  o.min_range_m = 0.3;
  OccupancyMap m = make_map(o);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto st = m.insert_scan(V3(0.05, 0.05, 0.05), {V3(nan, 0, 0), V3(0.15, 0.05, 0.05)}, 0);
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->ignored, 2u);
  EXPECT_EQ(m.state(V3(0.15, 0.05, 0.05)), CellState::kUnknown);
  EXPECT_FALSE(m.insert_scan(V3(nan, 0, 0), {V3(1, 0, 0)}, 0).ok());
  EXPECT_FALSE(m.insert_scan(V3(1e7, 0, 0), {V3(1, 0, 0)}, 0).ok());
  EXPECT_FALSE(m.slide_to(V3(0, nan, 0)).ok());
}

TEST(OccupancyMap, RepeatedMissesClearAMovingObstacle) {
  OccupancyMap m = make_map();
  const V3 s(-1.55, 0.05, 0.05), obstacle(0.05, 0.05, 0.05), far(1.55, 0.05, 0.05);
  // One hit then misses: 27 → 14 (between the thresholds: unknown) → 1 → -12 (≤ -10: free).
  insert(m, s, {obstacle});
  EXPECT_EQ(m.state(obstacle), CellState::kOccupied);
  insert(m, s, {far});
  EXPECT_EQ(m.state(obstacle), CellState::kUnknown);
  insert(m, s, {far});
  EXPECT_EQ(m.state(obstacle), CellState::kUnknown);
  insert(m, s, {far});
  EXPECT_EQ(m.state(obstacle), CellState::kFree);

  // Saturated: 20 hits clamp at log_odds_max = 3.5 (112 steps); then 7 misses leave it occupied
  // (112 - 91 = 21 ≥ 16), the 8th makes it unknown, the 10th free (-18 ≤ -10).
  for (int i = 0; i < 20; ++i) insert(m, s, {obstacle});
  EXPECT_DOUBLE_EQ(m.log_odds(obstacle), 3.5);
  for (int i = 1; i <= 10; ++i) {
    insert(m, s, {far});
    const CellState want = i <= 7 ? CellState::kOccupied : i <= 9 ? CellState::kUnknown : CellState::kFree;
    EXPECT_EQ(m.state(obstacle), want) << "after " << i << " misses";
  }
  for (int i = 0; i < 30; ++i) insert(m, s, {far});
  EXPECT_DOUBLE_EQ(m.log_odds(obstacle), -2.0);  // clamped at log_odds_min
}

TEST(OccupancyMap, WithinOneScanAHitWinsOverAMiss) {
  OccupancyMap m = make_map();
  const V3 s(-1.55, 0.05, 0.05);
  // Both rays traverse or end in the cell at x = 0.05: hit first or last in the list, same result.
  insert(m, s, {V3(1.55, 0.05, 0.05), V3(0.05, 0.05, 0.05)});
  EXPECT_EQ(m.state(V3(0.05, 0.05, 0.05)), CellState::kOccupied);
  EXPECT_NEAR(m.log_odds(V3(0.05, 0.05, 0.05)), 27 / kLogOddsScale, 1e-12);
  // Each cell is updated once per scan however many rays cross it.
  insert(m, s, {V3(1.55, 0.05, 0.05), V3(1.55, 0.06, 0.05), V3(1.55, 0.04, 0.06)});
  EXPECT_NEAR(m.log_odds(V3(-1.05, 0.05, 0.05)), -26 / kLogOddsScale, 1e-12);
}

TEST(OccupancyMap, EarlyStopOnlyEverLeavesCellsLessFree) {
  // One scan into an empty map: the approximate mode marks the same cells occupied and a subset of
  // the exact mode's free cells (most of them).
  const V3 o(-0.9, 0.02, 0.01);
  PointCloud pts = wall_scan(o, 1.33, 120, 60);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.9, 1.9);
  for (int i = 0; i < 2000; ++i) pts.emplace_back(u(rng), u(rng), 0.5 * u(rng));
  OccupancyMap exact = make_map();
  OccupancyOptions eo = small_options();
  eo.ray_early_stop_cells = 2;
  OccupancyMap early = make_map(eo);
  insert(exact, o, pts);
  insert(early, o, pts);
  const OccupancySnapshot a = exact.snapshot(), b = early.snapshot();
  EXPECT_EQ(a.occupied, b.occupied);
  std::size_t free_a = 0, free_b = 0;
  for (std::size_t w = 0; w < a.known.size(); ++w) {
    const std::uint64_t fa = a.known[w] & ~a.occupied[w], fb = b.known[w] & ~b.occupied[w];
    EXPECT_EQ(fb & ~fa, 0u) << "word " << w;  // free in the fast mode ⇒ free in the exact one
    free_a += std::popcount(fa);
    free_b += std::popcount(fb);
  }
  EXPECT_LT(free_b, free_a);
  EXPECT_GT(free_b, free_a * 8 / 10);
}

TEST(OccupancyMap, SensorFrameOverloadMatchesWorldFrame) {
  OccupancyMap a = make_map(), b = make_map();
  const V3 t(0.11, -0.27, 0.13);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, V3(0.2, 0.3, 1.0).normalized()));
  PointCloud body, world;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int i = 0; i < 200; ++i) {
    body.emplace_back(u(rng), u(rng), 0.4 * u(rng));
    world.push_back(q * body.back() + t);
  }
  insert(a, t, world);
  ASSERT_TRUE(b.insert_scan(t, Eigen::Quaterniond(2 * q.coeffs()), body, 0).ok());  // not normalised: fine
  const OccupancySnapshot sa = a.snapshot(), sb = b.snapshot();
  EXPECT_EQ(sa.occupied, sb.occupied);
  EXPECT_EQ(sa.known, sb.known);
}

// Counts of each state over the whole window.
std::array<std::size_t, 3> census(const OccupancySnapshot& s) {
  std::array<std::size_t, 3> c{};
  for (int z = 0; z < s.dims.z(); ++z)
    for (int y = 0; y < s.dims.y(); ++y)
      for (int x = 0; x < s.dims.x(); ++x) ++c[static_cast<int>(s.state({x, y, z}))];
  return c;
}

TEST(OccupancyMap, SyntheticWallIsOccupiedWithFreeSpaceInFront) {
  OccupancyMap m = make_map();
  const double wall_x = 1.53;
  for (int k = 0; k < 3; ++k)
    insert(m, V3(-1.2 + 0.01 * k, 0.02, 0.01), wall_scan(V3(-1.2 + 0.01 * k, 0.02, 0.01), wall_x));
  const V3 o(-1.2, 0.02, 0.01);
  // The wall's cells (x ∈ [1.5, 1.6)) are occupied across the field of view's interior.
  for (double y = -1.0; y <= 1.0; y += 0.1)
    for (double z = -0.5; z <= 0.5; z += 0.1) {
      const V3 w(1.55, y + 0.05, z + 0.05);
      const V3 d = (w - o).normalized();
      if (std::abs(std::atan2(d.y(), d.x())) > 0.5 || std::abs(std::asin(d.z())) > 0.25) continue;
      EXPECT_EQ(m.state(w), CellState::kOccupied) << w.transpose();
      // In front of it along the same line of sight: free; behind it: unknown.
      for (double f = 0.1; f < 0.9; f += 0.1) EXPECT_EQ(m.state(o + f * (w - o)), CellState::kFree) << f;
      EXPECT_EQ(m.state(w + V3(0.2, 0, 0)), CellState::kUnknown);
    }
  // Nothing occupied anywhere but the wall cells.
  const OccupancySnapshot s = m.snapshot();
  for (int z = 0; z < s.dims.z(); ++z)
    for (int y = 0; y < s.dims.y(); ++y)
      for (int x = 0; x < s.dims.x(); ++x)
        if (s.state({x, y, z}) == CellState::kOccupied) {
          EXPECT_EQ(x, 35) << y << " " << z;  // (1.53 + 2) / 0.1
        }
}

TEST(OccupancyMap, SlideKeepsTheOverlapAndMakesNewCellsUnknown) {
  OccupancyMap m = make_map();
  insert(m, V3(-0.9, 0.02, 0.01), wall_scan(V3(-0.9, 0.02, 0.01), 1.33));
  const OccupancySnapshot before = m.snapshot();
  const auto c0 = census(before);
  ASSERT_GT(c0[0], 500u);
  ASSERT_GT(c0[2], 500u);
  auto moved = m.slide_to(V3(0.74, -0.33, 0.21));
  ASSERT_TRUE(moved.ok());
  EXPECT_TRUE(*moved);
  const OccupancySnapshot after = m.snapshot();
  const Eigen::Vector3i shift = after.origin_cell - before.origin_cell;
  EXPECT_EQ(shift, Eigen::Vector3i(7, -4, 2));  // floor(7.4) - 20 - (-20), floor(-3.3) - 20 + 20, 2
  std::size_t kept = 0;
  for (int z = 0; z < after.dims.z(); ++z)
    for (int y = 0; y < after.dims.y(); ++y)
      for (int x = 0; x < after.dims.x(); ++x) {
        const Eigen::Vector3i c(x, y, z), old = c + shift;
        const bool overlap = (old.array() >= 0).all() && (old.array() < before.dims.array()).all();
        const CellState want = overlap ? before.state(old) : CellState::kUnknown;
        ASSERT_EQ(after.state(c), want) << c.transpose();
        kept += overlap && want != CellState::kUnknown;
      }
  EXPECT_GT(kept, 500u);
  // The world-anchored query agrees.
  EXPECT_EQ(m.state(V3(1.35, 0.05, 0.05)), CellState::kOccupied);
  // Slide far away and back: everything left the window, so all is unknown.
  ASSERT_TRUE(m.slide_to(V3(40, 0, 0)).ok());
  ASSERT_TRUE(m.slide_to(V3(0, 0, 0)).ok());
  EXPECT_EQ(census(m.snapshot())[1], static_cast<std::size_t>(40 * 40 * 20));
  // Same cell: no move.
  auto again = m.slide_to(V3(0.01, 0.02, 0.03));
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(*again);
}

TEST(OccupancyMap, RingOffsetDoesNotChangeInsertion) {
  // A map slid into place (non-zero ring offsets on every axis, both directions) and a map created
  // there must integrate the same scans identically.
  const V3 c(0.52, -0.81, 0.37);
  OccupancyMap fresh = make_map(small_options(), c), slid = make_map(small_options(), V3(-0.9, 0.6, -0.2));
  ASSERT_TRUE(slid.slide_to(V3(1.1, -1.3, 0.6)).ok());
  ASSERT_TRUE(slid.slide_to(c).ok());
  ASSERT_EQ(fresh.origin_cell(), slid.origin_cell());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int scan = 0; scan < 3; ++scan) {
    PointCloud pts;
    for (int i = 0; i < 500; ++i) pts.push_back(c + V3(u(rng), u(rng), 0.5 * u(rng)));
    const V3 o = c + V3(0.1 * scan, -0.05 * scan, 0.02);
    insert(fresh, o, pts);
    insert(slid, o, pts);
  }
  const OccupancySnapshot a = fresh.snapshot(), b = slid.snapshot();
  EXPECT_EQ(a.occupied, b.occupied);
  EXPECT_EQ(a.known, b.known);
  EXPECT_EQ(a.lrm_occupied, b.lrm_occupied);
  EXPECT_EQ(a.lrm_known, b.lrm_known);
  EXPECT_GT(census(a)[2], 100u);
}

void expect_same_snapshot(const OccupancySnapshot& a, const OccupancySnapshot& b, const std::string& what) {
  EXPECT_EQ(a.origin_cell, b.origin_cell) << what;
  EXPECT_EQ(a.dims, b.dims) << what;
  EXPECT_EQ(a.lrm_dims, b.lrm_dims) << what;
  EXPECT_EQ(a.stamp, b.stamp) << what;
  EXPECT_TRUE(a.occupied == b.occupied) << what;
  EXPECT_TRUE(a.known == b.known) << what;
  EXPECT_TRUE(a.lrm_occupied == b.lrm_occupied) << what;
  EXPECT_TRUE(a.lrm_known == b.lrm_known) << what;
  EXPECT_TRUE(a.surface == b.surface) << what;
}

// snapshot() packs the state bits the map keeps up to date with every update; the reference
// classifies every log-odds byte. A flight through a maze with the simulator's LiDAR: many slides
// (in both directions, on a window whose dims are not multiples of the 4-cell bricks), cells that
// turn occupied, free and unknown again, a ball freed, a clear; LRM cells of 0.3 m (not a multiple
// of h) that stick out of the window.
TEST(OccupancySnapshot, MaintainedStateBitsMatchTheLogOdds) {
  maptest::FlightOptions fo;
  fo.world = "maze";
  fo.points_per_scan = 6000;
  fo.speed_mps = 3.0;
  fo.window_size_m = V3(7.9, 6.1, 2.3);
  fo.lrm_resolution_m = 0.3;
  fo.recenter_distance_m = 0.2;
  auto f = maptest::Flight::create(fo);
  ASSERT_TRUE(f.ok()) << f.status().to_string();
  OccupancySnapshot fast, ref;
  std::array<std::size_t, 3> turned{};  // cells that became occupied, free, unknown since the last scan
  OccupancySnapshot prev;
  for (int k = 0; k < 24; ++k) {
    ASSERT_TRUE(f->step().ok());
    OccupancyMap& m = f->map();
    if (k == 10) {
      EXPECT_GT(m.free_unknown_ball(m.origin() + V3(1.0, 1.0, 1.0), 0.5), 0u);
    }
    if (k == 16) {  // forget everything, then slide back and forth
      m.clear();
      ASSERT_TRUE(m.slide_to(m.origin() + V3(-0.8, 2.0, 0.4)).ok());
    }
    m.snapshot(fast);
    m.snapshot_from_log_odds(ref);
    expect_same_snapshot(fast, ref, "scan " + std::to_string(k));
    ASSERT_TRUE(fast.validate().ok()) << fast.validate().to_string();
    if (k > 0 && prev.origin_cell == fast.origin_cell) maptest::count_turned(prev, fast, turned);
    prev = fast;
  }
  EXPECT_GT(turned[0], 0u);
  EXPECT_GT(turned[1], 0u);
  EXPECT_GT(turned[2], 0u);
}

// Exact clearing casts the rays in an order of its own (sorted by direction); the map must not
// depend on the order the returns come in.
TEST(OccupancyMap, ExactClearingDoesNotDependOnThePointOrder) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  PointCloud pts;
  for (int i = 0; i < 4000; ++i) pts.push_back(V3(u(rng), u(rng), 0.4 * u(rng)));
  for (int i = 0; i < 50; ++i) pts.push_back(V3(u(rng), u(rng), 0.4 * u(rng)) * 20);  // beyond the cap
  OccupancyOptions o = small_options();
  o.range_cap_m = 10.0;
  o.surface_points = false;  // a running mean does depend on the order of a cell's returns
  OccupancyMap a = make_map(o), b = make_map(o);
  for (int scan = 0; scan < 3; ++scan) {
    const V3 origin(0.1 * scan, -0.07 * scan, 0.03);
    insert(a, origin, pts);
    PointCloud shuffled = pts;
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    insert(b, origin, shuffled);
  }
  expect_same_snapshot(a.snapshot(), b.snapshot(), "shuffled");
  std::size_t cells = 0;
  for (double x = -1.95; x < 2; x += 0.1)
    for (double y = -1.95; y < 2; y += 0.1)
      for (double z = -0.95; z < 1; z += 0.1) {
        const double la = a.log_odds(V3(x, y, z)), lb = b.log_odds(V3(x, y, z));
        ASSERT_TRUE((std::isnan(la) && std::isnan(lb)) || la == lb) << x << " " << y << " " << z;
        cells += !std::isnan(la);
      }
  EXPECT_GT(cells, 10000u);
}

// LRM cell I overlaps HRM cells i with i·h < (I+1)·r and (i+1)·h > I·r; a cell sticking out of
// the window is at least unknown. Brute force, independent of the pooling code.
CellState brute_lrm(const OccupancySnapshot& s, const Eigen::Vector3i& L) {
  const double h = s.resolution_m, r = s.lrm_resolution_m;
  int lo[3], hi[3];
  bool partial = false;
  for (int a = 0; a < 3; ++a) {
    lo[a] = s.dims[a];
    hi[a] = 0;
    for (int i = 0; i < s.dims[a]; ++i)
      if (i * h < (L[a] + 1) * r - 1e-9 && (i + 1) * h > L[a] * r + 1e-9) {
        lo[a] = std::min(lo[a], i);
        hi[a] = std::max(hi[a], i + 1);
      }
    partial |= (L[a] + 1) * r > s.dims[a] * h + 1e-9;
  }
  int best = partial ? 1 : 0;
  for (int z = lo[2]; z < hi[2]; ++z)
    for (int y = lo[1]; y < hi[1]; ++y)
      for (int x = lo[0]; x < hi[0]; ++x) {
        const CellState c = s.state({x, y, z});
        best = std::max(best, c == CellState::kOccupied ? 2 : c == CellState::kUnknown ? 1 : 0);
      }
  return best == 2 ? CellState::kOccupied : best == 1 ? CellState::kUnknown : CellState::kFree;
}

TEST(OccupancySnapshot, LrmIsTheMaxPoolOfTheHrm) {
  for (const double r : {0.25, 0.3, 0.1}) {
    OccupancyOptions o = small_options();
    o.lrm_resolution_m = r;
    o.window_size_m = V3(4, 3.9, 2.05);  // dims 40 × 39 × 21: r = 0.25 and 0.3 leave partial LRM cells
    OccupancyMap m = make_map(o);
    insert(m, V3(-0.9, 0.02, 0.01), wall_scan(V3(-0.9, 0.02, 0.01), 1.33));
    const OccupancySnapshot s = m.snapshot();
    ASSERT_TRUE(s.validate().ok());
    std::array<std::size_t, 3> count{};
    for (int z = 0; z < s.lrm_dims.z(); ++z)
      for (int y = 0; y < s.lrm_dims.y(); ++y)
        for (int x = 0; x < s.lrm_dims.x(); ++x) {
          const CellState got = s.lrm_state({x, y, z});
          ASSERT_EQ(got, brute_lrm(s, {x, y, z})) << "r " << r << " cell " << x << " " << y << " " << z;
          ++count[static_cast<int>(got)];
        }
    EXPECT_GT(count[0], 0u) << r;
    EXPECT_GT(count[2], 0u) << r;
  }
}

TEST(OccupancySnapshot, ValidateRejectsMalformedSnapshots) {
  OccupancyOptions o = small_options();
  o.window_size_m = V3(4, 3.9, 2.05);  // 40 × 39 × 21 = 32760 cells: the last word has unused bits
  OccupancyMap m = make_map(o);
  insert(m, V3(0.05, 0.05, 0.05), {V3(1.05, 0.05, 0.05)});
  const OccupancySnapshot good = m.snapshot();
  ASSERT_TRUE(good.validate().ok());
  OccupancySnapshot s = good;
  s.occupied.pop_back();
  EXPECT_FALSE(s.validate().ok());
  EXPECT_FALSE(dual_map_from_snapshot(s, VehicleConfig{}).ok());
  s = good;
  s.occupied[3] |= 1;  // an occupied bit that is not known
  s.known[3] &= ~std::uint64_t{1};
  EXPECT_FALSE(s.validate().ok());
  s = good;
  s.lrm_dims.x() += 1;
  EXPECT_FALSE(s.validate().ok());
  s = good;
  s.resolution_m = -0.1;
  EXPECT_FALSE(s.validate().ok());
  s = good;
  s.known.back() |= std::uint64_t{1} << 63;  // past the last cell
  EXPECT_FALSE(s.validate().ok());
  OccupancyPlanningOptions po;
  po.dual.hrm_resolution_m = 0.2;  // differs from the snapshot's 0.1
  EXPECT_FALSE(dual_map_from_snapshot(good, VehicleConfig{}, po).ok());
}

TEST(OccupancyPlanning, UnknownIsOccupiedForPlanning) {
  OccupancyMap m = make_map();
  const V3 o(-1.05, 0.05, 0.05), hit(0.95, 0.05, 0.05);
  insert(m, o, {hit});
  OccupancyPlanningOptions po;
  po.dual.inflation_cells = 0;
  auto d = m.to_dual_map(VehicleConfig{}, po);
  ASSERT_TRUE(d.ok()) << d.status().to_string();
  EXPECT_EQ(d->hrm_raw.size(), m.dims());
  EXPECT_NEAR((d->bounds.min - m.origin()).norm(), 0, 1e-12);
  EXPECT_FALSE(d->hrm_raw.occupied(V3(-0.55, 0.05, 0.05)));  // observed free
  EXPECT_TRUE(d->hrm_raw.occupied(V3(-0.55, 0.15, 0.05)));   // never observed
  EXPECT_TRUE(d->hrm_raw.occupied(hit));
  EXPECT_EQ(d->hrm_raw.count_occupied(), d->hrm_raw.num_cells() - 20);
  // The LRM has no all-free cell (a 0.25 m cell holds more than one ray's width of cells).
  EXPECT_EQ(d->lrm_raw.count_occupied(), d->lrm_raw.num_cells());
  // Points: the hit cell centre, plus the frontier: unknown cells face-adjacent to the 20 free ones.
  std::uint32_t idx = 0;
  double dist = 0;
  ASSERT_TRUE(d->points.nearest(hit, 0.01, idx, dist));
  EXPECT_LT(dist, 1e-9);
  // Each free cell has 4 unknown side neighbours; plus the cell behind the sensor (the one ahead is the hit).
  EXPECT_EQ(d->points.points().size(), 1u + 20u * 4u + 1u);
  po.frontier_points = false;
  auto d2 = m.to_dual_map(VehicleConfig{}, po);
  ASSERT_TRUE(d2.ok());
  EXPECT_EQ(d2->points.points().size(), 1u);
  // Inflated by one cell, nothing along the ray is free any more (it is one cell wide).
  po.dual.inflation_cells = 1;
  auto d3 = m.to_dual_map(VehicleConfig{}, po);
  ASSERT_TRUE(d3.ok());
  EXPECT_EQ(d3->hrm.count_occupied(), d3->hrm.num_cells());
  EXPECT_NEAR(m.covering_radius(), 0.1 * std::sqrt(3.0) / 2, 1e-12);
  EXPECT_NEAR(snapshot_covering_radius(0.08), 0.0693, 1e-4);
}

TEST(OccupancyPlanning, FromSnapshotRoundTripGivesIdenticalMaps) {
  OccupancyMap m = make_map(small_options(), V3(0.3, 0.2, 0.0));
  for (int k = 0; k < 2; ++k) {
    const V3 o(-0.8 + 0.05 * k, 0.1, 0.0);
    insert(m, o, wall_scan(o, 1.43), 1000 + k);
  }
  const OccupancySnapshot s = m.snapshot();
  // What a subscriber rebuilds from the message fields alone (copied field by field).
  OccupancySnapshot r;
  r.stamp = s.stamp;
  r.origin_cell = s.origin_cell;
  r.origin = r.origin_cell.cast<double>() * s.resolution_m;
  r.resolution_m = s.resolution_m;
  r.dims = s.dims;
  r.occupied.assign(s.occupied.begin(), s.occupied.end());
  r.known.assign(s.known.begin(), s.known.end());
  r.lrm_resolution_m = s.lrm_resolution_m;
  r.lrm_dims = s.lrm_dims;
  r.lrm_occupied.assign(s.lrm_occupied.begin(), s.lrm_occupied.end());
  r.lrm_known.assign(s.lrm_known.begin(), s.lrm_known.end());
  r.surface.assign(s.surface.begin(), s.surface.end());
  EXPECT_EQ(r.stamp, 1001);
  auto live = m.to_dual_map(VehicleConfig{});
  auto rebuilt = dual_map_from_snapshot(r, VehicleConfig{});
  ASSERT_TRUE(live.ok()) << live.status().to_string();
  ASSERT_TRUE(rebuilt.ok()) << rebuilt.status().to_string();
  EXPECT_EQ(live->hrm_raw.words(), rebuilt->hrm_raw.words());
  EXPECT_EQ(live->hrm.words(), rebuilt->hrm.words());
  EXPECT_EQ(live->lrm_raw.words(), rebuilt->lrm_raw.words());
  EXPECT_EQ(live->lrm.words(), rebuilt->lrm.words());
  EXPECT_EQ(live->hrm_raw.origin(), rebuilt->hrm_raw.origin());
  EXPECT_EQ(live->lrm_raw.size(), rebuilt->lrm_raw.size());
  ASSERT_EQ(live->points.points().size(), rebuilt->points.points().size());
  for (std::size_t i = 0; i < live->points.points().size(); ++i)
    EXPECT_EQ(live->points.points()[i], rebuilt->points.points()[i]);
  // And the snapshot's states match the live map cell by cell.
  for (int z = 0; z < s.dims.z(); z += 3)
    for (int y = 0; y < s.dims.y(); ++y)
      for (int x = 0; x < s.dims.x(); ++x) {
        const V3 p = s.origin + (Eigen::Vector3d(x, y, z).array() + 0.5).matrix() * s.resolution_m;
        ASSERT_EQ(s.state({x, y, z}), m.state(p));
      }
  // snapshot(out) reuses the buffers and gives the same result.
  OccupancySnapshot again = s;
  m.snapshot(again);
  EXPECT_EQ(again.occupied, s.occupied);
  EXPECT_EQ(again.lrm_known, s.lrm_known);
}

TEST(OccupancyPlanning, WallPointsLieInTheWallCells) {
  OccupancyMap m = make_map();
  const V3 o(-1.2, 0.02, 0.01);
  insert(m, o, wall_scan(o, 1.53));
  OccupancyPlanningOptions po;
  po.frontier_points = false;
  po.surface_points = false;
  auto d = m.to_dual_map(VehicleConfig{}, po);
  ASSERT_TRUE(d.ok());
  ASSERT_GT(d->points.points().size(), 100u);
  for (const V3& p : d->points.points()) EXPECT_NEAR(p.x(), 1.55, 1e-9);  // cell centres
  // Free space in front of the wall is free in the planner's raw HRM; the wall is not.
  EXPECT_FALSE(d->hrm_raw.occupied(V3(0.5, 0.05, 0.05)));
  EXPECT_TRUE(d->hrm_raw.occupied(V3(1.55, 0.05, 0.05)));
}

// Surface points: each occupied cell's point is the mean of the returns that hit it, so a wall
// off the cell centres is where it is, not up to half a cell nearer or farther.
TEST(OccupancyPlanning, SurfacePointsLieOnTheWall) {
  OccupancyMap m = make_map();
  const V3 o(-1.2, 0.02, 0.01);
  for (const double wall_x : {1.53, 1.512}) {
    m.clear();
    insert(m, o, wall_scan(o, wall_x));
    insert(m, o, wall_scan(o, wall_x));
    const OccupancySnapshot s = m.snapshot();
    ASSERT_TRUE(s.validate().ok()) << s.validate().to_string();
    std::size_t occ = 0;
    for (auto w : s.occupied) occ += static_cast<std::size_t>(std::popcount(w));
    EXPECT_EQ(s.surface.size(), 3 * occ);
    OccupancyPlanningOptions po;
    po.frontier_points = false;
    auto d = dual_map_from_snapshot(s, VehicleConfig{}, po);
    ASSERT_TRUE(d.ok());
    ASSERT_EQ(d->points.points().size(), occ);
    for (const V3& p : d->points.points()) {
      EXPECT_NEAR(p.x(), wall_x, 0.1 / 254 + 1e-9);                      // on the plane (quantised)
      EXPECT_TRUE(m.state(p) == CellState::kOccupied) << p.transpose();  // inside its own cell
    }
  }
}

TEST(OccupancyPlanning, SurfacePointsAreResetWithTheCellsAndCanBeOff) {
  OccupancyOptions off = small_options();
  off.surface_points = false;
  OccupancyMap a = make_map(off);
  const V3 o(-1.2, 0.02, 0.01);
  insert(a, o, wall_scan(o, 1.53));
  EXPECT_TRUE(a.snapshot().surface.empty());
  // A slid-out-and-back region forgets its means with its log-odds.
  OccupancyMap m = make_map();
  insert(m, o, wall_scan(o, 1.53));
  ASSERT_TRUE(m.slide_to(V3(-10, 0, 0)).ok());
  ASSERT_TRUE(m.slide_to(V3(0, 0, 0)).ok());
  insert(m, o, wall_scan(o, 1.512));
  auto d = m.to_dual_map(VehicleConfig{}, OccupancyPlanningOptions{});
  ASSERT_TRUE(d.ok());
  OccupancySnapshot s = m.snapshot();
  ASSERT_FALSE(s.surface.empty());
  std::size_t on_wall = 0;
  auto dd = dual_map_from_snapshot(s, VehicleConfig{}, [] {
    OccupancyPlanningOptions p;
    p.frontier_points = false;
    return p;
  }());
  ASSERT_TRUE(dd.ok());
  for (const V3& p : dd->points.points()) on_wall += std::abs(p.x() - 1.512) < 0.001;
  EXPECT_EQ(on_wall, dd->points.points().size()) << "no trace of the wall at 1.53 from before the slide";
  // Malformed surface arrays are rejected.
  s.surface.pop_back();
  EXPECT_FALSE(s.validate().ok());
  s.surface.push_back(-128);
  EXPECT_FALSE(s.validate().ok());
}

}  // namespace
}  // namespace tn::map
