// World generators: determinism, gap ranges, watertight walls, walls that block a sphere but leave
// the gap's centre line free, forest route, files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include "../common/temp_files.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/map/pcd.hpp"
#include "tn/map/world.hpp"
#include "tn/mapio/pcd.hpp"

namespace tn::map {
namespace {

using mapio::load_obstacles;
using mapio::load_pcd;
using mapio::PcdLoadInfo;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

using tn::test::read_bytes;

std::string tmp_dir() { return tn::test::temp_dir("tn_world_test_"); }
std::string stl_bytes(const TriangleMesh& m, const std::string& name) {
  const std::string p = tmp_dir() + "/" + name;
  EXPECT_TRUE(save_stl(p, m).ok());
  return read_bytes(p);
}

// Every directed edge appears exactly once and its reverse exactly once: closed, oriented 2-manifold.
void expect_watertight(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> count;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) ++count[{t[k], t[(k + 1) % 3]}];
  for (const auto& [e, n] : count) {
    ASSERT_EQ(n, 1) << "edge " << e.first << "-" << e.second << " repeated";
    ASSERT_EQ(count.count({e.second, e.first}), 1u) << "edge " << e.first << "-" << e.second << " has no twin";
  }
}

TEST(Wall, WatertightWithExactArea) {
  std::mt19937_64 rng(4);
  auto u = [&] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  for (int trial = 0; trial < 500; ++trial) {
    const double len = 0.7 + 0.2 * u(), wid = 0.36 + 0.1 * u(), tilt = (u() * 2 - 1) * 89 * kDeg;
    const Eigen::Vector2d c(-0.9 + 1.8 * u(), 0.9 + 1.2 * u());
    auto w = make_wall_with_gap(2.0, 0.1, Eigen::Vector2d(-1.5, 0), Eigen::Vector2d(1.5, 3), c, len, wid, tilt);
    ASSERT_TRUE(w.ok()) << w.status().to_string();
    ASSERT_EQ(w->vertices.size(), 16u);
    ASSERT_EQ(w->num_triangles(), 32u);
    expect_watertight(*w);
    // Area: two holed faces + four hole faces + rim.
    const double expect = 2 * (9 - len * wid) + 0.1 * 2 * (len + wid) + 0.1 * 2 * (3 + 3);
    EXPECT_NEAR(w->area(), expect, 1e-9);
    // Outward orientation: the signed volume is the solid's volume.
    double vol = 0;
    for (std::size_t t = 0; t < w->num_triangles(); ++t)
      vol += w->corner(t, 0).dot(w->corner(t, 1).cross(w->corner(t, 2))) / 6;
    EXPECT_NEAR(vol, 0.1 * (9 - len * wid), 1e-9);
  }
  EXPECT_FALSE(
      make_wall_with_gap(0, 0.1, Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1), Eigen::Vector2d(0.1, 0.5), 0.7, 0.36, 0)
          .ok());  // the hole sticks out of the wall
}

TEST(Maze, DeterministicPerSeed) {
  auto a = make_maze(3), b = make_maze(3), c = make_maze(4);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(stl_bytes(a->mesh, "a.stl"), stl_bytes(b->mesh, "b.stl"));
  EXPECT_NE(stl_bytes(a->mesh, "a.stl"), stl_bytes(c->mesh, "c.stl"));
  EXPECT_EQ(a->goal, b->goal);
}

TEST(Maze, GapsWithinStatedRanges) {
  VehicleConfig v;
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    MazeOptions o;
    o.walls = 1 + static_cast<int>(seed % 10);
    auto w = make_maze(seed, o);
    ASSERT_TRUE(w.ok()) << w.status().to_string();
    ASSERT_EQ(w->gaps.size(), static_cast<std::size_t>(o.walls));
    EXPECT_NEAR(w->gaps.front().center.x() - w->start.x(), 1.5, 1e-12);
    const double after = w->goal.x() - w->gaps.back().center.x();
    EXPECT_GE(after, 1.5);
    EXPECT_LE(after, 2.0);
    EXPECT_NEAR(w->start.z(), 1.5, 1e-12);
    for (const Gap& g : w->gaps) {
      EXPECT_GE(g.width, 0.36);
      EXPECT_LE(g.width, 0.46);
      EXPECT_LT(g.width, 2 * v.radius_m);
      EXPECT_GE(g.length, 0.7);
      EXPECT_GE(g.length, 2 * v.radius_m + 0.2);
      EXPECT_LE(g.length, 0.9);
      EXPECT_LE(std::fabs(g.tilt_rad), 60 * kDeg);
      EXPECT_LE(g.thickness, 0.15);
      // The hole keeps 0.5 m from the corridor's faces.
      for (double sl : {-0.5, 0.5})
        for (double sw : {-0.5, 0.5}) {
          const Eigen::Vector3d corner = g.center + sl * g.length * g.long_axis() + sw * g.width * g.short_axis();
          EXPECT_GE(corner.y(), -1.5 + 0.5 - 1e-9);
          EXPECT_LE(corner.y(), 1.5 - 0.5 + 1e-9);
          EXPECT_GE(corner.z(), 0.5 - 1e-9);
          EXPECT_LE(corner.z(), 3.0 - 0.5 + 1e-9);
        }
    }
  }
  MazeOptions bad;
  bad.walls = 11;
  EXPECT_FALSE(make_maze(1, bad).ok());
  bad = MazeOptions{};
  bad.gap.width_max_m = 0.55;  // a sphere of radius 0.25 would pass
  EXPECT_FALSE(make_maze(1, bad).ok());
  bad = MazeOptions{};
  bad.wall_thickness_m = 0.2;
  EXPECT_FALSE(make_maze(1, bad).ok());
}

