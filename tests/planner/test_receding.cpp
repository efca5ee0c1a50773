// RecedingPlanner on a synthetic, partially observed world: a closed corridor with one wall that
// holds a wide opening, mapped by analytic ray casts into a tn::map::OccupancyMap (so the planning
// map has real unknown space behind the wall and frontier points), then snapshotted.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <random>

#include "../common/repo_configs.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/occupancy.hpp"
#include "tn/planner/planner_node.hpp"
#include "tn/planner/receding.hpp"
#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/path_metrics.hpp"
#include "tn/verify/verify.hpp"

// Internal to libs/planner (its src/ is on this test's include path).
#include "goal_search.hpp"

namespace {

using Eigen::Vector3d;
using tn::TimeNs;
using tn::planner::Mission;
using tn::planner::RecedingOptions;
using tn::planner::RecedingOutcome;
using tn::planner::RecedingPlanner;
using tn::planner::ReplanTrigger;

struct Box {
  Vector3d lo, hi;
};

/// Corridor x ∈ [-2, 14], y ∈ [-1.5, 1.5], z ∈ [0, 3] (walls 0.1 m thick), crossed at x = 5 by a
/// wall with a square opening of side `opening` centred at (y, z) = (yc, 1.5).
std::vector<Box> corridor(double opening, double yc = 0.0, double opening_height = 0.0) {
  const double t = 0.1, o = opening / 2, oz = opening_height > 0 ? opening_height / 2 : o;
  std::vector<Box> b = {
      {{-2.1, -1.6, -0.1}, {14.1, 1.6, 0.0}},  // floor
      {{-2.1, -1.6, 3.0}, {14.1, 1.6, 3.1}},   // ceiling
      {{-2.1, -1.6, 0.0}, {14.1, -1.5, 3.0}},  // right
      {{-2.1, 1.5, 0.0}, {14.1, 1.6, 3.0}},    // left
      {{-2.1, -1.5, 0.0}, {-2.0, 1.5, 3.0}},   // back
      {{14.0, -1.5, 0.0}, {14.1, 1.5, 3.0}},   // front
  };
  const double x0 = 5.0, x1 = 5.0 + t;
  b.push_back({{x0, -1.5, 0.0}, {x1, yc - o, 3.0}});         // wall right of the opening
  b.push_back({{x0, yc + o, 0.0}, {x1, 1.5, 3.0}});          // left of it
  b.push_back({{x0, yc - o, 0.0}, {x1, yc + o, 1.5 - oz}});  // below
  b.push_back({{x0, yc - o, 1.5 + oz}, {x1, yc + o, 3.0}});  // above
  return b;
}

/// The same corridor, its wall at x = 5 holding a rectangular slot `width` × `length` centred at
/// (y, z) = (yc, 1.5) whose long side is tilted by `tilt_deg` from the horizontal: a staircase of
/// 2.5 cm strips within 0.6 m of the centre, whole boxes beyond.
std::vector<Box> corridor_tilted_slot(double yc, double width, double length, double tilt_deg) {
  std::vector<Box> b = corridor(0.0, yc);
  b.resize(6);  // floor, ceiling, sides, ends
  const double x0 = 5.0, x1 = 5.1, zc = 1.5, e = 0.6, dy = 0.025;
  const double c = std::cos(tilt_deg * M_PI / 180.0), s = std::sin(tilt_deg * M_PI / 180.0);
  b.push_back({{x0, -1.5, 0.0}, {x1, yc - e, 3.0}});
  b.push_back({{x0, yc + e, 0.0}, {x1, 1.5, 3.0}});
  b.push_back({{x0, yc - e, 0.0}, {x1, yc + e, zc - e}});
  b.push_back({{x0, yc - e, zc + e}, {x1, yc + e, 3.0}});
  for (double y = yc - e; y < yc + e - 1e-9; y += dy) {
    // The slot's z-interval on the strip's centre line: |u·d| <= length/2 and |s·d| <= width/2 with
    // d = (y - yc, z - zc), u = (c, s), s-axis = (-s, c).
    const double w = y + dy / 2 - yc;
    double lo = -1e9, hi = 1e9;
    auto clip = [&](double k, double off, double half) {  // |off + k z'| <= half
      if (std::abs(k) < 1e-12) {
        if (std::abs(off) > half) lo = 1, hi = 0;
        return;
      }
      double a = (-half - off) / k, bb = (half - off) / k;
      if (a > bb) std::swap(a, bb);
      lo = std::max(lo, a), hi = std::min(hi, bb);
    };
    clip(s, w * c, length / 2);
    clip(c, -w * s, width / 2);
    if (lo >= hi) {
      b.push_back({{x0, y, zc - e}, {x1, y + dy, zc + e}});
      continue;
    }
    b.push_back({{x0, y, zc - e}, {x1, y + dy, zc + std::max(-e, lo)}});
    b.push_back({{x0, y, zc + std::min(e, hi)}, {x1, y + dy, zc + e}});
  }
  return b;
}

/// Distance along the unit ray o + s·d to the first box, +inf if none (slab test).
double cast(const std::vector<Box>& boxes, const Vector3d& o, const Vector3d& d) {
  double best = std::numeric_limits<double>::infinity();
  for (const Box& b : boxes) {
    double t0 = 0, t1 = best;
    bool hit = true;
    for (int a = 0; a < 3 && hit; ++a) {
      if (std::abs(d[a]) < 1e-12) {
        if (o[a] < b.lo[a] || o[a] > b.hi[a]) hit = false;
        continue;
      }
      double ta = (b.lo[a] - o[a]) / d[a], tb = (b.hi[a] - o[a]) / d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      if (t0 > t1) hit = false;
    }
    if (hit && t0 < best) best = t0;
  }
  return best;
}

/// `rays` uniformly random (seeded) rays from `origin`, returns at the first box or 25 m out.
void scan(tn::map::OccupancyMap& map, const std::vector<Box>& boxes, const Vector3d& origin, int rays,
          std::uint32_t seed, TimeNs stamp) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  tn::map::PointCloud pts;
  pts.reserve(rays);
  for (int i = 0; i < rays; ++i) {
    Vector3d d(n(rng), n(rng), n(rng));
    d.normalize();
    const double s = std::min(cast(boxes, origin, d), 25.0);
    pts.push_back(origin + s * d);
  }
  auto st = map.insert_scan(origin, pts, stamp);
  ASSERT_TRUE(st.ok()) << st.status().message();
}

struct World {
  tn::VehicleConfig vehicle;
  tn::planner::PlannerOptions planner;
  std::vector<Box> boxes;
  tn::map::OccupancyMap map = *tn::map::OccupancyMap::create([] {
    tn::map::OccupancyOptions o;
    o.window_size_m = Vector3d(17, 4, 4);
    o.range_cap_m = 20;
    return o;
  }());

  explicit World(double opening = 1.4, double yc = 0.0, double opening_height = 0.0)
      : World(corridor(opening, yc, opening_height)) {}
  explicit World(std::vector<Box> b, bool observe_start = true) : boxes(std::move(b)) {
    vehicle = tn::test::repo_vehicle();
    planner = tn::test::repo_planner_options();
    // Deterministic race: the opening is wide enough for the sphere, so the LRS decides.
    planner.search.mode = tn::search::SearchMode::kInterleaved;
    auto moved = map.slide_to(Vector3d(5.5, 0, 1.5));
    EXPECT_TRUE(moved.ok());
    if (observe_start) observe_from(Vector3d(1, 0, 1.5), 1);
  }
  void observe_from(const Vector3d& origin, std::uint32_t seed) {
    for (int k = 0; k < 4; ++k) scan(map, boxes, origin, 150000, seed * 10 + k, tn::s_to_ns(k * 0.1));
  }
};

RecedingOptions options() {
  RecedingOptions o;
  o.adapt_latency = false;  // deterministic start times
  o.planning_latency_s = 0.1;
  o.max_plan_age_s = 0;
  return o;
}

Mission mission(const Vector3d& goal) {
  Mission m;
  m.name = "test";
  m.waypoints = {goal};
  return m;
}

tn::traj::State at_rest(const Vector3d& p) {
  tn::traj::State s;
  s.p = p;
  return s;
}

void expect_state_near(const tn::traj::State& a, const tn::traj::State& b, double tol, const char* what) {
  EXPECT_LT((a.p - b.p).norm(), tol) << what << ": p " << a.p.transpose() << " vs " << b.p.transpose();
  EXPECT_LT((a.v - b.v).norm(), tol) << what << ": v " << a.v.transpose() << " vs " << b.v.transpose();
  EXPECT_LT((a.a - b.a).norm(), tol) << what << ": a " << a.a.transpose() << " vs " << b.a.transpose();
}

/// The plan ends at rest with the body sphere in known free cells.
void expect_ends_at_rest_in_known_free(const tn::traj::Trajectory& t, const tn::map::OccupancySnapshot& snap,
                                       double radius) {
  ASSERT_FALSE(t.empty());
  const tn::traj::State end = t.state(t.duration());
  EXPECT_LT(end.v.norm(), 1e-6);
  EXPECT_LT(end.a.norm(), 1e-6);
  EXPECT_LT(end.j.norm(), 1e-5);
  const double h = snap.resolution_m;
  const int n = static_cast<int>(std::ceil(radius / h));
  for (int dz = -n; dz <= n; ++dz)
    for (int dy = -n; dy <= n; ++dy)
      for (int dx = -n; dx <= n; ++dx) {
        const Vector3d q = end.p + Vector3d(dx, dy, dz) * h;
        if ((q - end.p).norm() > radius) continue;
        const Eigen::Vector3i c = ((q - snap.origin) / h).array().floor().cast<int>();
        ASSERT_EQ(snap.state(c), tn::map::CellState::kFree)
            << "end point " << end.p.transpose() << ", cell of " << q.transpose() << " is not known free";
      }
}

TEST(TrajectoryTail, MatchesTheOriginalAfterTheCut) {
  tn::traj::Trajectory t;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 3; ++i) {
    tn::traj::Piece p;
    p.duration = 0.7 + 0.3 * i;
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < tn::traj::kNumCoeffs; ++k) p.coeffs(a, k) = u(rng);
    t.append(p);
  }
  for (double t0 : {0.0, 0.35, 0.701, 1.2, 2.5}) {  // not at a joint: the random pieces are not continuous
    const auto tail = tn::planner::trajectory_tail(t, t0);
    ASSERT_FALSE(tail.empty());
    EXPECT_NEAR(tail.duration(), t.duration() - t0, 1e-9);
    for (double tau = 0; tau <= tail.duration(); tau += 0.05)
      for (int d = 0; d <= 3; ++d)
        EXPECT_LT((tail.derivative(tau, d) - t.derivative(t0 + tau, d)).norm(), 1e-8) << t0 << " " << tau << " " << d;
  }
  EXPECT_TRUE(tn::planner::trajectory_tail(t, t.duration()).empty());
}

