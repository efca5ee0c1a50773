// TriangleMesh builders, STL reading/writing (incl. malformed files), surface sampling guarantee.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <tuple>

#include "../common/temp_files.hpp"
#include "tn/map/mesh.hpp"

namespace tn::map {
namespace {

using tn::test::read_bytes;
using tn::test::write_bytes;

std::string tmp_path(const std::string& name) { return tn::test::temp_dir("tn_map_test_") + "/" + name; }

TEST(Mesh, BoxAndQuadBuilders) {
  const Aabb b{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 1, 3)};
  const TriangleMesh box = make_box(b);
  EXPECT_EQ(box.num_triangles(), 12u);
  EXPECT_NEAR(box.area(), 2 * (2 * 1 + 2 * 3 + 1 * 3), 1e-12);
  EXPECT_TRUE(box.validate().ok());
  EXPECT_TRUE(box.bounds().min.isApprox(b.min) && box.bounds().max.isApprox(b.max));
  // Outward normals: every face normal points away from the centre.
  for (std::size_t t = 0; t < box.num_triangles(); ++t) {
    const Eigen::Vector3d n = (box.corner(t, 1) - box.corner(t, 0)).cross(box.corner(t, 2) - box.corner(t, 0));
    const Eigen::Vector3d c = (box.corner(t, 0) + box.corner(t, 1) + box.corner(t, 2)) / 3;
    EXPECT_GT(n.dot(c - b.center()), 0);
  }
  const TriangleMesh fine = make_box(b, 0.5);
  EXPECT_EQ(fine.num_triangles(), 2u * (2 * 4 * 2 + 2 * 4 * 6 + 2 * 2 * 6));
  EXPECT_NEAR(fine.area(), box.area(), 1e-9);
  const TriangleMesh room = make_room(b, 0, true, false);
  EXPECT_EQ(room.num_triangles(), 10u);

  TriangleMesh a =
      make_quad(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 1, 0), Eigen::Vector3d(0, 1, 0));
  const std::size_t nv = a.vertices.size();
  a.append(a);
  EXPECT_EQ(a.num_triangles(), 4u);
  EXPECT_EQ(a.triangles[2], Eigen::Vector3i(a.triangles[0].array() + static_cast<int>(nv)));
  EXPECT_TRUE(a.validate().ok());
  a.triangles.emplace_back(0, 1, 99);
  EXPECT_FALSE(a.validate().ok());
}

