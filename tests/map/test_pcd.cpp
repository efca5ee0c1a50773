// PCD files: our writer (tn::map::save_pcd, no PCL) read back by PCL (tn::mapio::load_pcd), malformed
// files, NaN handling, load_obstacles dispatch.
#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "../common/temp_files.hpp"
#include "tn/map/mesh.hpp"
#include "tn/map/pcd.hpp"
#include "tn/mapio/pcd.hpp"

namespace tn::map {
namespace {

using mapio::load_obstacles;
using mapio::load_pcd;
using mapio::PcdLoadInfo;

using tn::test::read_bytes;
using tn::test::write_bytes;

std::string tmp_path(const std::string& name) { return tn::test::temp_dir("tn_pcd_test_") + "/" + name; }

PointCloud random_cloud(std::size_t n) {
  std::mt19937_64 rng(9);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i)
    c.emplace_back(static_cast<double>(rng() % 100000) / 1000.0 - 50, static_cast<double>(rng() % 1000) / 64.0,
                   static_cast<double>(rng() % 1000) / 256.0);
  return c;
}

// Our writer (no PCL) writes byte for byte what PCL's PCDWriter writes for the same points.
TEST(Pcd, OurWriterWritesWhatPclWrites) {
  const PointCloud cloud = random_cloud(500);
  pcl::PointCloud<pcl::PointXYZ> pc;
  for (const auto& q : cloud)
    pc.push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())));
  pc.width = static_cast<std::uint32_t>(cloud.size());
  pc.height = 1;
  pc.is_dense = true;
  pcl::PCDWriter writer;
  const std::string ours = tmp_path("ours.pcd"), theirs = tmp_path("pcl.pcd");
  ASSERT_TRUE(save_pcd(ours, cloud, /*binary=*/true).ok());
  ASSERT_EQ(writer.writeBinary(theirs, pc), 0);
  EXPECT_EQ(read_bytes(ours), read_bytes(theirs)) << "binary PCD differs from PCL's";
  ASSERT_TRUE(save_pcd(ours, cloud, /*binary=*/false).ok());
  ASSERT_EQ(writer.writeASCII(theirs, pc, 9), 0);
  EXPECT_EQ(read_bytes(ours), read_bytes(theirs)) << "ASCII PCD differs from PCL's";
}

TEST(Pcd, BinaryAndAsciiRoundTrip) {
  const PointCloud cloud = random_cloud(1000);
  for (bool binary : {true, false}) {
    const std::string path = tmp_path(binary ? "b.pcd" : "a.pcd");
    ASSERT_TRUE(save_pcd(path, cloud, binary).ok());
    const std::string head = read_bytes(path).substr(0, 400);
    EXPECT_NE(head.find(binary ? "DATA binary" : "DATA ascii"), std::string::npos);
    PcdLoadInfo info;
    auto back = load_pcd(path, &info);
    ASSERT_TRUE(back.ok()) << back.status().to_string();
    ASSERT_EQ(back->size(), cloud.size());
    EXPECT_EQ(info.points_in_file, cloud.size());
    EXPECT_EQ(info.dropped_nonfinite, 0u);
    for (std::size_t i = 0; i < cloud.size(); ++i) EXPECT_LT(((*back)[i] - cloud[i]).norm(), 1e-5);
  }
  // An empty cloud is a valid file.
  const std::string empty = tmp_path("empty_cloud.pcd");
  ASSERT_TRUE(save_pcd(empty, {}).ok());
  auto e = load_pcd(empty);
  ASSERT_TRUE(e.ok()) << e.status().to_string();
  EXPECT_TRUE(e->empty());
}

