// The comparison methods of Table I (tn/planner/baselines.hpp): Han et al.'s planner as their code
// runs it. Every plan that succeeds passed the planner's verifier; here it is also checked against
// the world's exact triangles (tn::sim's ellipsoid-mesh test).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "../common/mesh_contacts.hpp"
#include "../common/repo_configs.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/map/mesh.hpp"
#include "tn/map/world.hpp"
#include "tn/planner/planner.hpp"
#include "tn/sim/raycast.hpp"
#include "tn/trajectory/flatness.hpp"

namespace {

using Eigen::Vector3d;
using tn::planner::Method;
using tn::planner::PlannerOptions;
using tn::planner::PlanResult;

struct Fixture {
  tn::VehicleConfig vehicle = tn::test::repo_vehicle();
  PlannerOptions options = tn::test::repo_planner_options();
  explicit Fixture(Method m) { options.method = m; }
  PlanResult plan(const tn::map::World& w) {
    auto maps = tn::map::build_dual_map(tn::map::sample_surface(w.mesh, 0.05), w.bounds, vehicle, options.map);
    EXPECT_TRUE(maps.ok()) << maps.status().message();
    tn::planner::Planner planner(vehicle, options);
    tn::traj::State s, g;
    s.p = w.start;
    g.p = w.goal;
    return planner.plan(*maps, s, g);
  }
};

using tn::test::mesh_contacts;

TEST(Baselines, HanSettingsComeFromTheBaselinesFileAndEqualTheDocumentedDefaults) {
  const Fixture f(Method::kHan);
  const tn::planner::HanOptions def;
  const tn::planner::HanOptions& h = f.options.baselines.han;
  EXPECT_EQ(h.box_half_extents_m, Vector3d(4.0, 4.0, 2.5));
  EXPECT_EQ(h.box_half_extents_m, def.box_half_extents_m);
  EXPECT_EQ(h.max_seed_length_m, def.max_seed_length_m);
  EXPECT_EQ(h.next_seed_fraction, def.next_seed_fraction);
  EXPECT_EQ(h.optim.samples_per_piece, 48);
  EXPECT_EQ(h.optim.relative_cost_tolerance, 1e-6);
  EXPECT_EQ(h.optim.default_pieces_per_corridor, 1);
  EXPECT_EQ(h.optim.max_penalty_escalations, 0);
  // The weights are the file's (MR-search's refinement weights), not the optimiser's defaults.
  EXPECT_EQ(h.optim.weight_time, 262144.0);
}

TEST(Baselines, AMissingOrWrongBaselinesFileIsAnErrorNamingIt) {
  const std::string dir = ::testing::TempDir();
  std::ofstream(dir + "p_missing.yaml") << "baselines: /nonexistent/baselines.yaml\n";
  auto a = tn::planner::load_planner_options(dir + "p_missing.yaml");
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("/nonexistent/baselines.yaml"), std::string::npos) << a.status().message();
  std::ofstream(dir + "b_typo.yaml") << "han:\n  max_seed_lenght: 4.0\n";
  std::ofstream(dir + "p_typo.yaml") << "baselines: b_typo.yaml\n";
  auto b = tn::planner::load_planner_options(dir + "p_typo.yaml");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("max_seed_lenght"), std::string::npos) << b.status().message();
}

// The Han-style baseline before issue 15 failed every Office plan (0/5: a path pruned to few
// segments on the 1-cell HRM, small corridor boxes, a feasibility gate). Han as his code runs it
// solves it.
TEST(Baselines, HanSolvesTheOfficeQuery) {
  Fixture f(Method::kHan);
  auto world = tn::map::make_office(std::string(TN_SOURCE_DIR) + "/data/worlds/office/office.stl");
  ASSERT_TRUE(world.ok()) << world.status().message();
  const PlanResult r = f.plan(*world);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_GT(r.traj.length(), 20.5);
  EXPECT_EQ(r.se3_pieces, static_cast<int>(r.traj.size())) << "Han plans SE(3) over the whole route";
  EXPECT_EQ(mesh_contacts(r.traj, world->mesh, f.vehicle), 0);
}

TEST(Baselines, HanPassesTwoTiltedGaps) {
  Fixture f(Method::kHan);
  tn::map::MazeOptions mo;
  mo.walls = 2;
  auto world = tn::map::make_maze(3, mo);
  ASSERT_TRUE(world.ok()) << world.status().message();
  const PlanResult r = f.plan(*world);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_EQ(mesh_contacts(r.traj, world->mesh, f.vehicle), 0);
}

// Liu et al.'s lattice planner solves the Office query (their own demo query) in 2D, and what it
// returns passed the verifier: jerk-continuous (the raw constant-jerk chain would not be).
TEST(Baselines, LiuSolvesTheOfficeQueryIn2d) {
  Fixture f(Method::kLiu);
  auto world = tn::map::make_office(std::string(TN_SOURCE_DIR) + "/data/worlds/office/office.stl");
  ASSERT_TRUE(world.ok()) << world.status().message();
  const PlanResult r = f.plan(*world);
  ASSERT_TRUE(r.ok) << r.reason;
  ASSERT_FALSE(r.segments.empty());
  EXPECT_NE(r.segments.back().note.find("2D lattice"), std::string::npos) << r.segments.back().note;
  EXPECT_GT(r.traj.length(), 20.5);
  for (double t = 0; t < r.traj.duration(); t += 0.01) EXPECT_NEAR(r.traj.position(t).z(), 1.3, 0.05) << t;
  EXPECT_EQ(mesh_contacts(r.traj, world->mesh, f.vehicle), 0);
}

TEST(Baselines, LiuWithoutJerkSmoothingIsRejectedByTheVerifier) {
  // The raw chain of constant-jerk primitives jumps in jerk at every joint: the same verifier as
  // MR-search's refuses it (the reason smooth_jerk exists).
  Fixture f(Method::kLiu);
  f.options.baselines.liu.smooth_jerk = false;
  tn::map::MazeOptions mo;
  mo.walls = 1;
  auto world = tn::map::make_maze(101, mo);
  ASSERT_TRUE(world.ok()) << world.status().message();
  const PlanResult r = f.plan(*world);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("jerk jumps"), std::string::npos) << r.reason;
  EXPECT_FALSE(r.rejected.empty());
}

}  // namespace