TEST(Receding, FirstPlanStartsAtOdometryAtRestAndEndsAtRestInKnownFreeSpace) {
  World w;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, options());
  ASSERT_TRUE(rp.ok()) << rp.status().message();
  RecedingPlanner& p = **rp;
  const TimeNs now = tn::s_to_ns(2.0);
  ASSERT_TRUE(p.set_mission(mission(Vector3d(8, 0, 1.5))).ok());
  EXPECT_EQ(p.due(now), ReplanTrigger::kNone);  // no map, no odometry
  const auto snap = w.map.snapshot();
  ASSERT_TRUE(p.set_map(snap, now).ok());
  EXPECT_EQ(p.due(now), ReplanTrigger::kNone);  // no odometry yet
  tn::traj::State odom;
  odom.p = Vector3d(1.02, -0.03, 1.49);
  odom.v = Vector3d(0.05, 0, 0);  // a hovering vehicle's small drift: the first plan starts at rest
  p.set_vehicle_state(odom, now);
  EXPECT_EQ(p.due(now), ReplanTrigger::kFirst);
  const RecedingOutcome out = p.step(now);
  ASSERT_TRUE(out.attempted);
  ASSERT_TRUE(out.ok) << out.reason;
  EXPECT_EQ(out.trigger, ReplanTrigger::kFirst);
  std::printf("first plan: %.1f ms (planner %.1f ms), map build %.1f ms for %d x %d x %d cells\n",
              out.wall_time_s * 1e3, out.result.planning_time_s * 1e3, p.last_map_build_s() * 1e3, snap.dims.x(),
              snap.dims.y(), snap.dims.z());
  EXPECT_EQ(out.start_time_ns, now + tn::s_to_ns(0.1));
  expect_state_near(out.traj.state(0), at_rest(odom.p), 1e-6, "first plan start");
  EXPECT_LT(out.traj.state(0).j.norm(), 1e-5);
  // The waypoint is within the horizon: it is the goal when admissible, else a point next to it.
  if (p.admissible_goal(Vector3d(8, 0, 1.5)))
    EXPECT_LT((out.goal.p - Vector3d(8, 0, 1.5)).norm(), 1e-9);
  else
    EXPECT_LT((out.goal.p - Vector3d(8, 0, 1.5)).norm(), 0.5);
  EXPECT_TRUE(p.admissible_goal(out.goal.p));
  expect_ends_at_rest_in_known_free(out.traj, snap, w.vehicle.radius_m);
  EXPECT_TRUE(p.has_committed());
  EXPECT_EQ(p.committed_plan_id(), out.plan_id);
  EXPECT_EQ(p.due(now), ReplanTrigger::kNone);  // the plan already ends at the waypoint
}

TEST(Receding, LocalGoalLiesWithinTheHorizonInKnownFreeSpace) {
  World w;
  RecedingOptions o = options();
  o.horizon_m = 3.0;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  const auto snap = w.map.snapshot();
  ASSERT_TRUE(p.set_map(snap, 0).ok());
  // Far beyond the window and the horizon.
  ASSERT_TRUE(p.set_mission(mission(Vector3d(40, 0, 1.5))).ok());
  const Vector3d from(1, 0, 1.5);
  auto g = p.local_goal(from, o.horizon_m);
  ASSERT_TRUE(g.ok()) << g.status().message();
  EXPECT_LE((*g - from).norm(), o.horizon_m + 1e-9);
  EXPECT_GT((*g - from).norm(), 2.5) << "the straight way is free up to the horizon";
  EXPECT_TRUE(p.admissible_goal(*g));
  // Behind the wall, out of the LiDAR's view through the opening: pulled back into known free space.
  ASSERT_TRUE(p.set_mission(mission(Vector3d(6.0, 1.2, 0.4))).ok());
  auto g2 = p.local_goal(from, 15.0);
  ASSERT_TRUE(g2.ok()) << g2.status().message();
  EXPECT_TRUE(p.admissible_goal(*g2));
  EXPECT_LT((*g2 - from).norm(), (Vector3d(6.0, 1.2, 0.4) - from).norm());
  const Eigen::Vector3i c = ((*g2 - snap.origin) / snap.resolution_m).array().floor().cast<int>();
  EXPECT_EQ(snap.state(c), tn::map::CellState::kFree);
  EXPECT_FALSE(p.admissible_goal(Vector3d(6.0, 1.2, 0.4))) << "that corner is not seen from x = 1";
  EXPECT_FALSE(p.admissible_goal(Vector3d(5.05, 1.0, 1.5))) << "inside the wall";
}

TEST(Receding, ReplanStartsFromTheCommittedStateAtNowPlusLatency) {
  World w;
  RecedingOptions o = options();
  o.replan_distance_m = 0.5;
  o.horizon_m = 5.0;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_mission(mission(Vector3d(11, 0, 1.5))).ok());
  const auto snap = w.map.snapshot();
  TimeNs now = tn::s_to_ns(1.0);
  ASSERT_TRUE(p.set_map(snap, now).ok());
  p.set_vehicle_state(at_rest(Vector3d(1, 0, 1.5)), now);
  const RecedingOutcome first = p.step(now);
  ASSERT_TRUE(first.ok) << first.reason;
  EXPECT_LE((first.goal.p - first.start.p).norm(), 5.0 + 1e-9);
  const tn::traj::Trajectory old = p.committed();
  const TimeNs old_start = p.committed_start_ns();

  // Fly the committed plan perfectly until the vehicle moved replan_distance.
  TimeNs t = now;
  while ((old.position(tn::ns_to_s(t - old_start)) - Vector3d(1, 0, 1.5)).norm() < 0.5 &&
         tn::ns_to_s(t - old_start) < old.duration())
    t += tn::s_to_ns(0.02);
  ASSERT_LT(tn::ns_to_s(t - old_start), old.duration()) << "the first plan is longer than 0.5 m";
  p.set_vehicle_state(*p.committed_state(t), t);
  EXPECT_EQ(p.due(t), ReplanTrigger::kDistance);
  const RecedingOutcome second = p.step(t);
  ASSERT_TRUE(second.attempted);
  ASSERT_TRUE(second.ok) << second.reason;
  EXPECT_EQ(second.trigger, ReplanTrigger::kDistance);
  const TimeNs ts = t + tn::s_to_ns(0.1);
  EXPECT_EQ(second.start_time_ns, ts);
  const tn::traj::State expected = old.state(tn::ns_to_s(ts - old_start));
  EXPECT_GT(expected.v.norm(), 0.1) << "the replan starts in motion, not at rest";
  expect_state_near(second.start, expected, 1e-9, "start state");
  expect_state_near(second.traj.state(0), expected, 1e-5, "new plan at t = 0");
  EXPECT_LT((second.traj.state(0).j - expected.j).norm(), 1e-3);
  expect_ends_at_rest_in_known_free(second.traj, snap, w.vehicle.radius_m);
  EXPECT_GT(second.plan_id, first.plan_id);
}

TEST(Receding, AVehicleOffItsPlanIsReplannedFromAtOnce) {
  World w;
  RecedingOptions o = options();
  o.horizon_m = 5.0;
  o.off_plan_m = 0.5;
  o.off_plan_velocity_mps = 1.0;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_mission(mission(Vector3d(11, 0, 1.5))).ok());
  TimeNs now = tn::s_to_ns(1.0);
  ASSERT_TRUE(p.set_map(w.map.snapshot(), now).ok());
  p.set_vehicle_state(at_rest(Vector3d(1, 0, 1.5)), now);
  const RecedingOutcome first = p.step(now);
  ASSERT_TRUE(first.ok) << first.reason;
  const tn::traj::Trajectory plan = p.committed();
  const TimeNs t0 = p.committed_start_ns();
  // On the plan (a few cm of tracking error): nothing to do.
  TimeNs t = t0 + tn::s_to_ns(0.3);
  tn::traj::State on = *p.committed_state(t);
  tn::traj::State near = on;
  near.p += Vector3d(0, 0.05, 0);
  p.set_vehicle_state(near, t);
  EXPECT_FALSE(p.off_plan());
  EXPECT_NE(p.due(t), ReplanTrigger::kOffPlan);
  // Braked by the driver's failsafe while the plan flew on: 0.8 m behind it, slower.
  t = t0 + tn::s_to_ns(0.9);
  on = *p.committed_state(t);
  ASSERT_GT(on.v.norm(), 0.5) << "the plan should be in motion here";
  tn::traj::State behind;
  behind.p = on.p - 0.8 * on.v.normalized();
  behind.v = 0.3 * on.v;
  p.set_vehicle_state(behind, t);
  EXPECT_TRUE(p.off_plan());
  EXPECT_EQ(p.due(t), ReplanTrigger::kOffPlan);
  const RecedingOutcome second = p.step(t);
  ASSERT_TRUE(second.attempted);
  ASSERT_TRUE(second.ok) << second.reason;
  EXPECT_EQ(second.trigger, ReplanTrigger::kOffPlan);
  const Vector3d expected_p = behind.p + behind.v * tn::ns_to_s(second.start_time_ns - t);
  EXPECT_LT((second.start.p - expected_p).norm(), 1e-9);
  EXPECT_LT((second.start.v - behind.v).norm(), 1e-9);
  EXPECT_LT((second.traj.state(0).p - expected_p).norm(), 1e-5);
  EXPECT_EQ(p.off_plan_starts(), 1u);
  // The new plan starts where the vehicle is: on it again.
  p.set_vehicle_state(*p.committed_state(second.start_time_ns), second.start_time_ns);
  EXPECT_FALSE(p.off_plan());
  (void)plan;
}

TEST(Receding, EveryPlanEndsAtRestWhileFlyingTheMission) {
  World w;
  RecedingOptions o = options();
  o.replan_distance_m = 1.0;
  o.horizon_m = 4.0;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  Mission m;
  m.waypoints = {Vector3d(3.5, 0.3, 1.4), Vector3d(8, 0, 1.5)};
  ASSERT_TRUE(p.set_mission(m).ok());
  TimeNs t = 0;
  auto snap = w.map.snapshot();
  ASSERT_TRUE(p.set_map(snap, t).ok());
  p.set_vehicle_state(at_rest(Vector3d(1, 0, 1.5)), t);
  int plans = 0;
  for (int i = 0; i < 600 && p.state() != tn::planner::RecedingState::kGoalReached; ++i) {
    if (i == 100) {  // new view from further along: the map grows
      w.observe_from(p.committed_state(t)->p, 7);
      snap = w.map.snapshot();
      ASSERT_TRUE(p.set_map(snap, t).ok());
    }
    const std::optional<tn::traj::State> before = p.committed_state(t + tn::s_to_ns(0.1));
    const RecedingOutcome out = p.step(t);
    if (out.attempted) {
      ASSERT_TRUE(out.ok) << "plan " << out.plan_id << " (" << to_string(out.trigger) << "): " << out.reason;
      ++plans;
      expect_ends_at_rest_in_known_free(out.traj, snap, w.vehicle.radius_m);
      if (before && plans > 1) expect_state_near(out.traj.state(0), *before, 1e-5, "stitch");
    }
    t += tn::s_to_ns(0.05);
    p.set_vehicle_state(*p.committed_state(t), t);
  }
  EXPECT_EQ(p.state(), tn::planner::RecedingState::kGoalReached);
  EXPECT_EQ(p.waypoint_index(), 1u);
  EXPECT_GE(plans, 3);
}

