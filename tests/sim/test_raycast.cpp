// MeshBvh: ray casts equal the brute-force reference on the Office mesh and on random meshes;
// the ellipsoid contact test equals the brute-force exact test, agrees with dense sampling, and is
// exact at the boundary (touching / clear by 1 mm).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tn/map/mesh.hpp"
#include "tn/sim/pose.hpp"
#include "tn/sim/raycast.hpp"

namespace tn::sim {
namespace {

const map::TriangleMesh& office() {
  static const map::TriangleMesh m = [] {
    auto r = map::load_stl(std::string(TN_SOURCE_DIR) + "/data/worlds/office/office.stl");
    EXPECT_TRUE(r.ok()) << r.status().to_string();
    return r.ok() ? *r : map::TriangleMesh{};
  }();
  return m;
}

map::TriangleMesh random_mesh(std::mt19937_64& rng, int n, double extent, double tri_size) {
  std::uniform_real_distribution<double> u(-extent, extent), s(-tri_size, tri_size);
  map::TriangleMesh m;
  for (int t = 0; t < n; ++t) {
    const Eigen::Vector3d c(u(rng), u(rng), u(rng));
    const int base = static_cast<int>(m.vertices.size());
    for (int k = 0; k < 3; ++k) m.vertices.push_back(c + Eigen::Vector3d(s(rng), s(rng), s(rng)));
    m.triangles.emplace_back(base, base + 1, base + 2);
  }
  return m;
}

Eigen::Vector3d random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Eigen::Vector3d d(n(rng), n(rng), n(rng));
  return d.normalized();
}

Eigen::Matrix3d random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
}

void expect_same_hit(const std::optional<RayHit>& a, const std::optional<RayHit>& b, const std::string& what) {
  ASSERT_EQ(a.has_value(), b.has_value()) << what;
  if (!a) return;
  EXPECT_EQ(a->distance, b->distance) << what;
  EXPECT_EQ(a->triangle, b->triangle) << what;
  EXPECT_LT((a->point - b->point).norm(), 1e-12) << what;
}

TEST(MeshBvh, RaycastEqualsBruteForceOnOffice) {
  const auto& mesh = office();
  ASSERT_FALSE(mesh.empty());
  auto bvh = MeshBvh::build(mesh);
  ASSERT_TRUE(bvh.ok()) << bvh.status().to_string();
  EXPECT_EQ(bvh->num_triangles(), mesh.num_triangles());
  const map::Aabb box = mesh.bounds();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ux(box.min.x(), box.max.x()), uy(box.min.y(), box.max.y()),
      uz(0.2, box.max.z());
  int hits = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d o(ux(rng), uy(rng), uz(rng));
    const Eigen::Vector3d d = random_unit(rng);
    const double range = i % 3 == 0 ? 5.0 : 100.0;
    const auto a = bvh->raycast(o, d, range);
    const auto b = raycast_brute_force(mesh, o, d, range);
    expect_same_hit(a, b, "ray " + std::to_string(i));
    EXPECT_EQ(bvh->occluded(o, d, range), b.has_value());
    hits += a.has_value();
  }
  EXPECT_GT(hits, 1000);  // the test exercises hits, not just misses
}

TEST(MeshBvh, RaycastEqualsBruteForceOnRandomMeshes) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 8; ++trial) {
    const auto mesh = random_mesh(rng, 50 + 400 * trial, 5.0, 0.2 + 0.3 * trial);
    BvhOptions o;
    o.max_leaf_triangles = 1 + trial % 5;
    auto bvh = MeshBvh::build(mesh, o);
    ASSERT_TRUE(bvh.ok());
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d o3 = 7.0 * random_unit(rng) * std::uniform_real_distribution<double>(0, 1)(rng);
      const Eigen::Vector3d d = random_unit(rng);
      expect_same_hit(bvh->raycast(o3, d, 20.0), raycast_brute_force(mesh, o3, d, 20.0),
                      "trial " + std::to_string(trial) + " ray " + std::to_string(i));
    }
  }
}

