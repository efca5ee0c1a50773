// End-to-end tests of the MR-search planner on generated worlds (tuning seeds 0–99) and the Office
// mesh. Every successful plan is also checked against the world's exact triangles (tn::sim's
// exact ellipsoid-mesh test, independent of the planner's own verifier and its point cloud).
// The acceptance build (TN_ACCEPTANCE, `ctest -L acceptance`) runs the 10-wall mazes of the
// held-out seeds 100-109 instead.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "../common/mesh_contacts.hpp"
#include "../common/repo_configs.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/map/mesh.hpp"
#include "tn/map/pcd.hpp"
#include "tn/map/world.hpp"
#include "tn/planner/planner.hpp"
#include "tn/sim/raycast.hpp"
#include "tn/trajectory/flatness.hpp"
#include "tn/trajectory/json.hpp"

namespace {

using Eigen::Vector3d;
using tn::planner::PlannerOptions;
using tn::planner::PlanResult;

struct Fixture {
  tn::VehicleConfig vehicle = tn::test::repo_vehicle();
  PlannerOptions options = tn::test::repo_planner_options();
  PlanResult plan(const tn::map::TriangleMesh& mesh, const tn::map::Aabb& bounds, const Vector3d& a,
                  const Vector3d& b) {
    const auto cloud = tn::map::sample_surface(mesh, 0.05);
    auto maps = tn::map::build_dual_map(cloud, bounds, vehicle, options.map);
    EXPECT_TRUE(maps.ok()) << maps.status().message();
    tn::planner::Planner planner(vehicle, options);
    tn::traj::State s, g;
    s.p = a;
    g.p = b;
    PlanResult r = planner.plan(*maps, s, g);
    // TN_TEST_DUMP=prefix writes the cloud and the (possibly rejected) trajectory for plotting.
    if (const char* dump = std::getenv("TN_TEST_DUMP")) {
      const std::string name = std::string(dump) + ::testing::UnitTest::GetInstance()->current_test_info()->name();
      (void)tn::map::save_pcd(name + ".pcd", cloud);
      tn::traj::PlanRecord rec;
      rec.ok = true;
      rec.radius = vehicle.radius_m;
      rec.half_height = vehicle.half_height_m;
      rec.traj = r.ok ? r.traj : r.rejected;
      if (!rec.traj.empty()) (void)tn::traj::write_plan_json(name + ".json", rec);
    }
    return r;
  }
};

using tn::test::mesh_contacts;

void expect_no_contact_with_mesh(const tn::traj::Trajectory& traj, const tn::map::TriangleMesh& mesh,
                                 const tn::VehicleConfig& v) {
  double first = -1;
  const int contacts = mesh_contacts(traj, mesh, v, &first);
  EXPECT_EQ(contacts, 0) << "the body touches the exact mesh at " << contacts << " instants, first at t = " << first;
}

/// The kind of the piece flying at time t.
tn::traj::PieceKind kind_at(const tn::traj::Trajectory& t, double time) {
  return t.pieces()[t.locate(time).first].kind;
}

/// Every gap's wall plane is crossed while an SE(3) piece flies.
void expect_gaps_crossed_by_se3(const tn::traj::Trajectory& traj, const std::vector<tn::map::Gap>& gaps) {
  const double T = traj.duration();
  for (const auto& gap : gaps) {
    bool crossed = false;
    for (double t = 0; t < T; t += 0.002) {
      const double x0 = traj.position(t).x() - gap.center.x();
      const double x1 = traj.position(std::min(T, t + 0.002)).x() - gap.center.x();
      if (x0 <= 0 && x1 > 0) {
        crossed = true;
        EXPECT_EQ(kind_at(traj, t), tn::traj::PieceKind::kSE3) << "gap at x = " << gap.center.x();
        // The centre passes inside the hole.
        const Vector3d p = traj.position(t);
        const Vector3d d = p - gap.center;
        EXPECT_LT(std::fabs(d.dot(gap.short_axis())), 0.5 * gap.width);
        EXPECT_LT(std::fabs(d.dot(gap.long_axis())), 0.5 * gap.length);
      }
    }
    EXPECT_TRUE(crossed) << "gap at x = " << gap.center.x() << " never crossed";
  }
}

struct MazeCase {
  int walls, seed;
  int pillars = 0;            // per bay between walls
  double wall_spacing = 4.0;  // [m]
};
class MazeTest : public ::testing::TestWithParam<MazeCase> {};

TEST_P(MazeTest, SucceedsVerifiesAndCrossesEveryGapInSe3) {
  const auto [walls, seed, pillars, spacing] = GetParam();
  Fixture f;
  tn::map::MazeOptions mo;
  mo.walls = walls;
  mo.pillars_per_bay = pillars;
  mo.wall_spacing_m = spacing;
  auto world = tn::map::make_maze(static_cast<std::uint64_t>(seed), mo);
  ASSERT_TRUE(world.ok()) << world.status().message();
  const PlanResult r = f.plan(world->mesh, world->bounds, world->start, world->goal);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_GE(r.se3_pieces, walls);
  expect_no_contact_with_mesh(r.traj, world->mesh, f.vehicle);
  EXPECT_NEAR((r.traj.position(0) - world->start).norm(), 0, 1e-6);
  EXPECT_NEAR((r.traj.position(r.traj.duration()) - world->goal).norm(), 0, 1e-6);
  expect_gaps_crossed_by_se3(r.traj, world->gaps);
}

#ifndef TN_ACCEPTANCE
// Tuning seeds; one maze with pillars between walls 3 m apart (two walls in one padded segment).
const auto kMazes = ::testing::Values(MazeCase{1, 1}, MazeCase{1, 7}, MazeCase{3, 11}, MazeCase{5, 2}, MazeCase{10, 3},
                                      MazeCase{6, 20, 2, 3.0});
#else
// Held-out seeds (never tuned on): the 10-wall mazes 100-109, and 6-wall mazes with pillars.
const auto kMazes =
    ::testing::Values(MazeCase{10, 100}, MazeCase{10, 101}, MazeCase{10, 102}, MazeCase{10, 103}, MazeCase{10, 104},
                      MazeCase{10, 105}, MazeCase{10, 106}, MazeCase{10, 107}, MazeCase{10, 108}, MazeCase{10, 109},
                      MazeCase{6, 200, 2, 3.0}, MazeCase{6, 201, 2, 3.0}, MazeCase{6, 202, 2, 3.0});
#endif
INSTANTIATE_TEST_SUITE_P(Walls, MazeTest, kMazes, [](const auto& param_info) {
  const MazeCase& c = param_info.param;
  return "walls" + std::to_string(c.walls) + "_seed" + std::to_string(c.seed) +
         (c.pillars > 0 ? "_pillars" + std::to_string(c.pillars) : std::string());
});

/// A closed room 8 x 3 x 3 m with one wall across it at x = 4 holding one hole.
[[maybe_unused]] tn::map::TriangleMesh room_with_hole(double length, double width, double tilt_rad) {
  tn::map::Aabb box{Vector3d(0, -1.5, 0), Vector3d(8, 1.5, 3)};
  tn::map::TriangleMesh mesh = tn::map::make_room(box, 1.0);
  auto wall = tn::map::make_wall_with_gap(4.0, 0.1, Eigen::Vector2d(-1.5, 0), Eigen::Vector2d(1.5, 3),
                                          Eigen::Vector2d(0, 1.5), length, width, tilt_rad);
  EXPECT_TRUE(wall.ok()) << wall.status().message();
  mesh.append(*wall);
  return mesh;
}

#ifndef TN_ACCEPTANCE
TEST(Planner, SlotNarrowerThanTheBodyFailsCleanlyWithReason) {
  Fixture f;
  const auto mesh = room_with_hole(0.8, 0.12, 0.3);  // 0.12 m < 2h = 0.16 m
  const auto r = f.plan(mesh, mesh.bounds(), Vector3d(2, 0, 1.5), Vector3d(6, 0, 1.5));
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.reason.empty());
  EXPECT_TRUE(r.traj.empty());
  EXPECT_NE(r.reason.find("segment"), std::string::npos) << r.reason;
}