TEST(Receding, ObstacleOnTheCommittedPlanTriggersAnImmediateReplan) {
  World w;
  RecedingOptions o = options();
  o.replan_distance_m = 50;  // only the safety check can trigger
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_mission(mission(Vector3d(4.0, 0, 1.5))).ok());
  TimeNs now = tn::s_to_ns(1.0);
  ASSERT_TRUE(p.set_map(w.map.snapshot(), now).ok());
  p.set_vehicle_state(at_rest(Vector3d(1, 0, 1.5)), now);
  const RecedingOutcome first = p.step(now);
  ASSERT_TRUE(first.ok) << first.reason;

  // An unchanged map keeps the plan.
  now += tn::s_to_ns(0.1);
  ASSERT_TRUE(p.set_map(w.map.snapshot(), now).ok());
  EXPECT_FALSE(p.committed_unsafe()) << p.unsafe_reason();
  EXPECT_EQ(p.due(now), ReplanTrigger::kNone);

  // A box appears on the plan ahead of the vehicle and is scanned.
  const double tm = 0.55 * first.traj.duration();
  const Vector3d c = first.traj.position(tm);
  w.boxes.push_back({c - Vector3d(0.15, 0.15, 0.15), c + Vector3d(0.15, 0.15, 0.15)});
  w.observe_from(Vector3d(1, 0, 1.5), 3);
  const auto snap = w.map.snapshot();
  ASSERT_TRUE(p.set_map(snap, now).ok());
  EXPECT_TRUE(p.committed_unsafe());
  EXPECT_NE(p.unsafe_reason().find("collision"), std::string::npos) << p.unsafe_reason();
  EXPECT_EQ(p.due(now), ReplanTrigger::kUnsafe);
  const RecedingOutcome out = p.step(now);
  ASSERT_TRUE(out.attempted);
  EXPECT_EQ(out.trigger, ReplanTrigger::kUnsafe);
  ASSERT_TRUE(out.ok) << out.reason;
  std::printf("unsafe replan: %.1f ms; safety check of the committed tail %.2f ms\n", out.wall_time_s * 1e3,
              p.last_safety_check_s() * 1e3);
  EXPECT_FALSE(p.committed_unsafe());
  const auto* maps = p.maps();
  ASSERT_NE(maps, nullptr);
  const auto rep = tn::verify::verify(out.traj, maps->points, w.vehicle, w.planner.verify);
  EXPECT_TRUE(rep.ok) << rep.summary();
  expect_ends_at_rest_in_known_free(out.traj, snap, w.vehicle.radius_m);
}

TEST(Receding, ApproachPointLiesStraightBeforeTheNarrowPlace) {
  World w(0.4);  // a 0.4 m opening: the sphere (r = 0.25) does not fit
  RecedingOptions o = options();
  o.approach_m = 1.5;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_map(w.map.snapshot(), 0).ok());
  // An HRS-like path: diagonal from the side, then straight along x through the opening.
  std::vector<Vector3d> path;
  for (double s = 0; s <= 1; s += 0.05) path.push_back(Vector3d(1.5, 0.8, 1.5) + s * Vector3d(2.0, -0.8, 0.0));
  for (double x = 3.55; x <= 7.0; x += 0.05) path.push_back(Vector3d(x, 0, 1.5));
  const auto a = p.approach_point(path);
  ASSERT_TRUE(a.has_value());
  EXPECT_TRUE(p.admissible_goal(*a));
  EXPECT_NEAR(a->y(), 0.0, 1e-9) << "on the line through the opening, not back along the diagonal";
  EXPECT_NEAR(a->z(), 1.5, 1e-9);
  // 0.75 .. 1.5 m before the first waypoint the sphere (+ margin) does not fit, which is at most
  // r + margin + a cell before the wall face at x = 5.
  const double before_wall = 5.0 - a->x();
  EXPECT_GE(before_wall, 0.75);
  EXPECT_LE(before_wall, 1.5 + w.vehicle.radius_m + w.planner.verify.safety_margin_m + 0.1);
  // A path that never gets narrow has no approach point; nor has one with approach off.
  std::vector<Vector3d> open;
  for (double x = 1.0; x <= 3.0; x += 0.05) open.push_back(Vector3d(x, 0, 1.5));
  EXPECT_FALSE(p.approach_point(open).has_value());
  o.approach_m = 0;
  auto off = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(off.ok());
  ASSERT_TRUE((*off)->set_map(w.map.snapshot(), 0).ok());
  EXPECT_FALSE((*off)->approach_point(path).has_value());
}

// Close before a wall whose gap (too narrow for the sphere) lies far aside of the straight way: no
// admissible goal makes progress (the space behind the gap is a thin cone seen at a slant), but the
// known free space leads past the wall through the gap — the local goal is the standoff on that
// gap's axis, at its height, not a point before the wall on the straight way.
TEST(Receding, AWallWhoseGapLiesFarAsideLeadsToTheStandoffOnThatGapsAxis) {
  World w(0.4, 1.0);  // the opening at (y, z) = (1, 1.5)
  const Vector3d stuck(4.3, -1.0, 1.5);
  w.observe_from(stuck, 2);
  RecedingOptions o = options();
  o.approach_m = 1.5;
  o.standoff_m = 1.0;
  o.gap_beyond_wall = true;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_mission(mission(Vector3d(11, 0, 1.5))).ok());
  ASSERT_TRUE(p.set_map(w.map.snapshot(), 0).ok());
  ASSERT_TRUE(p.admissible_goal(stuck));
  const auto g = p.local_goal(stuck, 15.0);
  ASSERT_TRUE(g.ok()) << g.status().message();
  EXPECT_TRUE(p.admissible_goal(*g));
  EXPECT_NEAR(g->y(), 1.0, 0.15) << "on the gap's axis: " << g->transpose();
  EXPECT_NEAR(g->z(), 1.5, 0.15) << g->transpose();
  EXPECT_GT(5.0 - g->x(), 0.9) << "a standoff before the wall: " << g->transpose();
  EXPECT_LT(5.0 - g->x(), 2.6) << g->transpose();
  // Without it: whatever goal there is does not line up with the gap.
  o.gap_beyond_wall = false;
  auto off = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(off.ok());
  ASSERT_TRUE((*off)->set_mission(mission(Vector3d(11, 0, 1.5))).ok());
  ASSERT_TRUE((*off)->set_map(w.map.snapshot(), 0).ok());
  const auto g0 = (*off)->local_goal(stuck, 15.0);
  if (g0.ok()) {
    EXPECT_GT(std::abs(g0->y() - 1.0), 0.3) << g0->transpose();
  }
  // Farther back (3 m before the wall) goals before the wall make progress: only with
  // gap_before_goal does the local goal line up with the gap already from there.
  const Vector3d back(2.0, -1.0, 1.5);
  o.gap_beyond_wall = true;
  for (const bool before : {false, true}) {
    o.gap_before_goal = before;
    auto q = RecedingPlanner::create(w.vehicle, w.planner, o);
    ASSERT_TRUE(q.ok());
    ASSERT_TRUE((*q)->set_mission(mission(Vector3d(11, 0, 1.5))).ok());
    ASSERT_TRUE((*q)->set_map(w.map.snapshot(), 0).ok());
    const auto gb = (*q)->local_goal(back, 15.0);
    ASSERT_TRUE(gb.ok()) << gb.status().message();
    if (before) {
      EXPECT_NEAR(gb->y(), 1.0, 0.15) << gb->transpose();
      EXPECT_NEAR(gb->z(), 1.5, 0.15) << gb->transpose();
    } else {
      EXPECT_GT(std::abs(gb->y() - 1.0), 0.3) << gb->transpose();
    }
  }
}

// A 0.4 m opening 2 m aside of a vehicle at rest 0.7 m before its wall, the mission behind it,
// gap_beyond_wall on: the first step lines up with the gap (the approach to its standoff). Then
// replan_at(now): the vehicle is where the approach plan has it at `now`, the LiDAR has looked
// through the gap from the standoff, and the planner steps again.
struct GapAside {
  World w;  // the opening at (y, z) = (1, 1.5)
  const Vector3d stuck{4.3, -1.0, 1.5};
  std::unique_ptr<RecedingPlanner> p;
  RecedingOutcome approach;
  Vector3d standoff = Vector3d::Zero();

  explicit GapAside(RecedingOptions o, double width = 0.4, double height = 0.0)
      : GapAside(o, corridor(width, 1.0, height)) {}
  GapAside(RecedingOptions o, std::vector<Box> boxes, const Vector3d& goal = Vector3d(11, 0, 1.5))
      : w(std::move(boxes)) {
    w.observe_from(stuck, 2);
    o.approach_m = 1.5;
    o.gap_beyond_wall = true;
    o.min_replan_period_s = 0.0;
    auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
    EXPECT_TRUE(rp.ok()) << rp.status().message();
    if (!rp) return;
    p = std::move(*rp);
    EXPECT_TRUE(p->set_mission(mission(goal)).ok());
    EXPECT_TRUE(p->set_map(w.map.snapshot(), 0).ok());
    p->set_vehicle_state(at_rest(stuck), 0);
    approach = p->step(0);
    standoff = approach.goal.p;
  }
  /// The first step planned the approach to the standoff.
  bool lined_up() const { return p != nullptr && approach.ok && approach.recovery == "approach"; }
  RecedingOutcome replan_at(TimeNs now) {
    p->set_vehicle_state(*p->committed_state(now), now);
    w.observe_from(standoff, 3);  // what the LiDAR sees through the gap from its axis
    EXPECT_TRUE(p->set_map(w.map.snapshot(), now).ok());
    EXPECT_NE(p->due(now), ReplanTrigger::kNone);
    return p->step(now);
  }
};

