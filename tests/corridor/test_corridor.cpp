// Corridors: seeds inside, no obstacle point inside, on random clouds; Chebyshev balls of known shapes.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../common/options_yaml.hpp"
#include "tn/corridor/corridor.hpp"

namespace tn::corridor {
namespace {

using map::PointCloud;
using map::PointIndex;

PointCloud random_cloud(std::mt19937& rng, int n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  PointCloud pts;
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < n; ++i) {
    pts.emplace_back(lo.x() + (hi.x() - lo.x()) * u(rng), lo.y() + (hi.y() - lo.y()) * u(rng),
                     lo.z() + (hi.z() - lo.z()) * u(rng));
  }
  return pts;
}

double dist_to_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * d)).norm();
}

// Every obstacle point (margin balls included) is outside or on the boundary.
void expect_no_point_inside(const Polytope& poly, const PointCloud& pts, double margin) {
  for (const auto& p : pts) {
    ASSERT_GE(poly.max_violation(p), margin - 1e-9) << "obstacle point inside: " << p.transpose();
  }
}

TEST(Corridor, PointSeedsOnRandomClouds) {
  std::mt19937 rng(2024);
  const Eigen::Vector3d lo(0, 0, 0), hi(6, 6, 3);
  CorridorBuilder builder;
  int tested = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const PointCloud pts = random_cloud(rng, 1500, lo, hi);
    const PointIndex index(pts, 0.3);
    for (int k = 0; k < 10; ++k) {
      const PointCloud s = random_cloud(rng, 1, lo, hi);
      auto r = builder.point(s[0], index);
      ASSERT_TRUE(r.ok()) << r.status().to_string();
      EXPECT_TRUE(r->seed_inside);
      EXPECT_TRUE(r->poly.contains(s[0]));
      EXPECT_LT(r->poly.max_violation(s[0]), 0);  // strictly inside
      EXPECT_EQ(r->num_uncovered, 0);
      EXPECT_GT(r->num_obstacles_considered, 0);
      EXPECT_EQ(r->poly.num_planes(), r->num_obstacle_planes + 6);
      expect_no_point_inside(r->poly, pts, 0);
      for (int i = 0; i < r->poly.num_planes(); ++i) EXPECT_NEAR(r->poly.A.row(i).norm(), 1.0, 1e-12);
      const ChebyshevBall ball = chebyshev_center(r->poly);
      EXPECT_TRUE(ball.has_interior());
      EXPECT_TRUE(r->poly.contains(ball.center));
      ++tested;
    }
  }
  EXPECT_EQ(tested, 400);
}

TEST(Corridor, PointSeedWithMarginExcludesTheBalls) {
  std::mt19937 rng(5);
  const Eigen::Vector3d lo(0, 0, 0), hi(5, 5, 3);
  CorridorOptions o;
  o.point_margin_m = 0.05;
  CorridorBuilder builder(o);
  int inside = 0, total = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const PointCloud pts = random_cloud(rng, 800, lo, hi);
    const PointIndex index(pts);
    for (int k = 0; k < 10; ++k) {
      const Eigen::Vector3d s = random_cloud(rng, 1, lo, hi)[0];
      auto r = builder.point(s, index);
      ASSERT_TRUE(r.ok());
      expect_no_point_inside(r->poly, pts, o.point_margin_m);
      std::uint32_t nearest;
      double d = 0;
      const bool clear = !index.nearest(s, 0.06, nearest, d);  // no point within margin + 1 cm
      if (clear) {
        EXPECT_TRUE(r->seed_inside);
      }
      inside += r->seed_inside;
      ++total;
    }
  }
  EXPECT_GT(inside, total / 2);
}

