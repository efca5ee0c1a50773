// VoxelGrid inflation, nearest_occupied, first_occupied_on_ray and build_dual_map.
#include <gtest/gtest.h>

#include <random>

#include "../common/options_yaml.hpp"
#include "tn/core/config.hpp"
#include "tn/map/dual_map.hpp"

namespace tn::map {
namespace {

VoxelGrid make_grid(int sx, int sy, int sz, double res = 0.1) {
  return VoxelGrid(Eigen::Vector3d::Zero(), Eigen::Vector3d(sx, sy, sz) * res, res);
}

TEST(Inflation, SingleCellBecomesCube) {
  VoxelGrid g = make_grid(9, 8, 7);
  g.set(Index3(4, 4, 3), true);
  const VoxelGrid f = g.inflated(1);
  EXPECT_EQ(f.count_occupied(), 27u);
  for (int z = 0; z < 7; ++z)
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 9; ++x) {
        const bool inside = std::abs(x - 4) <= 1 && std::abs(y - 4) <= 1 && std::abs(z - 3) <= 1;
        EXPECT_EQ(f.occupied(Index3(x, y, z)), inside) << x << " " << y << " " << z;
      }
  EXPECT_EQ(g.inflated(2).count_occupied(), 125u);
  EXPECT_EQ(g.inflated(0).count_occupied(), 1u);
}

TEST(Inflation, ClippedAtBordersAndOutsideIsOccupied) {
  VoxelGrid g = make_grid(5, 5, 5);
  g.set(Index3(0, 0, 0), true);
  const VoxelGrid f = g.inflated(1);
  EXPECT_EQ(f.count_occupied(), 8u);  // 2x2x2 corner
  EXPECT_TRUE(f.occupied(Index3(1, 1, 1)));
  EXPECT_FALSE(f.occupied(Index3(2, 0, 0)));
  // Outside the grid counts as occupied, but does not inflate inwards.
  EXPECT_TRUE(f.occupied(Index3(-1, 2, 2)));
  EXPECT_TRUE(f.occupied(Index3(2, 5, 2)));
  EXPECT_FALSE(f.occupied(Index3(4, 4, 4)));
  EXPECT_TRUE(f.occupied(Eigen::Vector3d(std::nan(""), 0, 0)));
  EXPECT_TRUE(f.occupied(Eigen::Vector3d(1e300, 0.1, 0.1)));
}

// Word-level dilation against a brute-force Chebyshev dilation, on sizes that straddle words.
TEST(Inflation, MatchesBruteForce) {
  std::mt19937_64 rng(7);
  for (const Index3& size :
       {Index3(70, 5, 3), Index3(64, 3, 4), Index3(1, 9, 9), Index3(130, 2, 2), Index3(63, 7, 1)}) {
    for (int cells : {1, 2, 3}) {
      VoxelGrid g = make_grid(size.x(), size.y(), size.z());
      for (std::size_t l = 0; l < g.num_cells(); ++l)
        if (rng() % 23 == 0) g.set(g.unlinear(l), true);
      const VoxelGrid f = g.inflated(cells);
      for (std::size_t l = 0; l < g.num_cells(); ++l) {
        const Index3 i = g.unlinear(l);
        bool expect = false;
        for (std::size_t m = 0; m < g.num_cells() && !expect; ++m) {
          expect = g.test(m) && ((g.unlinear(m) - i).cwiseAbs().maxCoeff() <= cells);
        }
        ASSERT_EQ(f.test(l), expect) << size.transpose() << " cells " << cells << " at " << i.transpose();
      }
      // Padding bits past the last cell stay clear.
      EXPECT_EQ(f.count_occupied(), [&] {
        std::size_t n = 0;
        for (std::size_t l = 0; l < f.num_cells(); ++l) n += f.test(l);
        return n;
      }());
    }
  }
}

TEST(NearestOccupied, MatchesBruteForce) {
  std::mt19937_64 rng(11);
  VoxelGrid g = make_grid(23, 17, 13);
  for (std::size_t l = 0; l < g.num_cells(); ++l)
    if (rng() % 97 == 0) g.set(g.unlinear(l), true);
  for (int trial = 0; trial < 400; ++trial) {
    const Index3 from(static_cast<int>(rng() % 31) - 4, static_cast<int>(rng() % 25) - 4,
                      static_cast<int>(rng() % 21) - 4);
    const int radius = static_cast<int>(rng() % 9);
    long long best = -1;
    for (std::size_t l = 0; l < g.num_cells(); ++l) {
      if (!g.test(l)) continue;
      const long long d2 = (g.unlinear(l) - from).cast<long long>().squaredNorm();
      if (d2 <= static_cast<long long>(radius) * radius && (best < 0 || d2 < best)) best = d2;
    }
    const auto got = nearest_occupied(g, from, radius);
    if (best < 0) {
      EXPECT_FALSE(got.has_value()) << from.transpose() << " r " << radius;
    } else {
      ASSERT_TRUE(got.has_value()) << from.transpose() << " r " << radius;
      EXPECT_TRUE(g.occupied(*got) && g.in_bounds(*got));
      EXPECT_EQ((*got - from).cast<long long>().squaredNorm(), best) << from.transpose() << " r " << radius;
    }
  }
  EXPECT_FALSE(nearest_occupied(g, Index3(0, 0, 0), -1).has_value());
}

TEST(NearestOccupied, FromOccupiedCellIsItself) {
  VoxelGrid g = make_grid(5, 5, 5);
  g.set(Index3(2, 2, 2), true);
  EXPECT_EQ(*nearest_occupied(g, Index3(2, 2, 2), 0), Index3(2, 2, 2));
  EXPECT_EQ(*nearest_occupied(g, Index3(0, 2, 2), 2), Index3(2, 2, 2));
  EXPECT_FALSE(nearest_occupied(g, Index3(0, 0, 0), 3).has_value());  // 3.46 cells away
  EXPECT_TRUE(nearest_occupied(g, Index3(0, 0, 0), 4).has_value());
}

// Brute force: the occupied cell whose box the ray enters first (slab test on every cell).
std::optional<std::pair<Index3, double>> brute_ray(const VoxelGrid& g, const Eigen::Vector3d& from,
                                                   const Eigen::Vector3d& dir_in, double max_dist) {
  const Eigen::Vector3d dir = dir_in.normalized();
  std::optional<std::pair<Index3, double>> best;
  for (std::size_t l = 0; l < g.num_cells(); ++l) {
    if (!g.test(l)) continue;
    const Index3 i = g.unlinear(l);
    const Eigen::Vector3d lo = g.origin() + i.cast<double>() * g.resolution();
    const Eigen::Vector3d hi = lo + Eigen::Vector3d::Constant(g.resolution());
    double t0 = 0, t1 = max_dist;
    bool hit = true;
    for (int a = 0; a < 3 && hit; ++a) {
      if (dir[a] == 0) {
        hit = from[a] >= lo[a] && from[a] < hi[a];
        continue;
      }
      double ta = (lo[a] - from[a]) / dir[a], tb = (hi[a] - from[a]) / dir[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      hit = t0 <= t1;
    }
    if (hit && (!best || t0 < best->second)) best = std::make_pair(i, t0);
  }
  return best;
}

TEST(RayTraversal, MatchesBruteForce) {
  std::mt19937_64 rng(5);
  auto u = [&] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  VoxelGrid g(Eigen::Vector3d(-0.3, 0.2, 0.05), Eigen::Vector3d(1.9, 1.5, 1.0), 0.1);
  for (std::size_t l = 0; l < g.num_cells(); ++l)
    if (rng() % 25 == 0) g.set(g.unlinear(l), true);
  int hits = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d from(-0.8 + 3.2 * u(), -0.3 + 2.3 * u(), -0.4 + 1.8 * u());
    Eigen::Vector3d dir(u() - 0.5, u() - 0.5, u() - 0.5);
    if (trial % 10 == 0) dir = Eigen::Vector3d(u() - 0.5, 0, 0);  // axis-aligned rays
    const double max_dist = 3.0 * u();
    const auto expect = brute_ray(g, from, dir, max_dist);
    const auto got = first_occupied_on_ray(g, from, dir, max_dist);
    ASSERT_EQ(got.has_value(), expect.has_value()) << "trial " << trial;
    if (got) {
      ++hits;
      EXPECT_EQ(*got, expect->first) << "trial " << trial;
    }
  }
  EXPECT_GT(hits, 200);
  EXPECT_FALSE(first_occupied_on_ray(g, Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Vector3d::Zero(), 1.0).has_value());
}

TEST(DualMap, BuildsBothResolutions) {
  VehicleConfig v;  // r = 0.25, h = 0.08
  PointCloud cloud;
  for (double y = 0; y <= 2.0; y += 0.02)
    for (double z = 0; z <= 1.0; z += 0.02) cloud.emplace_back(1.0, y, z);  // a wall at x = 1
  cloud.emplace_back(50, 50, 50);                                           // outside the bounds
  cloud.emplace_back(std::nan(""), 0, 0);                                   // ignored
  const Aabb bounds{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 2, 1)};
  auto m = build_dual_map(cloud, bounds, v);
  ASSERT_TRUE(m.ok()) << m.status().to_string();
  EXPECT_DOUBLE_EQ(m->lrm.resolution(), 0.25);
  EXPECT_DOUBLE_EQ(m->hrm.resolution(), 0.08);
  EXPECT_EQ(m->lrm.size(), Index3(8, 8, 4));
  EXPECT_EQ(m->hrm.size(), Index3(25, 25, 13));
  EXPECT_EQ(m->points.points().size(), cloud.size() - 2);
  EXPECT_TRUE(m->hrm_raw.occupied(Eigen::Vector3d(1.0, 1.0, 0.5)));
  EXPECT_FALSE(m->hrm_raw.occupied(Eigen::Vector3d(1.1, 1.0, 0.5)));
  EXPECT_TRUE(m->hrm.occupied(Eigen::Vector3d(1.1, 1.0, 0.5)));  // inflated by one cell
  EXPECT_FALSE(m->hrm.occupied(Eigen::Vector3d(1.3, 1.0, 0.5)));
  EXPECT_TRUE(m->lrm.occupied(Eigen::Vector3d(1.4, 1.0, 0.5)));
  EXPECT_FALSE(m->lrm.occupied(Eigen::Vector3d(1.6, 1.0, 0.5)));
  EXPECT_GE(m->build_time_s, 0.0);