// The gap pass's line-up: the plan through starts once the vehicle comes within 0.3 m of the
// standoff below 1 m/s (pass_on_arrival), instead of waiting there for rest.
TEST(Receding, WithPassOnArrivalThePassStartsBeforeTheVehicleComesToRest) {
  for (const bool arrival : {true, false}) {
    RecedingOptions o = options();
    o.pass_on_arrival = arrival;
    GapAside g(o);
    ASSERT_TRUE(g.lined_up()) << g.approach.reason;
    const tn::traj::Trajectory& traj = g.approach.traj;
    // The first instant at which the state a latency later lies within 0.3 m of the standoff below
    // 1 m/s (slowing down for it, not yet at rest).
    const double lat = o.planning_latency_s;
    auto at = [&](double u) { return traj.state(std::min(u + lat, traj.duration())); };
    double t = 0;
    while (t < traj.duration() && !((at(t).p - g.standoff).norm() < 0.28 && at(t).v.norm() < 0.95)) t += 0.005;
    const tn::traj::State later = at(t);
    ASSERT_LT((later.p - g.standoff).norm(), 0.3);
    ASSERT_GT(later.v.norm(), o.stop_speed_mps) << "still moving there";
    ASSERT_LT(later.v.norm(), 1.0);
    const RecedingOutcome next = g.replan_at(g.approach.start_time_ns + tn::s_to_ns(t));
    if (arrival) {
      EXPECT_TRUE(next.attempted) << next.reason;
      EXPECT_EQ(next.recovery, "pass") << next.reason;
      EXPECT_GT(next.goal.p.x(), 5.1) << "behind the wall, on its axis: " << next.goal.p.transpose();
    } else {
      EXPECT_FALSE(next.attempted);
      EXPECT_EQ(next.reason, "lining up before the gap");
    }
  }
}

// pass_on_arrival's trigger: flying the approach, once within arrival_radius of the standoff below
// arrival_speed a replan is due even with no new map and less than replan_distance flown since the
// last plan (the pass then starts from the moving state, not from rest); without pass_on_arrival it
// is not.
TEST(Receding, WithPassOnArrivalThePassIsDueOnceWithinTheArrivalRadius) {
  for (const bool arrival : {true, false}) {
    RecedingOptions o = options();
    o.pass_on_arrival = arrival;
    o.arrival_radius_m = 0.5;
    o.arrival_speed_mps = 1.5;
    o.replan_distance_m = 10.0;
    o.replan_on_map = false;
    GapAside g(o);
    ASSERT_TRUE(g.lined_up()) << g.approach.reason;
    const tn::traj::Trajectory& traj = g.approach.traj;
    double t = 0;
    while (t < traj.duration() && ((traj.position(t) - g.standoff).norm() >= 0.45 || traj.velocity(t).norm() >= 1.4))
      t += 0.005;
    ASSERT_LT(t, traj.duration() - 0.05) << "arrives moving";
    const TimeNs before = g.approach.start_time_ns + tn::s_to_ns(std::max(0.0, t - 0.3));
    g.p->set_vehicle_state(*g.p->committed_state(before), before);
    EXPECT_EQ(g.p->due(before), ReplanTrigger::kNone) << "0.3 s before";
    const TimeNs now = g.approach.start_time_ns + tn::s_to_ns(t);
    g.p->set_vehicle_state(*g.p->committed_state(now), now);
    EXPECT_EQ(g.p->due(now), arrival ? ReplanTrigger::kDistance : ReplanTrigger::kNone);
  }
}

// A mission goal just behind the gap, near its axis, is the plan through's goal (not a point 2.5 m
// behind the gap, past the goal, and back); one far off the axis is not.
TEST(Receding, AGoalJustBehindTheGapNearItsAxisIsThePassGoal) {
  for (const Vector3d& goal : {Vector3d(6.8, 1.0, 1.5), Vector3d(6.6, -0.2, 1.5)}) {
    SCOPED_TRACE(goal.transpose());
    RecedingOptions o = options();
    GapAside g(o, corridor(0.4, 1.0), goal);
    ASSERT_TRUE(g.lined_up()) << g.approach.reason;
    TimeNs now = g.approach.start_time_ns + tn::s_to_ns(g.approach.traj.duration() + 0.1);
    g.w.observe_from(g.standoff, 3);
    RecedingOutcome out;
    for (int i = 0; i < 20 && out.recovery != "pass"; ++i, now += tn::s_to_ns(0.1)) {
      ASSERT_TRUE(g.p->set_map(g.w.map.snapshot(), now).ok());
      g.p->set_vehicle_state(at_rest(g.standoff), now);
      if (g.p->due(now) == ReplanTrigger::kNone) continue;
      out = g.p->step(now);
    }
    ASSERT_EQ(out.recovery, "pass") << out.reason;
    if (goal.y() > 0)
      EXPECT_LT((out.goal.p - goal).norm(), 1e-9) << out.goal.p.transpose();
    else
      EXPECT_NEAR(out.goal.p.y(), 1.0, 0.15) << "on the gap's axis: " << out.goal.p.transpose();
  }
}

// A verified stop that ended in a gap's mouth (the body half in the opening, its edges mapped into
// the body on both sides, no single way away from them): the plan starts from just outside, back
// along the axis, and goes through, instead of every attempt failing with a blocked start.
TEST(Receding, AtRestInAGapsMouthThePlanStartsJustOutsideIt) {
  World w(0.4, 1.0);  // the opening at (y, z) = (1, 1.5) in the wall x in [5, 5.1]
  const Vector3d mouth(4.9, 1.0, 1.5);
  w.observe_from(Vector3d(4.0, 1.0, 1.5), 2);
  RecedingOptions o = options();
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_mission(mission(Vector3d(2, 0, 1.5))).ok());
  ASSERT_TRUE(p.set_map(w.map.snapshot(), 0).ok());
  Eigen::Vector3d away;
  ASSERT_TRUE(p.body_touches(mouth, &away));
  p.set_vehicle_state(at_rest(mouth), 0);
  const RecedingOutcome out = p.step(0);
  EXPECT_EQ(p.start_nudges(), 1u);
  EXPECT_LE((out.start.p - mouth).norm(), 0.25 + 1e-9);
  EXPECT_LT(out.start.p.x(), mouth.x()) << "back out of the mouth: " << out.start.p.transpose();
  EXPECT_FALSE(p.body_touches(out.start.p, nullptr));
  EXPECT_TRUE(out.ok) << out.reason << " / " << out.result.reason;
}

// pass_early: on the way to the standoff, still well before it and faster than pass_on_arrival's
// 1 m/s, the plan through the gap starts as soon as the space behind it on its axis is known; off,
// the same step keeps flying the approach.
TEST(Receding, WithPassEarlyThePassIsPlannedFromTheWayToTheStandoff) {
  for (const bool early : {true, false}) {
    RecedingOptions o = options();
    o.pass_on_arrival = true;
    o.pass_early = early;
    GapAside g(o);
    ASSERT_TRUE(g.lined_up()) << g.approach.reason;
    const tn::traj::Trajectory& traj = g.approach.traj;
    // Half-way there, at speed.
    double t = 0;
    while (t < traj.duration() && (traj.position(t) - g.standoff).norm() > 0.5 * (g.stuck - g.standoff).norm())
      t += 0.01;
    const TimeNs now = g.approach.start_time_ns + tn::s_to_ns(t);
    const tn::traj::State s = *g.p->committed_state(now);
    ASSERT_GT(s.v.norm(), 1.0) << "still fast";
    ASSERT_GT((s.p - g.standoff).norm(), 0.3);
    const RecedingOutcome next = g.replan_at(now);
    if (early) {
      ASSERT_TRUE(next.attempted) << next.reason;
      EXPECT_EQ(next.recovery, "pass");
      EXPECT_GT(next.goal.p.x(), 5.1) << "behind the wall, on its axis: " << next.goal.p.transpose();
      EXPECT_NEAR(next.goal.p.y(), 1.0, 0.15);
      EXPECT_GT(next.start.v.norm(), 1.0) << "from the moving state";
    } else {
      EXPECT_FALSE(next.attempted);
      EXPECT_EQ(next.reason, "lining up before the gap");
    }
  }
}

// A gap pass given up (here: the space behind the gap stays unknown, the LiDAR never looks through
// it from the standoff) is not lined up with again — until gap_retry_after has passed: the map
// around a gap changes, and a pass given up once (plans through that turned unsafe as its edges
// were mapped, gaps10104: 25 s of exploring elsewhere) may go through later.
TEST(Receding, AGivenUpGapIsLinedUpWithAgainAfterGapRetryAfter) {
  for (const double retry : {0.0, 2.0}) {
    RecedingOptions o = options();
    o.gap_retry_after_s = retry;
    GapAside g(o);
    ASSERT_TRUE(g.lined_up()) << g.approach.reason;
    // At rest at the standoff when the approach ends; the map stays the one seen from 0.7 m before
    // the wall (nothing behind the gap on its axis is known).
    TimeNs now = g.approach.start_time_ns + tn::s_to_ns(g.approach.traj.duration() + 0.1);
    g.p->set_vehicle_state(at_rest(g.standoff), now);
    bool gave_up = false;
    RecedingOutcome out;
    for (int i = 0; i < 40 && !gave_up; ++i, now += tn::s_to_ns(0.1)) {
      ASSERT_TRUE(g.p->set_map(g.w.map.snapshot(), now).ok());
      g.p->set_vehicle_state(at_rest(g.standoff), now);
      if (g.p->due(now) == ReplanTrigger::kNone) continue;
      out = g.p->step(now);
      gave_up = out.reason != "looking through the gap";
    }
    ASSERT_TRUE(gave_up) << "waited 4 s: " << out.reason;
    EXPECT_NE(out.recovery, "pass") << "nothing behind the gap is known";
    // Right after, from where it started: not lined up with that gap.
    auto lined_up_again = [&] {
      const auto lg = g.p->local_goal(g.stuck, 15.0);
      return lg.ok() && std::abs(lg->y() - 1.0) < 0.15 && std::abs(lg->z() - 1.5) < 0.15 && lg->x() < 4.9;
    };
    EXPECT_FALSE(lined_up_again());
    // 2.5 s later (a step prunes what has expired): lined up with again only with gap_retry_after.
    now += tn::s_to_ns(2.5);
    ASSERT_TRUE(g.p->set_map(g.w.map.snapshot(), now).ok());
    g.p->step(now);
    EXPECT_EQ(lined_up_again(), retry > 0);
  }
}