TEST(Corridor, LineSeedsOnRandomClouds) {
  std::mt19937 rng(77);
  const Eigen::Vector3d lo(0, 0, 0), hi(6, 6, 3);
  CorridorBuilder builder;
  std::uniform_real_distribution<double> len(0.1, 1.5), ang(-M_PI, M_PI), el(-0.6, 0.6);
  int tested = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const PointCloud pts = random_cloud(rng, 1500, lo, hi);
    const PointIndex index(pts, 0.3);
    for (int k = 0; k < 10; ++k) {
      const Eigen::Vector3d a = random_cloud(rng, 1, lo, hi)[0];
      const double th = ang(rng), ph = el(rng);
      const Eigen::Vector3d b =
          a + len(rng) * Eigen::Vector3d(std::cos(th) * std::cos(ph), std::sin(th) * std::cos(ph), std::sin(ph));
      double clearance = 1e9;
      for (const auto& p : pts) clearance = std::min(clearance, dist_to_segment(p, a, b));
      if (clearance < 1e-3) continue;
      auto r = builder.line(a, b, index);
      ASSERT_TRUE(r.ok()) << r.status().to_string();
      EXPECT_TRUE(r->seed_inside);
      for (int t = 0; t <= 10; ++t) EXPECT_LT(r->poly.max_violation(a + (b - a) * (t / 10.0)), 0);
      EXPECT_EQ(r->num_uncovered, 0);
      expect_no_point_inside(r->poly, pts, 0);
      // The ellipsoid: long axis along the segment, no obstacle point strictly inside.
      const Ellipsoid& E = r->ellipsoid;
      EXPECT_NEAR(E.axes.x(), 0.5 * (b - a).norm(), 1e-12);
      EXPECT_NEAR(std::abs(E.R.col(0).dot((b - a).normalized())), 1.0, 1e-12);
      EXPECT_LE(E.axes.y(), E.axes.z() + 1e-12);
      for (const auto& p : pts) {
        const Eigen::Vector3d q = E.R.transpose() * (p - E.center);
        EXPECT_GE(q.cwiseQuotient(E.axes).squaredNorm(), 1 - 1e-9);
      }
      ++tested;
    }
  }
  EXPECT_GT(tested, 300);
}

// Two walls of points at y = ±w/2 (|x| <= 1, |z| <= 1): a gap of width w along x.
PointCloud gap_walls(double w, double step = 0.02) {
  PointCloud pts;
  for (double x = -1; x <= 1 + 1e-9; x += step)
    for (double z = -1; z <= 1 + 1e-9; z += step) {
      pts.emplace_back(x, -w / 2, z);
      pts.emplace_back(x, w / 2, z);
    }
  return pts;
}

TEST(Corridor, LineSeedThroughAGapSpansTheGap) {
  const PointCloud pts = gap_walls(0.4);
  const PointIndex index(pts, 0.2);
  const Eigen::Vector3d a(-0.3, 0, 0), b(0.3, 0, 0);
  auto r = line_corridor(a, b, index);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->seed_inside);
  expect_no_point_inside(r->poly, pts, 0);
  // The polytope fills the slab between the walls: the inscribed ball has radius ~w/2.
  const ChebyshevBall ball = chebyshev_center(r->poly);
  EXPECT_NEAR(ball.radius, 0.2, 0.02);
  EXPECT_LT(std::abs(ball.center.y()), 0.02);
  // Points at ±0.15 m across the gap are inside; beyond the walls they are not.
  EXPECT_TRUE(r->poly.contains(Eigen::Vector3d(0, 0.15, 0)));
  EXPECT_TRUE(r->poly.contains(Eigen::Vector3d(0.8, -0.15, 0.5)));
  EXPECT_FALSE(r->poly.contains(Eigen::Vector3d(0, 0.25, 0)));
  // Box clip along the segment: |b-a|/2 + 1.5 = 1.8 m from the midpoint in x.
  EXPECT_TRUE(r->poly.contains(Eigen::Vector3d(1.75, 0, 0)));
  EXPECT_FALSE(r->poly.contains(Eigen::Vector3d(1.85, 0, 0)));
  // The short axis across the gap was shrunk to about the half-width.
  EXPECT_LE(r->ellipsoid.axes.y(), 0.2 + 1e-9);
}

