// `tn plan` as a user runs it: exit codes and one readable line on stderr for every bad input.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "../common/run_tn.hpp"
#include "tn/map/mesh.hpp"
#include "tn/map/pcd.hpp"

namespace {

using tn::test::CliRun;
using tn::test::run_tn;
using tn::test::slurp;

class PlanCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = ::testing::TempDir();
    // A room with a free middle: a box obstacle in a closed 8 x 3 x 3 m room.
    tn::map::TriangleMesh m = tn::map::make_room(tn::map::Aabb{Eigen::Vector3d(0, -1.5, 0), Eigen::Vector3d(8, 1.5, 3)}, 1.0);
    m.append(tn::map::make_box(tn::map::Aabb{Eigen::Vector3d(3.8, -0.5, 0), Eigen::Vector3d(4.2, 0.5, 3)}, 0.5));
    ASSERT_TRUE(tn::map::save_stl(dir_ + "room.stl", m).ok());
    ASSERT_TRUE(tn::map::save_pcd(dir_ + "room.pcd", tn::map::sample_surface(m, 0.05)).ok());
    std::ofstream(dir_ + "garbage.pcd") << "this is not a point cloud\n";
    std::ofstream(dir_ + "bad_planner.yaml") << "search:\n  mode: fastest\n";
  }
  static std::string dir_;

  void expect_bad_input(const std::string& args, const std::string& needle) {
    const CliRun r = run_tn(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << "stderr: " << r.err;
    // Exactly one line.
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
};
std::string PlanCli::dir_;

TEST_F(PlanCli, PlansAndWritesJson) {
  const CliRun r = run_tn("plan --map " + dir_ + "room.pcd --start 1,0,1.5 --goal 7,0,1.5 --out " + dir_ + "t.json");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const std::string json = slurp(dir_ + "t.json");
  EXPECT_NE(json.find("\"format\": \"threadneedle.trajectory/1\""), std::string::npos);
  EXPECT_NE(json.find("\"status\": \"ok\""), std::string::npos);
}

TEST_F(PlanCli, BadInputsExitTwoWithOneLine) {
  const std::string ok_args = " --start 1,0,1.5 --goal 7,0,1.5 --out " + dir_ + "x.json";
  expect_bad_input("plan --start 1,0,1.5 --goal 7,0,1.5 --out " + dir_ + "x.json", "--map");
  expect_bad_input("plan --map /nonexistent/w.pcd" + ok_args, "/nonexistent/w.pcd");
  expect_bad_input("plan --map " + dir_ + "garbage.pcd" + ok_args, "garbage.pcd");
  expect_bad_input("plan --map " + dir_ + "room.pcd --start 1,0 --goal 7,0,1.5 --out " + dir_ + "x.json", "--start");
  expect_bad_input("plan --map " + dir_ + "room.pcd --start a,b,c --goal 7,0,1.5 --out " + dir_ + "x.json", "--start");
  expect_bad_input("plan --map " + dir_ + "room.pcd --start 1,0,1.5 --goal 4,0,1.5 --out " + dir_ + "x.json",
                   "--goal = (4, 0, 1.5) is inside an obstacle: the level body touches point (");
  expect_bad_input("plan --map " + dir_ + "room.pcd --start 1,0,1.5 --goal 40,0,1.5 --out " + dir_ + "x.json",
                   "--goal = (40, 0, 1.5) is outside the map bounds (");
  expect_bad_input("plan --map " + dir_ + "room.pcd" + ok_args + " --config " + dir_ + "bad_planner.yaml",
                   "search.mode = fastest");
  expect_bad_input("plan --map " + dir_ + "room.pcd" + ok_args + " --config /nonexistent/p.yaml", "/nonexistent/p.yaml");
  expect_bad_input("plan --map " + dir_ + "room.pcd" + ok_args + " --method fastest", "--method");
  expect_bad_input("plan --map " + dir_ + "room.pcd" + ok_args + " --bogus 3", "--bogus");
}

}  // namespace