// carve_pass_tube: of a map seen from before a slot, the frontier points (unknown space's boundary)
// near the slot's axis behind the wall are left out, surface points and everything outside the tube
// stay; trajectory_enters_cells tells a centre line through the cone the LiDAR saw from one through
// the unknown space beside it.
TEST(PassTube, LeavesOutOnlyTheFrontierNearTheAxisBehindTheWall) {
  World w(corridor_tilted_slot(1.0, 0.38, 0.72, 55.0), false);
  const Vector3d standoff(3.6, 1.0, 1.5), center(5.05, 1.0, 1.5), normal(1, 0, 0);
  w.observe_from(standoff, 3);
  RecedingOptions o = options();
  auto maps = tn::planner::planning_map(w.map.snapshot(), w.vehicle, w.planner, o);
  ASSERT_TRUE(maps.ok()) << maps.status().message();
  ASSERT_TRUE(maps->frontier_at_centres);
  const double radius = 0.5, length = 1.5, h = maps->hrm_raw.resolution();
  std::vector<Eigen::Vector3i> cells;
  auto carved = tn::planner::carve_pass_tube(*maps, center, normal, radius, length, w.vehicle, w.planner.map, &cells);
  ASSERT_TRUE(carved.ok()) << carved.status().message();
  auto in_tube = [&](const Vector3d& p) {
    const Vector3d e = p - center;
    const double along = e.dot(normal);
    return along > 0.07 && along < length && (e - along * normal).norm() < radius;
  };
  auto at_centre = [&](const Vector3d& p) {
    return ((p / h).array() - (p / h).array().floor() - 0.5).abs().maxCoeff() < 1e-6;
  };
  std::size_t tube_frontier = 0, kept_expected = 0;
  for (const Vector3d& p : maps->points.points()) {
    if (in_tube(p) && at_centre(p))
      ++tube_frontier;
    else
      ++kept_expected;
  }
  ASSERT_GT(tube_frontier, 20u) << "the space behind the slot is seen only through it";
  EXPECT_EQ(cells.size(), tube_frontier);
  EXPECT_EQ(carved->points.points().size(), kept_expected);
  for (const Vector3d& p : carved->points.points()) EXPECT_FALSE(in_tube(p) && at_centre(p)) << p.transpose();
  EXPECT_TRUE(carved->frontier_at_centres);
  EXPECT_LT(carved->hrm_raw.count_occupied(), maps->hrm_raw.count_occupied());
  // Centre lines 1.2 m behind the wall: on the axis (in the cone seen through the slot) and 0.4 m
  // beside it, across the slot's short side (unknown there).
  const double v = 2.0;
  auto line = [&](const Vector3d& offset) {  // constant speed v from the standoff to 1.2 m behind the wall
    const Vector3d a = standoff + offset, b = center + Vector3d(1.2, 0, 0) + offset;
    tn::traj::Piece piece;
    piece.duration = (b - a).norm() / v;
    piece.coeffs.col(0) = a;
    piece.coeffs.col(1) = (b - a) / piece.duration;
    return tn::traj::Trajectory({piece});
  };
  EXPECT_FALSE(tn::planner::trajectory_enters_cells(line(Vector3d::Zero()), carved->hrm_raw, cells, v));
  const Vector3d across(0, std::sin(55.0 * M_PI / 180.0), -std::cos(55.0 * M_PI / 180.0));
  EXPECT_TRUE(tn::planner::trajectory_enters_cells(line(0.4 * across), carved->hrm_raw, cells, v));
  // No frontier (a map built from a cloud): nothing to leave out.
  std::vector<Eigen::Vector3i> none;
  tn::map::DualMap plain = *maps;
  plain.frontier_at_centres = false;
  auto same = tn::planner::carve_pass_tube(plain, center, normal, radius, length, w.vehicle, w.planner.map, &none);
  ASSERT_TRUE(same.ok());
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(same->points.points().size(), maps->points.points().size());
}

// gap_axis on a path through a tilted slot seen at a slant: the centre is the slot's (in the wall's
// slab, on its centre), and the normal the wall's — not a place behind the wall where the frontier of
// the cone the LiDAR saw through the slot comes closer to the path than the slot's edges.
TEST(Receding, TheGapAxisOfASlotSeenAtASlantLiesInTheWall) {
  World w(corridor_tilted_slot(1.0, 0.38, 0.72, 55.0), false);
  const Vector3d eye(3.6, 0.3, 2.1), slot(5.05, 1.0, 1.5);
  w.observe_from(eye, 3);
  RecedingOptions o = options();
  o.approach_m = 1.5;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  ASSERT_TRUE((*rp)->set_map(w.map.snapshot(), 0).ok());
  std::vector<Vector3d> path;
  const Vector3d d = (slot - eye).normalized();
  for (double s = 0; s < (slot - eye).norm() + 1.5; s += 0.05) path.push_back(eye + s * d);
  const auto g = (*rp)->gap_axis(path);
  ASSERT_TRUE(g.has_value());
  EXPECT_LT((g->center - slot).norm(), 0.12) << g->center.transpose();
  EXPECT_GT(g->normal.x(), 0.97) << g->normal.transpose();
  EXPECT_LT(std::abs(g->standoff.x() - 3.55), 0.15) << g->standoff.transpose();
}

// pass_tube_radius in the receding planner: at rest at the standoff of a tilted slot, the plan
// through is planned, its centre stays in known cells and it ends at rest in known free space; the
// next map (carved the same way for the committed plan's check) finds it safe.
TEST(Receding, WithAPassTubeThePlanThroughKeepsItsCentreInKnownSpaceAndStaysSafe) {
  RecedingOptions o = options();
  o.pass_tube_radius_m = 0.5;
  o.pass_tube_length_m = 1.5;
  GapAside g(o, corridor_tilted_slot(1.0, 0.38, 0.72, 55.0));
  ASSERT_TRUE(g.lined_up()) << g.approach.reason;
  TimeNs now = g.approach.start_time_ns + tn::s_to_ns(g.approach.traj.duration() + 0.1);
  // A map seen from the standoff only: behind the wall, what the LiDAR sees through the slot.
  World seen(g.w.boxes, false);
  seen.observe_from(g.standoff, 3);
  RecedingOutcome out;
  for (int i = 0; i < 20 && !(out.ok && out.recovery == "pass"); ++i, now += tn::s_to_ns(0.1)) {
    ASSERT_TRUE(g.p->set_map(seen.map.snapshot(), now).ok());
    g.p->set_vehicle_state(at_rest(g.standoff), now);
    if (g.p->due(now) == ReplanTrigger::kNone) continue;
    out = g.p->step(now);
  }
  ASSERT_TRUE(out.ok && out.recovery == "pass") << out.reason << " / " << out.result.reason;
  const auto snap = seen.map.snapshot();
  expect_ends_at_rest_in_known_free(out.traj, snap, g.w.vehicle.radius_m);
  for (double s = 0; s <= out.traj.duration(); s += 0.005) {
    const Vector3d c = out.traj.position(s);
    const auto st = snap.state(((c - snap.origin) / snap.resolution_m).array().floor().cast<int>().eval());
    ASSERT_EQ(st, tn::map::CellState::kFree) << "centre at " << c.transpose() << ", t " << s;
  }
  now += tn::s_to_ns(0.1);
  g.p->set_vehicle_state(*g.p->committed_state(now), now);
  ASSERT_TRUE(g.p->set_map(seen.map.snapshot(), now).ok());
  EXPECT_FALSE(g.p->committed_unsafe()) << g.p->unsafe_reason();
}

// max_path_stretch: a routine replan whose path is far longer than its way (here around through an
// opening 1.9 m aside to a goal just behind the wall) is not committed while the committed plan is
// safe and still being flown; the first plan, which has nothing to keep, is.
TEST(Receding, AStretchedReplanIsNotCommittedWhileTheCommittedPlanFlies) {
  for (const double stretch : {0.0, 1.0}) {
    World w(0.6, 1.0);  // the opening at (y, z) = (1, 1.5)
    const Vector3d start(4.0, -0.9, 1.5), goal(5.7, -0.9, 1.5);
    // A block beside the goal keeps the body off it: the local goals are the admissible points
    // near it, so the committed plan does not end at the waypoint and routine replans happen.
    w.boxes.push_back({{5.6, -1.5, 0.0}, {5.8, -1.25, 3.0}});
    w.observe_from(start, 2);
    w.observe_from(Vector3d(7.0, -1.0, 1.5), 3);  // the space behind the wall is known
    RecedingOptions o = options();
    o.max_path_stretch = stretch;
    o.gap_beyond_wall = false;
    o.hold_through_gaps = false;  // replans also while the opening is ahead
    o.max_plan_age_s = 0.25;
    o.min_replan_period_s = 0.0;
    auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
    ASSERT_TRUE(rp.ok()) << rp.status().message();
    RecedingPlanner& p = **rp;
    Mission m = mission(goal);
    m.goal_radius_m = 0.05;  // the admissible goal beside it does not count as the waypoint
    ASSERT_TRUE(p.set_mission(m).ok());
    ASSERT_TRUE(p.set_map(w.map.snapshot(), 0).ok());
    p.set_vehicle_state(at_rest(start), 0);
    const RecedingOutcome first = p.step(0);
    ASSERT_TRUE(first.ok) << first.reason;
    ASSERT_FALSE(p.admissible_goal(goal));
    ASSERT_LT((first.goal.p - goal).norm(), 0.8) << first.goal.p.transpose();
    ASSERT_GT(first.goal.p.x(), 5.3) << "behind the wall: " << first.goal.p.transpose();
    const std::vector<Vector3d> path = tn::traj::resample_by_length(first.traj, 0.05);
    double length = 0;
    for (std::size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
    ASSERT_GT(length, (first.goal.p - start).norm() + 2.0) << "the way lies through the opening";
    // 0.3 s later, the vehicle on its plan, still before the wall: a routine replan (the plan's age).
    const TimeNs now = first.start_time_ns + tn::s_to_ns(0.3);
    p.set_vehicle_state(*p.committed_state(now), now);
    ASSERT_LT(p.committed_state(now)->p.x(), 4.9);
    ASSERT_EQ(p.due(now), ReplanTrigger::kAge);
    const RecedingOutcome next = p.step(now);
    ASSERT_TRUE(next.attempted) << next.reason;
    if (stretch > 0) {
      EXPECT_FALSE(next.ok);
      EXPECT_NE(next.reason.find("the committed plan is kept"), std::string::npos) << next.reason;
      EXPECT_TRUE(p.committed_state(now + tn::s_to_ns(0.5)).has_value()) << "still flying the first plan";
    } else {
      EXPECT_TRUE(next.ok) << next.reason;
    }
  }
}

// pass_swing's and pass_backtrack's measures: a path straight along the gap's axis neither swings
// nor goes back; one that goes 1 m aside before the gap and back swings by about 1 m; one that goes
// forward to 2.4 m, back to 1.8 m and then through goes back 0.6 m; what a path does past the gap
// does not count.
TEST(Receding, AxisDeviationMeasuresTheDetourBeforeTheGapOnly) {
  const RecedingPlanner::GapAxis ax{Vector3d(3, 0, 1.5), Vector3d(1, 0, 0), Vector3d(1.5, 0, 1.5)};
  auto dev = [&](std::initializer_list<Vector3d> pts) {
    tn::traj::Trajectory t;
    std::vector<Vector3d> v(pts);
    for (std::size_t i = 0; i + 1 < v.size(); ++i) {
      auto p = tn::traj::lqmt(at_rest(v[i]), at_rest(v[i + 1]));
      EXPECT_TRUE(p.ok());
      if (p) t.append(*p);
    }
    return RecedingPlanner::axis_deviation(tn::traj::resample_by_length(t, 0.05), ax);
  };
  const auto straight = dev({Vector3d(1.5, 0.2, 1.5), Vector3d(5, 0.2, 1.5)});
  EXPECT_LT(straight.swing, 0.01);
  EXPECT_LT(straight.backtrack, 0.01);
  const auto aside = dev({Vector3d(1.5, 0, 1.5), Vector3d(2.0, 1.0, 1.5), Vector3d(2.6, 0, 1.5), Vector3d(5, 0, 1.5)});
  EXPECT_NEAR(aside.swing, 1.0, 0.05);
  const auto windup = dev({Vector3d(1.5, 0, 1.5), Vector3d(2.4, 0, 1.8), Vector3d(1.8, 0, 1.6), Vector3d(5, 0, 1.5)});
  EXPECT_NEAR(windup.backtrack, 0.6, 0.05);
  const auto past = dev({Vector3d(1.5, 0, 1.5), Vector3d(4, 0, 1.5), Vector3d(5, 2, 1.5), Vector3d(3.5, 1, 1.5)});
  EXPECT_LT(past.swing, 0.01) << "what it does past the gap does not count";
  EXPECT_LT(past.backtrack, 0.01);
}

// The planning map's frontier points (unknown cells next to free ones, at their centres) are told
// apart from the surfaces seen (at their mean returns): the wall-ahead test of gap_beyond_wall looks
// only at surfaces (the flat boundary of the cone seen through a gap is no wall).
TEST(Receding, FrontierPointsAreToldApartFromSurfacePoints) {
  World w(0.4, 1.0);
  const auto snap = w.map.snapshot();
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, options());
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_map(snap, 0).ok());
  const auto m = tn::planner::planning_map(snap, w.vehicle, w.planner, options());
  ASSERT_TRUE(m.ok());
  std::size_t frontier = 0, surface = 0, wrong = 0;
  for (const Vector3d& q : m->points.points()) {
    const Eigen::Vector3i c = ((q - snap.origin) / snap.resolution_m).array().floor().cast<int>();
    const bool unknown = snap.state(c) == tn::map::CellState::kUnknown;
    (unknown ? frontier : surface) += 1;
    wrong += p.frontier_like(q) != unknown;
  }
  ASSERT_GT(frontier, 500u);
  ASSERT_GT(surface, 1000u);
  EXPECT_LT(static_cast<double>(wrong), 0.01 * static_cast<double>(surface))
      << frontier << " frontier, " << surface << " surface points";
  // A map built from a cloud has no frontier.
  auto cloud = tn::map::build_dual_map(m->points.points(), m->bounds, w.vehicle, w.planner.map);
  ASSERT_TRUE(cloud.ok());
  p.set_map(std::move(*cloud), 0);
  EXPECT_FALSE(p.frontier_like(m->points.points().front()));
}