TEST(Corridor, EmptySpaceGivesTheLocalBox) {
  const PointIndex empty;
  auto r = point_corridor(Eigen::Vector3d(1, 2, 3), empty);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->poly.num_planes(), 6);
  EXPECT_EQ(r->num_obstacles_considered, 0);
  EXPECT_NEAR(chebyshev_center(r->poly).radius, 1.0, 1e-9);
  EXPECT_TRUE(r->poly.contains(Eigen::Vector3d(2.49, 3.49, 3.99)));
  EXPECT_FALSE(r->poly.contains(Eigen::Vector3d(2.51, 2, 3)));
  // A vertical line seed: axis 1 vertical, axis 2 = world y.
  auto v = line_corridor(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 1), empty);
  ASSERT_TRUE(v.ok());
  // Axis 1 (z): midpoint 0.5 ± (0.5 + 1.5); axis 2 (y): ±1.5; axis 3 (−x): ±1.0.
  EXPECT_TRUE(v->poly.contains(Eigen::Vector3d(0, 0, 2.49)));
  EXPECT_FALSE(v->poly.contains(Eigen::Vector3d(0, 0, 2.51)));
  EXPECT_TRUE(v->poly.contains(Eigen::Vector3d(0, 0, -1.49)));
  EXPECT_TRUE(v->poly.contains(Eigen::Vector3d(0, 1.49, 0.5)));
  EXPECT_TRUE(v->poly.contains(Eigen::Vector3d(0.99, 0, 0.5)));
  EXPECT_FALSE(v->poly.contains(Eigen::Vector3d(1.01, 0, 0.5)));
}

TEST(Corridor, RejectsBadInput) {
  const PointCloud pts = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)};
  const PointIndex index(pts);
  EXPECT_EQ(point_corridor(Eigen::Vector3d(0, 0, 0), index).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(line_corridor(Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(0.5, 0, 0), index).status().code(),
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(point_corridor(Eigen::Vector3d(NAN, 0, 0), index).status().code(), ErrorCode::kInvalidArgument);
  CorridorOptions o;
  o.box_half_extents_m.x() = 0;
  EXPECT_EQ(point_corridor(Eigen::Vector3d(0.5, 0.5, 0), index, o).status().code(), ErrorCode::kInvalidArgument);
  o = {};
  o.max_planes = 0;
  EXPECT_FALSE(o.validate().ok());
  // A tiny plane budget leaves points uncovered, and says so.
  const PointCloud ring = gap_walls(0.4, 0.1);
  CorridorOptions few;
  few.max_planes = 1;
  auto r = point_corridor(Eigen::Vector3d(0, 0, 0), PointIndex(ring), few);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->num_obstacle_planes, 1);
  EXPECT_GT(r->num_uncovered, 0);
}

TEST(Corridor, OptionsLoadFromYaml) {
  const auto o =
      tn::test::load_yaml<CorridorOptions>("box_half_extents: [2.0, 1.0, 0.5]\npoint_margin: 0.04\nmax_planes: 32\n");
  EXPECT_EQ(o.box_half_extents_m, Eigen::Vector3d(2.0, 1.0, 0.5));
  EXPECT_EQ(o.point_margin_m, 0.04);
  EXPECT_EQ(o.max_planes, 32);
  EXPECT_FALSE(tn::test::load_yaml_status<CorridorOptions>("point_margin: -1\n").ok());
}