TEST(Stl, BinaryRoundTrip) {
  TriangleMesh m = make_box(Aabb{Eigen::Vector3d(-1.5, 0.25, 0), Eigen::Vector3d(2.75, 1.5, 3.125)}, 1.0);
  const std::string path = tmp_path("box.stl");
  ASSERT_TRUE(save_stl(path, m).ok());
  EXPECT_EQ(std::filesystem::file_size(path), 84 + 50 * m.num_triangles());
  auto back = load_stl(path);
  ASSERT_TRUE(back.ok()) << back.status().to_string();
  ASSERT_EQ(back->num_triangles(), m.num_triangles());
  // Welding merges the faces' coincident corners, nothing else.
  std::set<std::tuple<double, double, double>> distinct;
  for (const auto& v : m.vertices) distinct.emplace(v.x(), v.y(), v.z());
  EXPECT_EQ(back->vertices.size(), distinct.size());
  for (std::size_t t = 0; t < m.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(back->corner(t, k).isApprox(m.corner(t, k), 1e-7));
  // Writing again gives the same bytes.
  const std::string path2 = tmp_path("box2.stl");
  ASSERT_TRUE(save_stl(path2, *back).ok());
  EXPECT_EQ(read_bytes(path), read_bytes(path2));
}

TEST(Stl, AsciiParses) {
  const std::string path = tmp_path("ascii.stl");
  write_bytes(path,
              "solid test part\n"
              "  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n      vertex 1 0 0\n"
              "      vertex 0 1 0\n    endloop\n  endfacet\n"
              "  FACET NORMAL nan nan nan\n    OUTER LOOP\n      VERTEX 1 0 0\n      VERTEX +1.0e0 1 0\n"
              "      VERTEX 0 1 -0.0\n    ENDLOOP\n  ENDFACET\n"
              "endsolid test part\n"
              "solid second\nfacet normal 0 0 0 outer loop vertex 5 5 5 vertex 6 5 5 vertex 5 6 5 endloop endfacet\n"
              "endsolid\n");
  auto m = load_stl(path);
  ASSERT_TRUE(m.ok()) << m.status().to_string();
  EXPECT_EQ(m->num_triangles(), 3u);
  EXPECT_EQ(m->vertices.size(), 7u);  // (0,0,0) (1,0,0) (0,1,0) (1,1,0) + 3; -0.0 welded with 0.0
  EXPECT_NEAR(m->area(), 1.5, 1e-12);
  // The vendored Office mesh is ASCII with 6,869 triangles.
  auto office = load_stl(std::string(TN_SOURCE_DIR) + "/data/worlds/office/office.stl");
  ASSERT_TRUE(office.ok()) << office.status().to_string();
  EXPECT_EQ(office->num_triangles(), 6869u);
  EXPECT_NEAR(office->bounds().max.z(), 2.8448, 1e-3);
}

void expect_error(const std::string& path, const std::string& bytes, const std::string& needle) {
  write_bytes(path, bytes);
  auto m = load_stl(path);
  ASSERT_FALSE(m.ok()) << "accepted: " << needle;
  EXPECT_NE(m.status().message().find(path), std::string::npos) << m.status().message();
  EXPECT_NE(m.status().message().find(needle), std::string::npos) << m.status().message();
}

TEST(Stl, MalformedFilesGiveClearErrors) {
  auto missing = load_stl(tmp_path("does_not_exist.stl"));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
  EXPECT_NE(missing.status().message().find("does_not_exist.stl"), std::string::npos);

  const std::string p = tmp_path("bad.stl");
  expect_error(p, "", "empty");
  expect_error(p, "garbage", "not an STL");
  expect_error(p, std::string(200, '\x07'), "malformed binary STL");
  expect_error(p, "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0", "end of file");
  expect_error(p, "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n",
               "has 2 vertices");
  expect_error(p, "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nvertex 2 2 2\n",
               "more than 3");
  expect_error(p, "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 nan\nvertex 1 0 0\nvertex 1 1 0\n",
               "not finite");
  expect_error(p, "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 abc\n", ":4:");
  expect_error(p, "solid x\nendsolid x\n", "no triangles");
  expect_error(p,
               "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nendloop\nendfacet\n",
               "truncated");

  // Binary: truncated, wrong count, NaN vertex.
  const TriangleMesh box = make_box(Aabb{Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()});
  const std::string good = tmp_path("good.stl");
  ASSERT_TRUE(save_stl(good, box).ok());
  std::string bytes = read_bytes(good);
  expect_error(p, bytes.substr(0, bytes.size() - 7), "truncated");
  std::string wrong = bytes;
  wrong[80] = 13;  // header says 13 triangles, data holds 12
  expect_error(p, wrong, "declares 13 triangles");
  std::string nan_bytes = bytes;
  const float nan = std::nanf("");
  std::memcpy(&nan_bytes[84 + 50 * 3 + 12 + 4], &nan, 4);
  expect_error(p, nan_bytes, "not finite");
  std::string huge = bytes;
  huge[83] = '\x7f';  // ~2 billion triangles declared
  expect_error(p, huge, "malformed binary STL");
  // A directory is not a file.
  auto dir = load_stl(std::filesystem::temp_directory_path().string());
  EXPECT_FALSE(dir.ok());

  TriangleMesh bad = box;
  bad.vertices[0].x() = std::nan("");
  EXPECT_FALSE(save_stl(p, bad).ok());
  EXPECT_FALSE(save_stl("/nonexistent_dir_tn/x.stl", box).ok());
}

// Random garbage and random truncations never crash the reader.
TEST(Stl, FuzzedInputsNeverCrash) {
  std::mt19937_64 rng(3);
  const std::string p = tmp_path("fuzz.stl");
  const TriangleMesh box = make_box(Aabb{Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()});
  ASSERT_TRUE(save_stl(p, box).ok());
  const std::string binary = read_bytes(p);
  const std::string ascii =
      "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid "
      "a\n";
  for (int i = 0; i < 300; ++i) {
    write_bytes(p, tn::test::damaged((i % 2) ? binary : ascii, rng, 3));
    auto m = load_stl(p);
    if (m.ok()) {
      EXPECT_TRUE(m->validate().ok());
    }
  }
}

// Distance from p to the nearest of `samples`.
double nearest(const PointCloud& samples, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& s : samples) best = std::min(best, (s - p).squaredNorm());
  return std::sqrt(best);
}