TEST(Pcd, HandWrittenAsciiWithExtraFieldsAndNaN) {
  const std::string path = tmp_path("hand.pcd");
  write_bytes(path,
              "# .PCD v0.7\nVERSION 0.7\nFIELDS intensity x y z\nSIZE 4 4 4 8\nTYPE F F F F\nCOUNT 1 1 1 1\n"
              "WIDTH 4\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n"
              "7 1 2 3\n8 nan nan nan\n9 4 5 6.5\n1 -1 -2 -3\n");
  PcdLoadInfo info;
  auto c = load_pcd(path, &info);
  ASSERT_TRUE(c.ok()) << c.status().to_string();
  ASSERT_EQ(c->size(), 3u);
  EXPECT_EQ(info.points_in_file, 4u);
  EXPECT_EQ(info.dropped_nonfinite, 1u);
  EXPECT_TRUE((*c)[1].isApprox(Eigen::Vector3d(4, 5, 6.5)));

  write_bytes(path,
              "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n"
              "DATA ascii\nnan 0 0\n");
  auto all_nan = load_pcd(path);
  ASSERT_FALSE(all_nan.ok());
  EXPECT_NE(all_nan.status().message().find("non-finite"), std::string::npos);

  write_bytes(path,
              "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n");
  auto no_z = load_pcd(path);
  ASSERT_FALSE(no_z.ok());
  EXPECT_NE(no_z.status().message().find("'z'"), std::string::npos) << no_z.status().message();
}

void expect_bad(const std::string& path, const std::string& bytes) {
  write_bytes(path, bytes);
  auto c = load_pcd(path);
  ASSERT_FALSE(c.ok()) << "accepted " << bytes.size() << " bytes";
  EXPECT_NE(c.status().message().find(path), std::string::npos) << c.status().message();
}

TEST(Pcd, MalformedFilesGiveClearErrors) {
  auto missing = load_pcd(tmp_path("missing.pcd"));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
  const std::string p = tmp_path("bad.pcd");
  expect_bad(p, "");
  expect_bad(p, "this is not a point cloud\n");
  expect_bad(p, std::string(500, '\x01'));
  // Truncated binary data.
  const std::string good = tmp_path("good.pcd");
  ASSERT_TRUE(save_pcd(good, random_cloud(100)).ok());
  const std::string bytes = read_bytes(good);
  expect_bad(p, bytes.substr(0, bytes.size() - 100));
  expect_bad(p, bytes.substr(0, bytes.find("DATA")));
  // Truncated ASCII data.
  const std::string ascii = tmp_path("good_ascii.pcd");
  ASSERT_TRUE(save_pcd(ascii, random_cloud(20), false).ok());
  const std::string abytes = read_bytes(ascii);
  expect_bad(p, abytes.substr(0, abytes.size() - abytes.size() / 3));
  // Random damage never crashes.
  std::mt19937_64 rng(1);
  for (int i = 0; i < 200; ++i) {
    write_bytes(p, tn::test::damaged((i % 2) ? bytes : abytes, rng, 2));
    auto c = load_pcd(p);
    if (c.ok()) {
      for (const auto& q : *c) EXPECT_TRUE(q.allFinite());
    }
  }
  PointCloud nan_cloud{Eigen::Vector3d(std::nan(""), 0, 0)};
  EXPECT_FALSE(save_pcd(p, nan_cloud).ok());
  EXPECT_FALSE(save_pcd("/nonexistent_dir_tn/x.pcd", random_cloud(3)).ok());
}

TEST(Pcd, LoadObstaclesDispatchesOnExtension) {
  const std::string pcd = tmp_path("obs.PCD");
  ASSERT_TRUE(save_pcd(pcd, random_cloud(10)).ok());
  auto a = load_obstacles(pcd);
  ASSERT_TRUE(a.ok()) << a.status().to_string();
  EXPECT_EQ(a->size(), 10u);
  const std::string stl = tmp_path("obs.stl");
  const TriangleMesh box = make_box(Aabb{Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()});
  ASSERT_TRUE(save_stl(stl, box).ok());
  auto b = load_obstacles(stl, 0.1);
  ASSERT_TRUE(b.ok()) << b.status().to_string();
  EXPECT_EQ(b->size(), count_surface_samples(box, 0.1));
  EXPECT_FALSE(load_obstacles(stl, 0.0).ok());
  auto c = load_obstacles(tmp_path("obs.xyz"));
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find(".xyz"), std::string::npos);
}

}  // namespace
}  // namespace tn::map
