// End-to-end: the SE(3) optimisation threads a 45°-tilted 0.40 m slot; the R3 (sphere) one cannot.
#include <gtest/gtest.h>

#include "scenes.hpp"
#include "tn/optim/flatness.hpp"

#if __has_include("tn/verify/verify.hpp")
#include "tn/verify/verify.hpp"
#define TN_HAVE_VERIFY 1
#endif

namespace tn::optim {
namespace {

struct DenseCheck {
  double worst_corridor = -1e9;  // max over samples of the ellipsoid-in-polytope violation [m]
  int wall_points_inside = 0;    // wall points strictly inside the body ellipsoid
  double max_tilt_deg = 0.0;
};

DenseCheck dense_check(const test::SlotScene& scene, const OptimProblem& prob, const traj::Trajectory& t) {
  DenseCheck c;
  const auto corr = scene.corridors();
  const std::vector<Eigen::Vector3d> wall = scene.wall_cloud(0.01);
  std::vector<int> piece_corridor;
  for (std::size_t k = 0; k < corr.size(); ++k) {
    const int n =
        prob.pieces_per_corridor.empty() ? OptimOptions{}.default_pieces_per_corridor : prob.pieces_per_corridor[k];
    for (int i = 0; i < n; ++i) piece_corridor.push_back(static_cast<int>(k));
  }
  for (std::size_t i = 0; i < t.size(); ++i) {
    const auto& pc = t.pieces()[i];
    const Polytope poly = normalized(corr[static_cast<std::size_t>(piece_corridor[i])]);
    const int n = 400;
    for (int s = 0; s <= n; ++s) {
      const traj::State st = pc.state(pc.duration * s / n);
      const Eigen::Vector3d zb = (st.a + kGravity * Eigen::Vector3d::UnitZ()).normalized();
      c.worst_corridor = std::max(c.worst_corridor, ellipsoid_violation(poly, st.p, zb, prob.radius, prob.half_height));
      c.max_tilt_deg = std::max(c.max_tilt_deg, std::acos(std::clamp(zb.z(), -1.0, 1.0)) * 180.0 / M_PI);
      if (std::abs(st.p.x()) < 0.4)
        for (const auto& w : wall)
          if (test::ellipsoid_contains(st.p, zb, prob.radius, prob.half_height, w)) ++c.wall_points_inside;
    }
  }
  return c;
}

TEST(Slot, SE3ThreadsTheTiltedSlot) {
  const test::SlotScene scene;
  for (bool free_ends : {false, true}) {
    OptimProblem prob = scene.problem(traj::PieceKind::kSE3);
    prob.free_head_vaj = free_ends;
    prob.free_tail_vaj = free_ends;
    const OptimResult r = optimize(prob);
    ASSERT_TRUE(r.status.ok()) << r.status.to_string();
    SCOPED_TRACE(r.summary.brief());
    std::printf("SE3 (free ends %d): %s\n", free_ends, r.summary.brief().c_str());
    EXPECT_TRUE(r.summary.converged);
    EXPECT_TRUE(r.summary.feasible);
    EXPECT_LE(r.summary.worst_violation, 1e-3);
    ASSERT_EQ(r.traj.size(), 3u);
    for (const auto& p : r.traj.pieces()) EXPECT_EQ(p.kind, traj::PieceKind::kSE3);
    EXPECT_LT((r.traj.position(0.0) - prob.head.p).norm(), 1e-9);
    EXPECT_LT((r.traj.position(r.traj.duration()) - prob.tail.p).norm(), 1e-9);
    const DenseCheck c = dense_check(scene, prob, r.traj);
    EXPECT_LE(c.worst_corridor, 0.0) << "body ellipsoid leaves its corridor";
    EXPECT_EQ(c.wall_points_inside, 0) << "body ellipsoid hits the wall";
    std::printf("  max tilt %.1f deg, dense worst corridor %.4f m\n", c.max_tilt_deg, c.worst_corridor);
    // Dynamic limits on a dense sampling (2 % tolerance as the summary's verdict).
    for (double t = 0; t <= r.traj.duration(); t += 0.002) {
      const traj::State s = r.traj.state(t);
      EXPECT_LE(s.v.norm(), 1.02 * prob.v_max);
      EXPECT_LE(s.a.norm(), 1.02 * prob.a_max);
      EXPECT_LE(s.j.norm(), 1.02 * prob.j_max);
      const double f = (s.a + kGravity * Eigen::Vector3d::UnitZ()).norm();
      EXPECT_LE(f, 1.02 * prob.thrust_max);
      EXPECT_GE(f, 0.98 * prob.thrust_min);
      EXPECT_LE(std::sqrt(body_rate_sq(s.v, s.a, s.j, 0.3).value), 1.02 * prob.body_rate_max);
    }
#ifdef TN_HAVE_VERIFY
    // TODO(optim): call tn::verify::verify against scene.wall_cloud() once its API is settled.
#endif
  }
}

TEST(Slot, SE3NarrowSlotNeedsARoll) {
  // 0.30 m wide: level flight does not fit (support 0.186 m > 0.15 m), the body must roll ≳ 20°.
  test::SlotScene scene;
  scene.half_width = 0.15;
  OptimProblem prob = scene.problem(traj::PieceKind::kSE3);
  prob.pieces_per_corridor = {1, 2, 1};  // two pieces in the gap corridor give room to roll in and out
  const OptimResult r = optimize(prob);
  ASSERT_TRUE(r.status.ok());
  std::printf("SE3 narrow: %s\n", r.summary.brief().c_str());
  EXPECT_TRUE(r.summary.converged);
  const DenseCheck c = dense_check(scene, prob, r.traj);
  EXPECT_LE(c.worst_corridor, 0.0);
  EXPECT_EQ(c.wall_points_inside, 0);
  EXPECT_GT(c.max_tilt_deg, 15.0);
}

TEST(Slot, R3SphereCannotFit) {
  const test::SlotScene scene;
  const OptimProblem prob = scene.problem(traj::PieceKind::kR3);  // corridors shrunk by r = 0.25
  const OptimResult r = optimize(prob);
  ASSERT_TRUE(r.status.ok()) << r.status.to_string();
  std::printf("R3: %s\n", r.summary.brief().c_str());
  EXPECT_FALSE(r.summary.converged);
  EXPECT_FALSE(r.summary.feasible);
  EXPECT_GT(r.summary.worst_violation, 0.01);
  EXPECT_NE(r.summary.stop_reason.find("INFEASIBLE"), std::string::npos);
}

TEST(Slot, R3BentCorridorConverges) {
  const OptimProblem prob = test::bent_corridor_problem();
  const OptimResult r = optimize(prob);
  ASSERT_TRUE(r.status.ok());
  std::printf("R3 bent: %s\n", r.summary.brief().c_str());
  EXPECT_TRUE(r.summary.converged);
  ASSERT_EQ(r.traj.size(), 10u);
  for (std::size_t i = 0; i < r.traj.size(); ++i) {
    const auto& pc = r.traj.pieces()[i];
    for (int s = 0; s <= 200; ++s)
      EXPECT_LE(prob.corridors[i].max_violation(pc.position(pc.duration * s / 200)), 1e-3) << "piece " << i;
  }
}

}  // namespace
}  // namespace tn::optim