// At rest with the wall's mapped surface 2 cm inside the verifier's body (a stop that ended beside a
// gap's edge mapped only afterwards): the plan starts a few centimetres away from the wall, clear,
// instead of failing at t = 0 for ever.
TEST(Receding, ABodyAtRestTouchingMapPointsStartsItsPlanJustClearOfThem) {
  World w;
  RecedingOptions o = options();
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_mission(mission(Vector3d(2, 0.8, 1.5))).ok());
  const double reach = w.vehicle.radius_m + w.planner.verify.safety_margin_m;
  const Vector3d at(5.0 - reach + 0.02, 1.0, 1.5);  // 2 cm inside the margin of the wall's face x = 5
  ASSERT_TRUE(p.set_map(w.map.snapshot(), 0).ok());
  Eigen::Vector3d away;
  ASSERT_TRUE(p.body_touches(at, &away));
  EXPECT_LT(away.x(), -0.9) << "away from the wall: " << away.transpose();
  p.set_vehicle_state(at_rest(at), 0);
  const RecedingOutcome out = p.step(0);
  ASSERT_TRUE(out.ok) << out.reason << " / " << out.result.reason;
  EXPECT_EQ(p.start_nudges(), 1u);
  const double moved = (out.start.p - at).norm();
  EXPECT_GT(moved, 0.0);
  EXPECT_LE(moved, 0.25 + 1e-9);
  EXPECT_FALSE(p.body_touches(out.start.p, nullptr));
  EXPECT_LT(out.start.p.x(), at.x());
}

// At rest before a wall with no way through it (the goal behind it): after a failure with no
// local goal, the next attempt is an explore recovery to a viewpoint away from the wall, and the
// routine replans on the way there keep to it instead of going back to the wall.
TEST(Receding, StuckBeforeAClosedWallItExploresAndKeepsToTheViewpoint) {
  World w(0.0);  // the wall at x = 5 has no opening
  RecedingOptions o = options();
  o.min_replan_period_s = 0.0;
  o.off_plan_m = 0.5;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_mission(mission(Vector3d(11, 0, 1.5))).ok());
  const auto snap = w.map.snapshot();
  const Vector3d stuck(4.4, 0, 1.5);
  TimeNs now = tn::s_to_ns(1.0);
  ASSERT_TRUE(p.set_map(snap, now).ok());
  p.set_vehicle_state(at_rest(stuck), now);
  ASSERT_TRUE(p.admissible_goal(stuck));
  RecedingOutcome out;
  int failures = 0;
  for (int k = 0; k < 4 && !out.ok; ++k) {
    out = p.step(now);
    if (!out.ok) {
      ++failures;
      EXPECT_TRUE(out.attempted);
      EXPECT_NE(out.reason.find("no known free space"), std::string::npos) << out.reason;
    }
    now += tn::s_to_ns(0.3);
    p.set_vehicle_state(at_rest(stuck), now);
  }
  ASSERT_TRUE(out.ok) << out.reason;
  EXPECT_GE(failures, 1);
  EXPECT_EQ(out.recovery, "explore");
  EXPECT_GE(p.recoveries(), 1u);
  EXPECT_TRUE(p.admissible_goal(out.goal.p));
  EXPECT_GE((out.goal.p - stuck).norm(), 0.5);
  EXPECT_LT(out.goal.p.x(), stuck.x() - 0.3) << "the first views are away from the wall";
  expect_ends_at_rest_in_known_free(out.traj, snap, w.vehicle.radius_m);
  // A new map on the way there: no attempt, the viewpoint plan stays committed.
  const TimeNs t = out.start_time_ns + tn::s_to_ns(0.3 * out.traj.duration());
  p.set_vehicle_state(*p.committed_state(t), t);
  ASSERT_TRUE(p.set_map(snap, t).ok());
  ASSERT_NE(p.due(t), ReplanTrigger::kNone);
  const RecedingOutcome on = p.step(t);
  EXPECT_FALSE(on.attempted) << on.reason;
  EXPECT_EQ(on.reason, "on the way to a recovery viewpoint");
  EXPECT_EQ(p.committed_plan_id(), out.plan_id);
  // The tracker braked to a hover (its divergence guard) and the plan flew on without the vehicle:
  // planned again from where the vehicle is, never skipped (else it hovers off the plan for good).
  const TimeNs t2 = out.start_time_ns + tn::s_to_ns(out.traj.duration() + 1.0);
  const Vector3d held = p.committed_state(t)->p;
  p.set_vehicle_state(at_rest(held), t2);
  ASSERT_TRUE(p.off_plan());
  ASSERT_TRUE(p.set_map(snap, t2).ok());
  ASSERT_EQ(p.due(t2), ReplanTrigger::kOffPlan);
  const RecedingOutcome again = p.step(t2);
  EXPECT_TRUE(again.attempted) << again.reason;
  EXPECT_LT((again.start.p - held).norm(), 1e-9);
  EXPECT_EQ(p.off_plan_starts(), 1u);
}

TEST(Receding, AnUnsafePlanWhoseReplanFailsIsReplacedByAVerifiedStop) {
  World open;         // the wall at x = 5 has its opening ...
  World closed(0.0);  // ... which a later map shows closed
  RecedingOptions o = options();
  o.safe_stop = true;
  auto a = RecedingPlanner::create(open.vehicle, open.planner, o);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE((*a)->set_mission(mission(Vector3d(11, 0, 1.5))).ok());
  TimeNs now = tn::s_to_ns(1.0);
  ASSERT_TRUE((*a)->set_map(open.map.snapshot(), now).ok());
  (*a)->set_vehicle_state(at_rest(Vector3d(1, 0, 1.5)), now);
  const RecedingOutcome first = (*a)->step(now);
  ASSERT_TRUE(first.ok) << first.reason;
  ASSERT_GT(first.traj.position(first.traj.duration()).x(), 5.5) << "the first plan goes through the opening";
  // A planner whose every plan fails (a deadline no plan meets) flies that plan when the closed
  // wall appears: the plan is unsafe, the replan fails, and a verified stop replaces it.
  tn::planner::PlannerOptions failing = open.planner;
  failing.timeout_s = 1e-6;
  for (const bool stop : {true, false}) {
    RecedingOptions ob = o;
    ob.safe_stop = stop;
    auto b = RecedingPlanner::create(open.vehicle, failing, ob);
    ASSERT_TRUE(b.ok());
    RecedingPlanner& p = **b;
    ASSERT_TRUE(p.set_mission(mission(Vector3d(11, 0, 1.5))).ok());
    p.set_committed(first.traj, first.start_time_ns, first.plan_id);
    const TimeNs t = first.start_time_ns + tn::s_to_ns(0.5);
    const tn::traj::State on = *p.committed_state(t);
    ASSERT_GT(on.v.norm(), 0.5) << "in motion";
    p.set_vehicle_state(on, t);
    ASSERT_TRUE(p.set_map(closed.map.snapshot(), t).ok());
    ASSERT_TRUE(p.committed_unsafe());
    ASSERT_NE(p.due(t), ReplanTrigger::kNone);  // the new mission first, the unsafe plan too
    const RecedingOutcome out = p.step(t);
    EXPECT_TRUE(out.attempted);
    if (!stop) {
      EXPECT_FALSE(out.ok);
      EXPECT_TRUE(p.committed_unsafe()) << "without safe_stop the unsafe plan stays committed";
      continue;
    }
    ASSERT_TRUE(out.ok) << out.reason << " (committed state p " << on.p.transpose() << ", v " << on.v.transpose()
                        << ")";
    EXPECT_EQ(out.recovery, "stop");
    EXPECT_FALSE(p.committed_unsafe());
    EXPECT_EQ(p.committed_plan_id(), out.plan_id);
    // It starts on the flown plan, where the tracker is then, and ends at rest before the wall.
    EXPECT_LT((out.traj.state(0).p - first.traj.state(tn::ns_to_s(out.start_time_ns - first.start_time_ns)).p).norm(),
              1e-6);
    const tn::traj::State end = out.traj.state(out.traj.duration());
    EXPECT_LT(end.v.norm(), 1e-6);
    EXPECT_LT(end.p.x(), 5.0 - open.vehicle.radius_m);
    expect_ends_at_rest_in_known_free(out.traj, closed.map.snapshot(), open.vehicle.radius_m);
    // The attempts go on (the failure stands): a retry after retry_period.
    EXPECT_EQ(p.due(t + tn::s_to_ns(o.retry_period_s + 0.01)), ReplanTrigger::kRetry);
  }
}