// Cells reachable (26-connected) from `from` through free cells of `g`.
std::vector<bool> flood(const VoxelGrid& g, const Index3& from) {
  std::vector<bool> seen(g.num_cells(), false);
  if (g.occupied(from)) return seen;
  std::deque<Index3> q{from};
  seen[g.linear(from)] = true;
  while (!q.empty()) {
    const Index3 c = q.front();
    q.pop_front();
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const Index3 n = c + Index3(dx, dy, dz);
          if (g.occupied(n) || seen[g.linear(n)]) continue;
          seen[g.linear(n)] = true;
          q.push_back(n);
        }
  }
  return seen;
}

TEST(Maze, WallsBlockTheSphereButTheGapCentreLineIsFree) {
  VehicleConfig v;
  for (std::uint64_t seed : {1u, 2u, 3u, 8u}) {
    auto w = make_maze(seed);
    ASSERT_TRUE(w.ok());
    const PointCloud cloud = sample_surface(w->mesh, 0.05);
    auto m = build_dual_map(cloud, w->bounds, v);
    ASSERT_TRUE(m.ok()) << m.status().to_string();
    // The LRM (inflated) is a sphere-of-radius-r configuration space: nothing past the first wall
    // is reachable from the start, not even diagonally.
    const auto reach = flood(m->lrm, m->lrm.to_index(w->start));
    ASSERT_TRUE(reach[m->lrm.linear(m->lrm.to_index(w->start))]);
    const double wall_x = w->gaps.front().center.x();
    for (std::size_t l = 0; l < reach.size(); ++l) {
      if (reach[l]) {
        ASSERT_LT(m->lrm.to_center(m->lrm.unlinear(l)).x(), wall_x) << "seed " << seed;
      }
    }
    // The inflated HRM (the HRS's map) still leaves every gap open: the goal is reachable.
    const auto reach_hrm = flood(m->hrm, m->hrm.to_index(w->start));
    EXPECT_TRUE(reach_hrm[m->hrm.linear(m->hrm.to_index(w->goal))]) << "seed " << seed;
    // Along each gap's centre line no sample is within h + 0.05 m.
    for (const Gap& g : w->gaps) {
      for (double s = -0.3; s <= 0.3; s += 0.01) {
        const Eigen::Vector3d p = g.center + s * g.normal;
        EXPECT_FALSE(m->points.any_within(p, v.half_height_m + 0.05)) << "seed " << seed << " at " << p.transpose();
      }
      // ...but a sphere of radius r centred on the gap touches the wall.
      EXPECT_TRUE(m->points.any_within(g.center, v.radius_m));
    }
  }
}

TEST(Maze, PillarsKeepTheRouteFree) {
  MazeOptions o;
  o.pillars_per_bay = 3;
  auto w = make_maze(5, o);
  ASSERT_TRUE(w.ok()) << w.status().to_string();
  EXPECT_GT(w->pillars.size(), 0u);
  for (const Aabb& p : w->pillars) {
    EXPECT_FALSE(p.expanded(0.3).contains(w->start));
    EXPECT_FALSE(p.expanded(0.3).contains(w->goal));
    for (const Gap& g : w->gaps) EXPECT_GT(std::fabs(p.center().x() - g.center.x()), 0.3);
  }
  auto again = make_maze(5, o);
  EXPECT_EQ(stl_bytes(w->mesh, "p1.stl"), stl_bytes(again->mesh, "p2.stl"));
}