TEST(Polytope, ContainsShrinkIntersect) {
  const Polytope box = Polytope::box(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 2, 2));
  EXPECT_TRUE(box.contains(Eigen::Vector3d(1, 1, 1)));
  EXPECT_TRUE(box.contains(Eigen::Vector3d(2, 2, 2)));
  EXPECT_FALSE(box.contains(Eigen::Vector3d(2.01, 1, 1)));
  EXPECT_TRUE(box.contains(Eigen::Vector3d(2.01, 1, 1), 0.02));
  const Polytope s = box.shrunk(0.5);
  EXPECT_TRUE(s.contains(Eigen::Vector3d(1.5, 1.5, 0.5)));
  EXPECT_FALSE(s.contains(Eigen::Vector3d(1.6, 1, 1)));
  EXPECT_NEAR(box.max_violation(Eigen::Vector3d(1, 1, 1)), -1, 1e-12);
  Polytope p;
  p.add_plane(Eigen::Vector3d(0, 0, 2), 2);  // z <= 1
  EXPECT_NEAR(p.A.row(0).norm(), 1, 1e-15);
  EXPECT_NEAR(p.b(0), 1, 1e-15);
  EXPECT_EQ(box.intersected(p).num_planes(), 7);
}

TEST(Chebyshev, KnownShapes) {
  // Overlap of two boxes: [1,2]×[0.5,1.5]×[0,2] → radius 0.5.
  const Polytope a = Polytope::box(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 2, 2));
  const Polytope b = Polytope::box(Eigen::Vector3d(1, 0.5, -1), Eigen::Vector3d(3, 1.5, 5));
  EXPECT_NEAR(overlap_ball_radius(a, b), 0.5, 1e-9);
  const ChebyshevBall ab = chebyshev_center(a.intersected(b));
  EXPECT_NEAR(ab.center.x(), 1.5, 1e-9);
  EXPECT_NEAR(ab.center.y(), 1.0, 1e-9);
  EXPECT_TRUE(ab.bounded);
  // Touching boxes: radius 0. Disjoint (gap 1): radius -0.5, no interior.
  const Polytope c = Polytope::box(Eigen::Vector3d(2, 0, 0), Eigen::Vector3d(3, 1, 1));
  EXPECT_NEAR(overlap_ball_radius(a, c), 0.0, 1e-9);
  const Polytope d = Polytope::box(Eigen::Vector3d(3, 0, 0), Eigen::Vector3d(4, 2, 2));
  EXPECT_NEAR(overlap_ball_radius(a, d), -0.5, 1e-9);
  EXPECT_FALSE(chebyshev_center(a.intersected(d)).has_interior());
  // Corner tetrahedron x, y, z >= 0, x + y + z <= 1: inradius 1 / (3 + sqrt 3).
  Polytope t;
  t.add_plane(Eigen::Vector3d(-1, 0, 0), 0);
  t.add_plane(Eigen::Vector3d(0, -1, 0), 0);
  t.add_plane(Eigen::Vector3d(0, 0, -1), 0);
  t.add_plane(Eigen::Vector3d(1, 1, 1), 1);
  const ChebyshevBall tb = chebyshev_center(t);
  const double r = 1 / (3 + std::sqrt(3.0));
  EXPECT_NEAR(tb.radius, r, 1e-9);
  EXPECT_TRUE(tb.center.isApprox(Eigen::Vector3d::Constant(r), 1e-9));
  // A rotated box (45° about z) of half-extents 1, 0.3, 0.7: radius 0.3.
  Polytope rb;
  const Eigen::Vector3d e1(std::sqrt(0.5), std::sqrt(0.5), 0), e2(-std::sqrt(0.5), std::sqrt(0.5), 0), e3(0, 0, 1);
  const Eigen::Vector3d cen(1, -2, 0.5), h(1, 0.3, 0.7);
  const Eigen::Vector3d e[3] = {e1, e2, e3};
  for (int k = 0; k < 3; ++k) {
    rb.add_plane(e[k], e[k].dot(cen) + h[k]);
    rb.add_plane(-e[k], -e[k].dot(cen) + h[k]);
  }
  EXPECT_NEAR(chebyshev_center(rb).radius, 0.3, 1e-9);
  // Unbounded: a half-space, or no rows at all.
  Polytope half;
  half.add_plane(Eigen::Vector3d(0, 0, 1), 0);
  EXPECT_FALSE(chebyshev_center(half).bounded);
  EXPECT_FALSE(chebyshev_center(Polytope{}).bounded);
}

}  // namespace
}  // namespace tn::corridor