TEST(Receding, AFailedPlanKeepsTheCommittedOneAndRetriesLater) {
  World w;
  RecedingOptions o = options();
  o.retry_period_s = 0.5;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_mission(mission(Vector3d(4.0, 0, 1.5))).ok());
  TimeNs now = 0;
  ASSERT_TRUE(p.set_map(w.map.snapshot(), now).ok());
  p.set_vehicle_state(at_rest(Vector3d(1, 0, 1.5)), now);
  ASSERT_TRUE(p.step(now).ok);
  const tn::traj::Trajectory kept = p.committed();
  const auto kept_id = p.committed_plan_id();
  // A new mission whose waypoint lies in unseen space far sideways of a closed wall section: the
  // map never shows free space there, but the local goal is pulled back... make the map all unknown.
  auto blank = tn::map::OccupancyMap::create(w.map.options(), Vector3d(5.5, 0, 1.5));
  ASSERT_TRUE(blank.ok());
  now += tn::s_to_ns(0.2);
  ASSERT_TRUE(p.set_map(blank->snapshot(), now).ok());
  ASSERT_TRUE(p.set_mission(mission(Vector3d(9.0, 0, 1.5))).ok());
  EXPECT_EQ(p.due(now), ReplanTrigger::kMission);
  const RecedingOutcome out = p.step(now);
  ASSERT_TRUE(out.attempted);
  EXPECT_FALSE(out.ok);
  EXPECT_NE(out.reason.find("known free"), std::string::npos) << out.reason;
  EXPECT_EQ(p.state(), tn::planner::RecedingState::kFailed);
  EXPECT_EQ(p.committed_plan_id(), kept_id);
  EXPECT_EQ(p.committed().size(), kept.size());
  EXPECT_EQ(p.due(now + tn::s_to_ns(0.1)), ReplanTrigger::kNone) << "waits retry_period";
  EXPECT_EQ(p.due(now + tn::s_to_ns(0.6)), ReplanTrigger::kRetry);
}

/// A tn clock that jumps `jump` forward every time it is read after the first `quiet` reads (a plan
/// that takes longer than expected on the tn clock).
class JumpingClock final : public tn::Clock {
 public:
  explicit JumpingClock(TimeNs start) : t_(start) {}
  TimeNs now() const override {
    if (reads_++ >= quiet) t_ += jump;
    return t_;
  }
  void set(TimeNs t) { t_ = t; }
  mutable int reads_ = 0;
  int quiet = 1 << 30;
  TimeNs jump = 0;

 private:
  mutable TimeNs t_;
};

tn::map::DualMap planning_map_of(World& w) {
  auto m = tn::planner::planning_map(w.map.snapshot(), w.vehicle, w.planner, options());
  EXPECT_TRUE(m.ok()) << m.status().message();
  return std::move(*m);
}

TEST(PlannerNode, PublishesVerifiedPlansWithIncreasingIdsAndReportsTheGoalOnce) {
  World w;
  JumpingClock clock(tn::s_to_ns(1.0));
  auto node_or = tn::planner::PlannerNode::create(w.vehicle, w.planner, options(), clock, 1000);
  ASSERT_TRUE(node_or.ok()) << node_or.status().message();
  tn::planner::PlannerNode& node = **node_or;
  tn::planner::PlannerNodeInputs in;
  in.mission = mission(Vector3d(8, 0, 1.5));
  in.map = planning_map_of(w);
  in.odometry = at_rest(Vector3d(1, 0, 1.5));
  in.odometry_stamp_ns = tn::s_to_ns(1.0);
  TimeNs t = tn::s_to_ns(1.0);
  auto out = node.tick(std::move(in), t);
  ASSERT_TRUE(out.plan) << (out.status.empty() ? "no status" : out.status.front().reason);
  EXPECT_EQ(out.plan->plan_id, 1001u);
  ASSERT_EQ(out.status.size(), 1u);
  EXPECT_EQ(out.status[0].state, tn::planner::NodeStatus::State::kSucceeded);
  EXPECT_EQ(out.status[0].plan_id, 1001u);
  // Fly the plan to its end: the goal is reported once.
  const tn::traj::Trajectory plan = out.plan->traj;
  int goal_reports = 0;
  std::uint64_t last_id = out.plan->plan_id;
  for (int i = 0; i < 200; ++i) {
    t += tn::s_to_ns(0.05);
    clock.set(t);
    tn::planner::PlannerNodeInputs step;
    step.odometry = plan.state(std::min(plan.duration(), tn::ns_to_s(t - out.plan->start_time_ns)));
    step.odometry_stamp_ns = t;
    auto o = node.tick(std::move(step), t);
    if (o.plan) {
      EXPECT_GT(o.plan->plan_id, last_id);
      last_id = o.plan->plan_id;
    }
    for (const auto& st : o.status) goal_reports += st.state == tn::planner::NodeStatus::State::kGoalReached;
  }
  EXPECT_EQ(goal_reports, 1);
  EXPECT_NE(node.heartbeat_detail().find("goal_reached"), std::string::npos) << node.heartbeat_detail();
}

TEST(PlannerNode, ALatePlanFromRestStartsWhenDoneALateReplanInFlightIsNotCommitted) {
  World w;
  JumpingClock clock(tn::s_to_ns(1.0));
  clock.quiet = 0;
  clock.jump = tn::s_to_ns(0.5);  // planning "takes" 0.5 s on the tn clock; expected: 0.1 s
  RecedingOptions ro = options();
  ro.horizon_m = 3.0;  // a local goal short of the mission's goal: the flight goes on replanning
  auto node_or = tn::planner::PlannerNode::create(w.vehicle, w.planner, ro, clock, 0);
  ASSERT_TRUE(node_or.ok());
  tn::planner::PlannerNode& node = **node_or;
  tn::planner::PlannerNodeInputs in;
  in.mission = mission(Vector3d(8, 0, 1.5));
  in.map = planning_map_of(w);
  in.odometry = at_rest(Vector3d(1, 0, 1.5));
  auto out = node.tick(std::move(in), tn::s_to_ns(1.0));
  // From rest, with the vehicle holding still: as valid when it is done; it starts then.
  ASSERT_TRUE(out.plan) << (out.status.empty() ? "no status" : out.status.front().reason);
  EXPECT_GE(out.plan->start_time_ns, tn::s_to_ns(1.5));
  EXPECT_TRUE(node.receding().has_committed());
  EXPECT_EQ(node.receding().late_plans(), 0u);
  const std::uint64_t first = out.plan->plan_id;
  const TimeNs t0 = out.plan->start_time_ns;
  const tn::traj::Trajectory plan = out.plan->traj;
  // In flight (on the plan, moving), a replan that takes 0.5 s is not committed.
  clock.jump = 0;
  TimeNs t = t0;
  bool late_seen = false;
  for (int i = 0; i < 40 && !late_seen; ++i) {
    t += tn::s_to_ns(0.05);
    clock.set(t);
    const double tp = tn::ns_to_s(t - t0);
    tn::planner::PlannerNodeInputs step;
    if (tp > 0.3) {
      clock.jump = tn::s_to_ns(0.5);
      step.map = planning_map_of(w);  // a new map: a replan is due
    }
    step.odometry = plan.state(std::min(plan.duration(), tp));
    step.odometry_stamp_ns = t;
    auto o = node.tick(std::move(step), t);
    clock.jump = 0;
    for (const auto& st : o.status) {
      if (st.reason.find("after its start time") == std::string::npos) continue;
      late_seen = true;
      EXPECT_EQ(st.state, tn::planner::NodeStatus::State::kFailed);
      EXPECT_FALSE(o.plan);
    }
    if (!late_seen && o.plan) {
      EXPECT_LT(tn::ns_to_s(t - t0), 0.3) << "a plan was committed from a moving state";
    }
  }
  EXPECT_TRUE(late_seen);
  EXPECT_EQ(node.receding().late_plans(), 1u);
  EXPECT_TRUE(node.receding().has_committed());
  EXPECT_EQ(node.receding().committed_plan_id(), first);  // plan ids: base 0 + the attempt number
}

TEST(PlannerNode, WithoutACommittedPlanItWaitsForTheVehicleToComeToRest) {
  World w;
  JumpingClock clock(tn::s_to_ns(1.0));
  auto node_or = tn::planner::PlannerNode::create(w.vehicle, w.planner, options(), clock, 0);
  ASSERT_TRUE(node_or.ok());
  tn::planner::PlannerNode& node = **node_or;
  tn::planner::PlannerNodeInputs in;
  in.mission = mission(Vector3d(8, 0, 1.5));
  in.map = planning_map_of(w);
  tn::traj::State moving = at_rest(Vector3d(1, 0, 1.5));
  moving.v = Vector3d(1.0, 0, 0);  // a restarted planner while the vehicle still flies
  in.odometry = moving;
  auto out = node.tick(std::move(in), tn::s_to_ns(1.0));
  EXPECT_FALSE(out.plan);
  EXPECT_TRUE(out.status.empty());  // no attempt at all
  tn::planner::PlannerNodeInputs rest;
  rest.odometry = at_rest(Vector3d(1.2, 0, 1.5));
  out = node.tick(std::move(rest), tn::s_to_ns(1.5));
  ASSERT_TRUE(out.plan);
  EXPECT_LT((out.plan->traj.position(0) - Vector3d(1.2, 0, 1.5)).norm(), 1e-9);
}

TEST(Receding, NoCommittedPlanLoopsAndLocalGoalsLieBeyondTheStoppingPoint) {
  // Flying along the corridor at speed with a goal behind the vehicle's stopping point: the local
  // goal lies beyond where it can stop, and no published plan turns more than 270 deg within 2 m.
  World w;
  RecedingOptions o = options();
  o.horizon_m = 4.0;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, o);
  ASSERT_TRUE(rp.ok());
  RecedingPlanner& p = **rp;
  ASSERT_TRUE(p.set_mission(mission(Vector3d(8, 0, 1.5))).ok());
  TimeNs t = 0;
  ASSERT_TRUE(p.set_map(w.map.snapshot(), t).ok());
  p.set_vehicle_state(at_rest(Vector3d(1, 0, 1.5)), t);
  int plans = 0;
  for (int i = 0; i < 400 && p.state() != tn::planner::RecedingState::kGoalReached; ++i) {
    const RecedingOutcome out = p.step(t);
    if (out.ok) {
      ++plans;
      const double turning =
          tn::traj::max_turning_within(tn::traj::resample_by_length(out.traj, 0.05), o.loop_window_m);
      EXPECT_LE(turning, o.max_turning_deg * M_PI / 180.0) << "plan " << out.plan_id;
      const Eigen::Vector3d v = out.start.v;
      if (v.norm() > 1.0) {
        const double stop = v.squaredNorm() / (2 * 0.5 * w.vehicle.a_max_mps2);
        EXPECT_GE((out.goal.p - out.start.p).dot(v.normalized()), stop - 1e-6) << "plan " << out.plan_id;
      }
    }
    t += tn::s_to_ns(0.05);
    p.set_vehicle_state(*p.committed_state(t), t);
  }
  EXPECT_EQ(p.state(), tn::planner::RecedingState::kGoalReached);
  EXPECT_GE(plans, 2);
}