TEST(Planner, OpeningWideEnoughForTheSphereNeedsNoSe3) {
  Fixture f;
  // Deterministic race (interleaved): in parallel mode a loaded machine could let the HRS finish
  // first, which is a correct plan too, but not the decision this test pins down.
  f.options.search.mode = tn::search::SearchMode::kInterleaved;
  const auto mesh = room_with_hole(1.3, 1.3, 0.0);  // 1.3 m: free cells in the inflated LRM (cell r)
  const auto r = f.plan(mesh, mesh.bounds(), Vector3d(2, 0.2, 1.2), Vector3d(6, -0.2, 1.7));
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_EQ(r.se3_pieces, 0);
  for (const auto& p : r.traj.pieces()) EXPECT_EQ(p.kind, tn::traj::PieceKind::kR3);
}

TEST(Planner, TiltedSlotIsPassedWithAttitude) {
  Fixture f;
  const auto mesh = room_with_hole(0.8, 0.40, M_PI / 4);  // 45°, 0.40 m wide
  const auto r = f.plan(mesh, mesh.bounds(), Vector3d(2, 0, 1.5), Vector3d(6, 0, 1.5));
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_GE(r.se3_pieces, 1);
}

// A slot the body fits through (0.27 m > 2h + 2 margins = 0.24 m) whose inflated HRM has no free
// cell across it (the one-cell inflation eats 2 x 0.08 m of it, the occupied edge cells more): the
// searches exhaust every window; search_raw_fallback finds the way on the raw HRM, and the SE(3)
// sub-problem (on the raw map and the cloud) plans the pass.
TEST(Planner, ASlotTheInflatedHrmClosesIsSearchedOnTheRawHrm) {
  Fixture f;
  const auto mesh = room_with_hole(1.0, 0.27, 0.3);  // 0.27 m wide, tilted 17°
  f.options.search_raw_fallback = false;
  const auto r0 = f.plan(mesh, mesh.bounds(), Vector3d(2, 0, 1.5), Vector3d(6, 0, 1.5));
  EXPECT_FALSE(r0.ok);
  EXPECT_NE(r0.reason.find("no path at either resolution"), std::string::npos) << r0.reason;
  f.options.search_raw_fallback = true;
  const auto r1 = f.plan(mesh, mesh.bounds(), Vector3d(2, 0, 1.5), Vector3d(6, 0, 1.5));
  ASSERT_TRUE(r1.ok) << r1.reason;
  EXPECT_GE(r1.se3_pieces, 1);
  expect_no_contact_with_mesh(r1.traj, mesh, f.vehicle);
}