TEST(MeshBvh, AxisAlignedRaysAndRangeLimits) {
  const auto mesh = map::make_room(map::Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(4, 3, 2.5)}, 0.5);
  auto bvh = MeshBvh::build(mesh);
  ASSERT_TRUE(bvh.ok());
  const Eigen::Vector3d o(1, 1, 1);
  const auto h = bvh->raycast(o, Eigen::Vector3d::UnitX());
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->distance, 3.0, 1e-12);
  EXPECT_NEAR(std::abs(h->normal.x()), 1.0, 1e-12);
  EXPECT_FALSE(bvh->raycast(o, Eigen::Vector3d::UnitX(), 2.999));
  EXPECT_TRUE(bvh->raycast(o, Eigen::Vector3d::UnitX(), 3.0));
  const auto down = bvh->raycast(o, -Eigen::Vector3d::UnitZ() * 7.0);  // non-unit direction
  ASSERT_TRUE(down);
  EXPECT_NEAR(down->distance, 1.0, 1e-12);
  EXPECT_FALSE(bvh->raycast(o, Eigen::Vector3d::Zero()));
  EXPECT_FALSE(bvh->raycast(o, Eigen::Vector3d(NAN, 0, 1)));
  // Outside the room looking away: nothing.
  EXPECT_FALSE(bvh->raycast(Eigen::Vector3d(10, 1, 1), Eigen::Vector3d::UnitX()));
}

TEST(MeshBvh, EmptyMeshAndInvalidMesh) {
  map::TriangleMesh empty;
  auto bvh = MeshBvh::build(empty);
  ASSERT_TRUE(bvh.ok());
  EXPECT_FALSE(bvh->raycast(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()));
  EXPECT_FALSE(
      bvh->ellipsoid_contact(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(), Eigen::Vector3d::Ones()).contact);
  map::TriangleMesh bad;
  bad.vertices = {Eigen::Vector3d::Zero()};
  bad.triangles = {Eigen::Vector3i(0, 1, 2)};
  EXPECT_FALSE(MeshBvh::build(bad).ok());
  BvhOptions o;
  o.max_leaf_triangles = 0;
  EXPECT_FALSE(MeshBvh::build(empty, o).ok());
}

TEST(ClosestPointOnTriangle, MatchesDenseSearch) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    const Eigen::Vector3d q = 2.0 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    const Eigen::Vector3d p = closest_point_on_triangle(q, a, b, c);
    double best = INFINITY;
    const int n = 200;
    for (int s = 0; s <= n; ++s)
      for (int t = 0; s + t <= n; ++t) {
        const Eigen::Vector3d x = a + (b - a) * (double(s) / n) + (c - a) * (double(t) / n);
        best = std::min(best, (x - q).norm());
      }
    EXPECT_LE((p - q).norm(), best + 1e-12);
    EXPECT_GT((p - q).norm(), best - 0.02);  // grid spacing bound
  }
}

TEST(EllipsoidContact, EqualsBruteForceAndDenseSampling) {
  std::mt19937_64 rng(5);
  const auto mesh = random_mesh(rng, 1500, 3.0, 0.4);
  auto bvh = MeshBvh::build(mesh);
  ASSERT_TRUE(bvh.ok());
  std::uniform_real_distribution<double> u(-3, 3);
  const Eigen::Vector3d axes(0.25, 0.25, 0.08);
  int contacts = 0;
  for (int i = 0; i < 700; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const Eigen::Matrix3d R = random_rotation(rng);
    const auto a = bvh->ellipsoid_contact(p, R, axes, 10.0);  // margin covers everything: full minimum
    const auto b = ellipsoid_contact_brute_force(mesh, p, R, axes);
    ASSERT_EQ(a.contact, b.contact) << i;
    EXPECT_EQ(a.scale, b.scale) << i;
    EXPECT_EQ(a.triangle, b.triangle) << i;
    EXPECT_EQ(bvh->ellipsoid_intersects(p, R, axes), b.contact) << i;
    const auto tight = bvh->ellipsoid_contact(p, R, axes);
    EXPECT_EQ(tight.contact, b.contact) << i;
    contacts += b.contact;
    // Dense sampling of the nearby triangles: a sample inside E implies contact; contact with
    // scale well below 1 implies some sample inside.
    const Eigen::Matrix3d M = axes.cwiseInverse().asDiagonal() * R.transpose();
    bool sample_inside = false;
    for (std::size_t t = 0; t < mesh.num_triangles() && !sample_inside; ++t) {
      const Eigen::Vector3d &A = mesh.corner(t, 0), &B = mesh.corner(t, 1), &C = mesh.corner(t, 2);
      if ((A - p).norm() > 1.2 && (B - p).norm() > 1.2 && (C - p).norm() > 1.2) continue;
      const int n = 50;
      for (int s = 0; s <= n && !sample_inside; ++s)
        for (int t2 = 0; s + t2 <= n; ++t2) {
          const Eigen::Vector3d x = A + (B - A) * (double(s) / n) + (C - A) * (double(t2) / n);
          if ((M * (x - p)).norm() <= 1.0) {
            sample_inside = true;
            break;
          }
        }
    }
    if (sample_inside) {
      EXPECT_TRUE(b.contact) << i;
    }
    if (b.contact && b.scale < 0.8) {
      EXPECT_TRUE(sample_inside) << i << " scale " << b.scale;
    }
    if (!b.contact) {
      EXPECT_GT(a.radial_gap_m, 0.0);
      EXPECT_GE(a.radial_gap_m, (a.scale - 1) * axes.minCoeff() - 1e-12);
      EXPECT_LE(a.radial_gap_m, (a.scale - 1) * axes.maxCoeff() + 1e-12);
    }
  }
  EXPECT_GT(contacts, 20);
  EXPECT_LT(contacts, 680);
}