TEST(Mission, BadFilesAreRejectedNamingFileLineAndField) {
  auto ok =
      tn::planner::parse_mission("waypoints:\n  - {p: [1, 2, 3]}\n  - {p: [4, 5, 6]}\nspeed_limit: 2\n", "m.yaml");
  ASSERT_TRUE(ok.ok()) << ok.status().message();
  EXPECT_EQ(ok->waypoints.size(), 2u);
  EXPECT_DOUBLE_EQ(ok->speed_limit_mps, 2.0);

  // Each bad file: its text, its name, and what the message must name (file[:line], then the field).
  struct Bad {
    const char *text, *file, *where, *field;
  };
  for (const Bad& c : {
           Bad{"waypoints:\n  - {p: [1, 2, 3]}\n  - {p: [4, 5]}\n", "bad.yaml", "bad.yaml:3", "waypoints[1].p"},
           Bad{"waypoints:\n  - {p: [1, .nan, 3]}\n", "nan.yaml", "nan.yaml:2", "waypoints[0].p"},
           Bad{"speed_limit: -1\nwaypoints:\n  - {p: [1, 2, 3]}\n", "s.yaml", "s.yaml:1", "speed_limit"},
           Bad{"waypoints:\n  - {p: [1, 2, 3], speed: 2}\n", "u.yaml", "u.yaml:2", "waypoints[0].speed"},
           Bad{"name: x\n", "n.yaml", "n.yaml", "waypoints"},
       }) {
    auto bad = tn::planner::parse_mission(c.text, c.file);
    ASSERT_FALSE(bad.ok()) << c.text;
    EXPECT_NE(bad.status().message().find(c.where), std::string::npos) << bad.status().message();
    EXPECT_NE(bad.status().message().find(c.field), std::string::npos) << bad.status().message();
  }

  auto missing = tn::planner::load_mission("/nonexistent/mission.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("/nonexistent/mission.yaml"), std::string::npos);
}

TEST(Mission, TheRepositoryMissionsLoad) {
  for (const char* f : {"maze3.yaml", "straight.yaml"}) {
    const std::string path = std::string(TN_SOURCE_DIR) + "/config/missions/" + f;
    auto m = tn::planner::load_mission(path);
    ASSERT_TRUE(m.ok()) << m.status().message();
    EXPECT_FALSE(m->waypoints.empty());
  }
}

}  // namespace

// The flood's local goal does not fly back for progress it can make ahead: known free space in a
// box around the start (x -3..3 at z 1..2), a low pocket ahead (x 2..4, z 0.3..0.9) joined to it only
// far behind (x -3..-2) and by a low corridor: the pocket is nearer the low waypoint, but reaching
// it means flying 3 m back first. Negative control: without the retreat cost the pocket wins.
TEST(FloodGoalSearch, PrefersProgressAheadToAWayThatFirstGoesBack) {
  tn::map::DualMap maps;
  maps.hrm = tn::map::VoxelGrid(Eigen::Vector3d(-4, -2, 0), Eigen::Vector3d(6, 2, 2.5), 0.1);
  tn::map::VoxelGrid& g = maps.hrm;
  for (std::size_t l = 0; l < g.num_cells(); ++l) g.set(g.unlinear(l), true);  // unknown = occupied
  auto free_box = [&](Eigen::Vector3d lo, Eigen::Vector3d hi) {
    for (std::size_t l = 0; l < g.num_cells(); ++l) {
      const Eigen::Vector3d c = g.to_center(g.unlinear(l));
      if ((c.array() >= lo.array()).all() && (c.array() <= hi.array()).all()) g.set(g.unlinear(l), false);
    }
  };
  free_box({-3, -1, 1.0}, {3, 1, 2.0});      // around the start
  free_box({-3, -1, 0.3}, {-2, 1, 1.0});     // the way down, far behind
  free_box({-3, -0.3, 0.3}, {4, 0.3, 0.8});  // the low corridor to the pocket
  free_box({2, -1, 0.3}, {4, 1, 0.9});       // the pocket ahead, below (a closed layer above it)
  const Eigen::Vector3d start(0, 0, 1.5), waypoint(10, 0, 0.6);
  auto any = [](const Eigen::Vector3d&) { return true; };
  tn::planner::internal::FloodGoalSearch search;
  tn::planner::internal::FloodGoalOptions o;
  const auto ahead = search.find(maps, start, waypoint, o, any);
  ASSERT_TRUE(ahead.has_value());
  EXPECT_GT(ahead->p.z(), 0.95) << ahead->p.transpose();
  EXPECT_GT(ahead->p.x(), 2.0) << ahead->p.transpose();
  o.retreat_weight = 0.0;
  const auto back = search.find(maps, start, waypoint, o, any);
  ASSERT_TRUE(back.has_value());
  EXPECT_LT(back->p.z(), 1.0) << back->p.transpose();
  EXPECT_GT(back->progress_m, ahead->progress_m);
}

namespace {

void expect_same_planning_map(const tn::map::DualMap& a, const tn::map::DualMap& b, const std::string& what) {
  EXPECT_EQ(a.bounds.min, b.bounds.min) << what;
  EXPECT_EQ(a.bounds.max, b.bounds.max) << what;
  EXPECT_TRUE(a.hrm_raw.words() == b.hrm_raw.words()) << what;
  EXPECT_TRUE(a.hrm.words() == b.hrm.words()) << what;
  EXPECT_TRUE(a.lrm_raw.words() == b.lrm_raw.words()) << what;
  EXPECT_TRUE(a.lrm.words() == b.lrm.words()) << what;
  EXPECT_TRUE(a.points.points() == b.points.points())
      << what << ": " << a.points.points().size() << " vs " << b.points.points().size() << " points";
  // The same corridor inputs: box queries return the same points in the same order.
  std::vector<std::uint32_t> qa, qb;
  for (const Vector3d& c : {Vector3d(5, 0, 1.5), Vector3d(2, 1, 1), Vector3d(9, -1, 2.5)}) {
    a.points.box_query(c - Vector3d::Constant(0.6), c + Vector3d::Constant(0.6), qa);
    b.points.box_query(c - Vector3d::Constant(0.6), c + Vector3d::Constant(0.6), qb);
    EXPECT_EQ(qa, qb) << what << " at " << c.transpose();
  }
}

}  // namespace

// The daemon's map path: PlanningMapIngest keeps one planning map up to date from consecutive
// snapshots (new observations, window slides) into a recycled DualMap, and each result is exactly
// planning_map() of that snapshot; snapshots with wrong sizes are refused, counted, and leave the
// map as it was.
TEST(PlanningMapIngest, EqualsPlanningMapAndDropsBadSnapshots) {
  World w;
  auto ingest = tn::planner::PlanningMapIngest::create(w.planner, options());
  ASSERT_TRUE(ingest.ok()) << ingest.status().message();
  tn::map::DualMap out;
  std::size_t incremental = 0, slid = 0;
  const Vector3d centres[] = {{5.5, 0, 1.5}, {5.5, 0, 1.5}, {6.1, 0.2, 1.5}, {6.9, 0.2, 1.4}, {6.9, 0.2, 1.4}};
  for (int k = 0; k < 5; ++k) {
    SCOPED_TRACE(k);
    ASSERT_TRUE(w.map.slide_to(centres[k]).ok());
    if (k > 0)
      for (int j = 0; j < 2; ++j)
        scan(w.map, w.boxes, Vector3d(1 + 1.5 * k, 0.1 * k, 1.5), 40000, 100 + 10 * k + j, tn::s_to_ns(1 + k));
    const tn::map::OccupancySnapshot snap = w.map.snapshot();
    const Vector3d* storage = out.points.points().data();
    const std::size_t capacity = out.points.points().capacity();
    ASSERT_TRUE(ingest->ingest(snap, out).ok());
    if (k > 0 && out.points.points().size() <= capacity) {
      EXPECT_EQ(out.points.points().data(), storage) << "the recycled map's storage is reused";
    }
    incremental += !ingest->last_update().full;
    slid += ingest->last_update().slid;
    auto full = tn::planner::planning_map(snap, w.vehicle, w.planner, options());
    ASSERT_TRUE(full.ok()) << full.status().message();
    expect_same_planning_map(out, *full, "snapshot " + std::to_string(k));
    EXPECT_GT(out.points.points().size(), 1000u);
    EXPECT_GE(out.build_time_s, ingest->last_update().seconds);

    // A message that lost part of its occupied layer: refused and counted, the map untouched, and
    // the next good snapshot (the same one) ingests as before.
    tn::map::OccupancySnapshot bad = snap;
    bad.occupied.pop_back();
    const tn::map::DualMap before = out;
    const std::uint64_t rejected = ingest->rejected();
    EXPECT_FALSE(ingest->ingest(bad, out).ok());
    EXPECT_EQ(ingest->rejected(), rejected + 1);
    expect_same_planning_map(out, before, "after a bad snapshot");
    bad = snap;
    bad.lrm_known.push_back(0);
    EXPECT_FALSE(ingest->ingest(bad, out).ok());
    EXPECT_EQ(ingest->rejected(), rejected + 2);
    ASSERT_TRUE(ingest->ingest(snap, out).ok());
    expect_same_planning_map(out, *full, "again after the bad ones");
  }
  EXPECT_EQ(ingest->ingested(), 10u);
  EXPECT_GE(incremental, 4u);  // everything after the first snapshot
  EXPECT_EQ(slid, 2u);
}

// RecedingPlanner hands back the map a new one replaced (once), for its storage to be reused.
TEST(PlanningMapIngest, ReplacedMapIsHandedBack) {
  World w;
  auto rp = RecedingPlanner::create(w.vehicle, w.planner, options());
  ASSERT_TRUE(rp.ok());
  const auto snap = w.map.snapshot();
  auto a = tn::planner::planning_map(snap, w.vehicle, w.planner, options());
  ASSERT_TRUE(a.ok());
  const std::size_t n = a->points.points().size();
  (*rp)->set_map(std::move(*a), tn::s_to_ns(1.0));
  EXPECT_FALSE((*rp)->take_replaced_map().has_value());  // nothing replaced yet
  auto b = tn::planner::planning_map(snap, w.vehicle, w.planner, options());
  ASSERT_TRUE(b.ok());
  (*rp)->set_map(std::move(*b), tn::s_to_ns(1.1));
  auto back = (*rp)->take_replaced_map();
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->points.points().size(), n);
  EXPECT_FALSE((*rp)->take_replaced_map().has_value());
}