TEST(Planner, FromRestJustBeforeATiltedGapTheFirstBlockStartsAtTheStart) {
  // A replan from a state just in front of a gap: no waypoint before the narrow place is clear for
  // the sphere, so the SE(3) block takes the start state itself (no R3 piece before it).
  Fixture f;
  const auto mesh = room_with_hole(0.8, 0.40, M_PI / 4);  // wall at x = 4 (faces at 3.95 / 4.05)
  const auto r = f.plan(mesh, mesh.bounds(), Vector3d(3.6, 0, 1.5), Vector3d(6, 0, 1.5));
  ASSERT_TRUE(r.ok) << r.reason;
  ASSERT_FALSE(r.traj.empty());
  EXPECT_EQ(r.traj.pieces().front().kind, tn::traj::PieceKind::kSE3);
  EXPECT_NEAR((r.traj.position(0) - Vector3d(3.6, 0, 1.5)).norm(), 0, 1e-9);
  EXPECT_NEAR(r.traj.velocity(0).norm(), 0, 1e-6);
  expect_no_contact_with_mesh(r.traj, mesh, f.vehicle);
}

/// Largest backward motion [m] of the trajectory along each of a block's line-seed directions
/// within the block: the position projected on the seed direction must be monotone (a wind-up loop
/// before a gap goes back and forth along it). A block with several seeds is split between them at
/// the instants closest to the midpoints between consecutive seeds.
double block_backtrack(const tn::traj::Trajectory& traj, const tn::planner::BlockReport& b) {
  const std::size_t n = b.seed_directions.size();
  if (n == 0) return 0.0;
  std::vector<double> cuts{b.t_begin};
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const Vector3d m = 0.5 * (b.seed_midpoints[k] + b.seed_midpoints[k + 1]);
    double best_t = b.t_begin, best = 1e300;
    for (double t = b.t_begin; t <= b.t_end; t += 0.002) {
      const double d = (traj.position(t) - m).norm();
      if (d < best) best = d, best_t = t;
    }
    cuts.push_back(std::max(best_t, cuts.back()));
  }
  cuts.push_back(b.t_end);
  double worst = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    double high = -1e300;
    for (double t = cuts[k]; t <= cuts[k + 1]; t += 0.002) {
      const double s = traj.position(t).dot(b.seed_directions[k]);
      high = std::max(high, s);
      worst = std::max(worst, high - s);
    }
  }
  return worst;
}