TEST(EllipsoidContact, IsExactAtTheBoundary) {
  // A large plane with unit normal n at signed distance d from the ellipsoid's centre touches the
  // ellipsoid iff d ≤ h(n) = ‖diag(a)·Rᵀ n‖ (its support function).
  std::mt19937_64 rng(9);
  const Eigen::Vector3d axes(0.25, 0.25, 0.08);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Matrix3d R = random_rotation(rng);
    const Eigen::Vector3d n = random_unit(rng);
    const Eigen::Vector3d p = Eigen::Vector3d(1, 2, 3);
    const double support = axes.cwiseProduct(R.transpose() * n).norm();
    for (double offset : {-1e-3, +1e-3}) {
      const double d = support + offset;
      // A big triangle in the plane {x : n·(x − p) = d}.
      Eigen::Vector3d t1 = n.unitOrthogonal(), t2 = n.cross(t1);
      const Eigen::Vector3d c = p + d * n;
      map::TriangleMesh m;
      m.vertices = {c + 5 * t1, c - 2.5 * t1 + 4.33 * t2, c - 2.5 * t1 - 4.33 * t2};
      m.triangles = {Eigen::Vector3i(0, 1, 2)};
      auto bvh = MeshBvh::build(m);
      ASSERT_TRUE(bvh.ok());
      const auto r = bvh->ellipsoid_contact(p, R, axes);
      EXPECT_EQ(r.contact, offset < 0) << "i " << i << " offset " << offset;
      EXPECT_NEAR(r.scale, d / support, 1e-9);
      // Radial gap: along the ray to the tangent point x_t − p = R·A²·Rᵀ·n / h(n).
      const double radius_t = (R * axes.cwiseAbs2().asDiagonal() * R.transpose() * n).norm() / support;
      EXPECT_NEAR(r.radial_gap_m, offset * radius_t / support, 1e-9);
    }
  }
}

TEST(EllipsoidContact, SphereGapIsTheEuclideanDistance) {
  auto bvh = MeshBvh::build(map::make_box(map::Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1)}));
  ASSERT_TRUE(bvh.ok());
  const Eigen::Vector3d axes = Eigen::Vector3d::Constant(0.3);
  // Near an edge: closest point (1, 1, 0.5); centre at distance 0.4 along the diagonal.
  const Eigen::Vector3d p = Eigen::Vector3d(1, 1, 0.5) + 0.4 * Eigen::Vector3d(1, 1, 0).normalized();
  const auto r = bvh->ellipsoid_contact(p, Eigen::Matrix3d::Identity(), axes, 1.0);
  EXPECT_FALSE(r.contact);
  EXPECT_NEAR(r.radial_gap_m, 0.1, 1e-12);
  EXPECT_LT((r.closest_point - Eigen::Vector3d(1, 1, 0.5)).norm(), 1e-12);
  const auto r2 = bvh->ellipsoid_contact(p, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Constant(0.45));
  EXPECT_TRUE(r2.contact);
  EXPECT_NEAR(r2.radial_gap_m, -0.05, 1e-12);
}

TEST(EllipsoidContact, OfficeEqualsBruteForce) {
  const auto& mesh = office();
  auto bvh = MeshBvh::build(mesh);
  ASSERT_TRUE(bvh.ok());
  const map::Aabb box = mesh.bounds();
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> ux(box.min.x(), box.max.x()), uy(box.min.y(), box.max.y()),
      uz(0.0, box.max.z());
  const Eigen::Vector3d axes(0.25, 0.25, 0.08);
  int contacts = 0;
  for (int i = 0; i < 400; ++i) {
    const Eigen::Vector3d p(ux(rng), uy(rng), uz(rng));
    const Eigen::Matrix3d R = random_rotation(rng);
    const auto b = ellipsoid_contact_brute_force(mesh, p, R, axes);
    const auto a = bvh->ellipsoid_contact(p, R, axes);
    ASSERT_EQ(a.contact, b.contact) << i;
    if (b.contact) {
      EXPECT_EQ(a.scale, b.scale);
      EXPECT_EQ(a.triangle, b.triangle);
    }
    contacts += b.contact;
  }
  EXPECT_GT(contacts, 5);
}

}  // namespace
}  // namespace tn::sim