TEST(Sampling, CoveringRadiusGuarantee) {
  std::mt19937_64 rng(2024);
  auto u = [&] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  const double spacing = 0.05;
  const double radius = surface_sampling_covering_radius(spacing);
  EXPECT_DOUBLE_EQ(radius, 0.0375);
  double worst = 0;
  for (int trial = 0; trial < 300; ++trial) {
    TriangleMesh m;
    const double scale = trial % 3 == 0 ? 2.0 : 0.6;
    Eigen::Vector3d a(u(), u(), u()), b(u(), u(), u()), c(u(), u(), u());
    a *= scale, b *= scale, c *= scale;
    if (trial % 4 == 1) c = a + (b - a) * u() + Eigen::Vector3d(u(), u(), u()) * 0.01;           // long thin
    if (trial % 4 == 2) c = a + (b - a) * (1.0 + u()) + Eigen::Vector3d(u(), u(), u()) * 0.003;  // thin, obtuse
    if (trial % 50 == 3) c = b;                                                                  // degenerate
    m.vertices = {a, b, c};
    m.triangles = {Eigen::Vector3i(0, 1, 2)};
    const PointCloud s = sample_surface(m, spacing);
    ASSERT_EQ(s.size(), count_surface_samples(m, spacing));
    ASSERT_FALSE(s.empty());
    // Vertices, edge points and random interior points are all covered.
    std::vector<Eigen::Vector3d> probes{a, b, c};
    for (int k = 0; k < 60; ++k) {
      const double t = u();
      probes.push_back(a + t * (b - a));
      probes.push_back(b + t * (c - b));
      probes.push_back(c + t * (a - c));
      double x = u(), y = u();
      if (x + y > 1) x = 1 - x, y = 1 - y;
      probes.push_back(a + x * (b - a) + y * (c - a));
    }
    for (const auto& p : probes) {
      const double d = nearest(s, p);
      worst = std::max(worst, d / spacing);
      ASSERT_LE(d, radius) << "trial " << trial << " triangle " << a.transpose() << " | " << b.transpose() << " | "
                           << c.transpose();
    }
  }
  // Large and extreme triangles (each sampling scheme gets used), densely probed.
  const std::vector<std::array<Eigen::Vector3d, 3>> special = {
      {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 0, 0), Eigen::Vector3d(1, std::sqrt(3.0), 0)},  // equilateral
      {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 0, 0), Eigen::Vector3d(0, 2, 1)},               // right
      {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(10, 0, 0), Eigen::Vector3d(3, 0.02, 0)},           // sliver
      {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(3, 0, 0), Eigen::Vector3d(1.2, 0.3, 0.1)},         // obtuse
      {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(30, 0, 0), Eigen::Vector3d(15, 0.6, 0)},           // long, flat
  };
  for (const auto& tri : special) {
    TriangleMesh m;
    m.vertices = {tri[0], tri[1], tri[2]};
    m.triangles = {Eigen::Vector3i(0, 1, 2)};
    const PointIndex idx(sample_surface(m, spacing), 0.05);
    for (int k = 0; k < 20000; ++k) {
      double x = u(), y = u();
      if (x + y > 1) x = 1 - x, y = 1 - y;
      const Eigen::Vector3d p = tri[0] + x * (tri[1] - tri[0]) + y * (tri[2] - tri[0]);
      std::uint32_t i;
      double d;
      ASSERT_TRUE(idx.nearest(p, 1.0, i, d));
      worst = std::max(worst, d / spacing);
      ASSERT_LE(d, radius) << "special triangle " << tri[2].transpose() << " at " << p.transpose();
    }
  }
  // Density check: a 1 m^2 well-shaped square gets a reasonable number of samples.
  const TriangleMesh sq =
      make_quad(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 1, 0), Eigen::Vector3d(0, 1, 0));
  EXPECT_LT(count_surface_samples(sq, spacing), 450u);
  std::printf("worst covering distance seen: %.3f x spacing (bound 0.75)\n", worst);
  EXPECT_GT(worst, 0.5);  // the probes do reach into the gaps between samples
  EXPECT_TRUE(sample_surface(sq, 0.0).empty());
  EXPECT_TRUE(sample_surface(sq, std::nan("")).empty());
}

}  // namespace
}  // namespace tn::map