#ifndef TN_ACCEPTANCE
TEST(Planner, NoWindUpLoopInAnySe3BlockOfFortyMazes) {
  // 1..10 walls x 4 tuning seeds: every block's position along its line seed is monotone within
  // 5 cm, and the trajectories are time-efficient (median mean speed at least 0.4 v_max).
  Fixture f;
  std::vector<double> speeds;
  int blocks = 0;
  for (int walls = 1; walls <= 10; ++walls) {
    for (int seed = 40; seed < 44; ++seed) {
      tn::map::MazeOptions mo;
      mo.walls = walls;
      auto world = tn::map::make_maze(static_cast<std::uint64_t>(seed), mo);
      ASSERT_TRUE(world.ok()) << world.status().message();
      const PlanResult r = f.plan(world->mesh, world->bounds, world->start, world->goal);
      ASSERT_TRUE(r.ok) << walls << " walls, seed " << seed << ": " << r.reason;
      EXPECT_GE(static_cast<int>(r.blocks.size()), 1);
      for (const auto& b : r.blocks) {
        ++blocks;
        EXPECT_LE(block_backtrack(r.traj, b), 0.05)
            << walls << " walls, seed " << seed << ": block [" << b.t_begin << ", " << b.t_end << "] s winds up";
      }
      speeds.push_back(r.traj.length() / r.traj.duration());
    }
  }
  std::sort(speeds.begin(), speeds.end());
  const double median = 0.5 * (speeds[speeds.size() / 2 - 1] + speeds[speeds.size() / 2]);
  EXPECT_GE(median, 0.4 * f.vehicle.v_max_mps) << "median mean speed " << median << " m/s";
  EXPECT_GE(blocks, 40);
}

TEST(Planner, BlockBacktrackSeesAWindUpLoop) {
  // The negative control of block_backtrack: a path that goes 0.3 m back along the seed.
  tn::traj::Trajectory t;
  tn::traj::Piece p;
  p.duration = 2.0;
  p.coeffs.row(0) << 0, 1.0, -0.8, 0, 0, 0, 0, 0;  // x = t - 0.8 t^2 then back... x(2) = -1.2
  t.append(p);
  tn::planner::BlockReport b;
  b.t_begin = 0;
  b.t_end = 2;
  b.seed_directions = {Vector3d::UnitX()};
  b.seed_midpoints = {Vector3d::Zero()};
  EXPECT_GT(block_backtrack(t, b), 0.3);
}