  // The consuming overload gives the same maps and points.
  PointCloud moved = cloud;
  auto mm = build_dual_map(std::move(moved), bounds, v);
  ASSERT_TRUE(mm.ok());
  EXPECT_EQ(mm->hrm.words(), m->hrm.words());
  EXPECT_EQ(mm->lrm_raw.words(), m->lrm_raw.words());
  EXPECT_EQ(mm->points.points(), m->points.points());

  DualMapOptions o;
  o.inflation_cells = 0;
  o.lrm_resolution_m = 0.5;
  auto m0 = build_dual_map(cloud, bounds, v, o);
  ASSERT_TRUE(m0.ok());
  EXPECT_EQ(m0->hrm.count_occupied(), m0->hrm_raw.count_occupied());
  EXPECT_DOUBLE_EQ(m0->lrm.resolution(), 0.5);
}

TEST(DualMap, RejectsBadInput) {
  VehicleConfig v;
  EXPECT_FALSE(build_dual_map({}, Aabb{}, v).ok());
  EXPECT_FALSE(build_dual_map({}, Aabb{Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 1, 0)}, v).ok());
  DualMapOptions o;
  o.max_cells = 1000;
  auto m = build_dual_map({}, Aabb{Eigen::Vector3d::Zero(), Eigen::Vector3d(10, 10, 10)}, v, o);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("cells"), std::string::npos);
}

TEST(DualMap, OptionsLoad) {
  const auto o = tn::test::load_yaml<DualMapOptions>("lrm_resolution: 0.3\nhrm_resolution: 0.1\ninflation_cells: 2\n");
  EXPECT_DOUBLE_EQ(o.lrm_resolution_m, 0.3);
  EXPECT_DOUBLE_EQ(o.hrm_resolution_m, 0.1);
  EXPECT_EQ(o.inflation_cells, 2);
  EXPECT_FALSE(tn::test::load_yaml_status<DualMapOptions>("inflation_cells: -1\n").ok());
}

}  // namespace
}  // namespace tn::map