TEST(Forest, CourseWallsAndRoute) {
  auto w = make_forest(7);
  ASSERT_TRUE(w.ok()) << w.status().to_string();
  EXPECT_GE(w->gaps.size(), 5u);
  const Eigen::Vector3d size = w->bounds.size();
  EXPECT_GE(size.y(), 8.0);
  EXPECT_LE(size.y(), 12.0);
  EXPECT_NEAR(size.z(), 4.0, 1e-12);
  double route = (w->gaps.front().center - w->start).norm() + (w->goal - w->gaps.back().center).norm();
  for (std::size_t i = 0; i + 1 < w->gaps.size(); ++i) route += (w->gaps[i + 1].center - w->gaps[i].center).norm();
  EXPECT_GT(route, 150.0);
  EXPECT_LT(route, 175.0);
  EXPECT_GT(w->pillars.size(), 100u);
  for (const Gap& g : w->gaps) {
    EXPECT_GE(g.width, 0.36);
    EXPECT_LE(g.width, 0.46);
    EXPECT_LE(std::fabs(g.tilt_rad), 60 * kDeg);
  }
  // Pillars stay off the straight approach to every gap, and off start and goal.
  for (const Aabb& p : w->pillars) {
    EXPECT_FALSE(p.expanded(0.9).contains(Eigen::Vector3d(w->start.x(), w->start.y(), 1)));
    for (const Gap& g : w->gaps) {
      for (double s = -1.5; s <= 1.5; s += 0.1) {
        const Eigen::Vector3d q = g.center + s * g.normal;
        EXPECT_FALSE(p.expanded(0.9).contains(q));
      }
    }
  }
  // Each wall spans the channel: in the LRM no path gets past the first wall.
  VehicleConfig v;
  const Aabb region{w->bounds.min, Eigen::Vector3d(w->gaps[1].center.x(), w->bounds.max.y(), w->bounds.max.z())};
  auto m = build_dual_map(sample_surface(w->mesh, 0.05), region, v);
  ASSERT_TRUE(m.ok());
  const auto reach = flood(m->lrm, m->lrm.to_index(w->start));
  for (std::size_t l = 0; l < reach.size(); ++l)
    if (reach[l]) {
      ASSERT_LT(m->lrm.to_center(m->lrm.unlinear(l)).x(), w->gaps[0].center.x());
    }

  auto same = make_forest(7), other = make_forest(8);
  ASSERT_TRUE(same.ok() && other.ok());
  EXPECT_EQ(stl_bytes(w->mesh, "f1.stl"), stl_bytes(same->mesh, "f2.stl"));
  EXPECT_NE(stl_bytes(w->mesh, "f1.stl"), stl_bytes(other->mesh, "f3.stl"));
}

TEST(World, WriteAndReadBack) {
  auto w = make_maze(3);
  ASSERT_TRUE(w.ok());
  const std::string prefix = tmp_dir() + "/sub/dir/m";
  ASSERT_TRUE(write_world(*w, prefix, 0.05).ok());
  auto mesh = load_stl(prefix + ".stl");
  ASSERT_TRUE(mesh.ok()) << mesh.status().to_string();
  EXPECT_EQ(mesh->num_triangles(), w->mesh.num_triangles());
  auto cloud = load_pcd(prefix + ".pcd");
  ASSERT_TRUE(cloud.ok()) << cloud.status().to_string();
  EXPECT_EQ(cloud->size(), count_surface_samples(w->mesh, 0.05));
  auto info = load_world_info(prefix + ".yaml");
  ASSERT_TRUE(info.ok()) << info.status().to_string();
  EXPECT_EQ(info->kind, "maze");
  EXPECT_EQ(info->seed, 3u);
  EXPECT_LT((info->start - w->start).norm(), 1e-6);
  EXPECT_LT((info->goal - w->goal).norm(), 1e-6);
  EXPECT_LT((info->bounds.max - w->bounds.max).norm(), 1e-6);
  ASSERT_EQ(info->gaps.size(), w->gaps.size());
  EXPECT_NEAR(info->gaps[2].tilt_rad, w->gaps[2].tilt_rad, 1e-7);
  EXPECT_NEAR(info->gaps[2].width, w->gaps[2].width, 1e-7);
  EXPECT_EQ(info->mesh_path, prefix + ".stl");
  EXPECT_TRUE(load_obstacles(info->cloud_path).ok());
  EXPECT_FALSE(load_world_info(prefix + ".stl").ok());
}

TEST(World, Office) {
  auto w = make_office(std::string(TN_SOURCE_DIR) + "/data/worlds/office/office.stl");
  ASSERT_TRUE(w.ok()) << w.status().to_string();
  EXPECT_EQ(w->mesh.num_triangles(), 6869u);
  EXPECT_TRUE(w->bounds.contains(w->start));
  EXPECT_TRUE(w->bounds.contains(w->goal));
  EXPECT_NEAR((w->goal - w->start).norm(), 20.52, 0.01);
  const PointIndex idx(sample_surface(w->mesh, 0.05));
  EXPECT_FALSE(idx.any_within(w->start, 0.3));
  EXPECT_FALSE(idx.any_within(w->goal, 0.3));
  EXPECT_FALSE(make_office("/nonexistent/office.stl").ok());
}

}  // namespace
}  // namespace tn::map