TEST(Planner, PillarsInARowOnTheWayGiveSegmentsEndingInFreeSpace) {
  // Full-height pillars 1-2 m apart on the straight line from start to goal: a colliding run is
  // padded only into free space of both maps, so no segment ends inside the next pillar, and the
  // plan goes around all of them.
  Fixture f;
  tn::map::Aabb box{Vector3d(0, -2.5, 0), Vector3d(12, 2.5, 3)};
  tn::map::TriangleMesh mesh = tn::map::make_room(box, 1.0);
  const double xs[] = {3.0, 4.2, 5.9, 7.0, 8.6};
  for (double x : xs) {
    const double half = 0.15 + 0.05 * std::fmod(x, 2.0);
    mesh.append(
        tn::map::make_box(tn::map::Aabb{Vector3d(x - half, -half + 0.05, 0), Vector3d(x + half, half + 0.05, 3)}));
  }
  const PlanResult r = f.plan(mesh, mesh.bounds(), Vector3d(1, 0, 1.5), Vector3d(11, 0, 1.5));
  ASSERT_TRUE(r.ok) << r.reason;
  expect_no_contact_with_mesh(r.traj, mesh, f.vehicle);
  for (const auto& seg : r.segments) {
    for (const Vector3d& end : {seg.s, seg.e}) {
      for (double x : xs) {
        EXPECT_GT((Vector3d(end.x(), end.y(), 0) - Vector3d(x, 0.05, 0)).norm(), 0.25 + 0.1)
            << "segment end (" << end.transpose() << ") inside the pillar at x = " << x;
      }
    }
  }
}
#endif

TEST(Planner, OfficeQuerySucceedsAndVerifies) {
  Fixture f;
  auto world = tn::map::make_office(std::string(TN_SOURCE_DIR) + "/data/worlds/office/office.stl");
  ASSERT_TRUE(world.ok()) << world.status().message();
  const PlanResult r = f.plan(world->mesh, world->bounds, world->start, world->goal);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_GT(r.traj.length(), 20.5);
  expect_no_contact_with_mesh(r.traj, world->mesh, f.vehicle);
}

TEST(Planner, ExactMeshCheckSeesAStraightFlightThroughAWall) {
  // The negative control of expect_no_contact_with_mesh: straight through a maze wall.
  tn::map::MazeOptions mo;
  mo.walls = 1;
  auto world = tn::map::make_maze(1, mo);
  ASSERT_TRUE(world.ok()) << world.status().message();
  tn::traj::Piece straight;
  straight.duration = 4.0;
  straight.coeffs.col(0) = world->start;
  straight.coeffs.col(1) = (world->goal - world->start) / straight.duration;
  tn::traj::Trajectory t;
  t.append(straight);
  double first = -1;
  EXPECT_GT(mesh_contacts(t, world->mesh, Fixture().vehicle, &first), 0);
}

TEST(Planner, ParallelSe3SubproblemsGiveTheSerialPlan) {
  // SE(3) sub-problems are solved on several threads; each depends only on its own segment, so
  // the plan must equal the single-threaded one exactly (interleaved search: deterministic race).
  tn::map::MazeOptions mo;
  mo.walls = 3;
  auto world = tn::map::make_maze(5, mo);
  ASSERT_TRUE(world.ok()) << world.status().message();
  Fixture serial, parallel;
  serial.options.search.mode = parallel.options.search.mode = tn::search::SearchMode::kInterleaved;
  serial.options.se3_threads = 1;
  parallel.options.se3_threads = 3;
  const PlanResult a = serial.plan(world->mesh, world->bounds, world->start, world->goal);
  const PlanResult b = parallel.plan(world->mesh, world->bounds, world->start, world->goal);
  ASSERT_TRUE(a.ok) << a.reason;
  ASSERT_TRUE(b.ok) << b.reason;
  ASSERT_EQ(a.traj.size(), b.traj.size());
  for (std::size_t i = 0; i < a.traj.size(); ++i) {
    EXPECT_EQ(a.traj.pieces()[i].duration, b.traj.pieces()[i].duration) << "piece " << i;
    EXPECT_EQ(a.traj.pieces()[i].coeffs, b.traj.pieces()[i].coeffs) << "piece " << i;
  }
}
#endif

}  // namespace
