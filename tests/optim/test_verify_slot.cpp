// The SE(3) slot trajectory, checked by the independent verifier (libs/verify) against a point
// cloud of the wall: nothing of the optimiser (corridors, penalties) is used by the check.
#include <gtest/gtest.h>

#include "scenes.hpp"
#include "tn/verify/verify.hpp"

namespace tn::optim {
namespace {

TEST(VerifySlot, VerifierAcceptsTheSE3Trajectory) {
  const test::SlotScene scene;
  for (bool free_ends : {false, true}) {
    OptimProblem prob = scene.problem(traj::PieceKind::kSE3);
    prob.free_head_vaj = prob.free_tail_vaj = free_ends;
    const OptimResult r = optimize(prob);
    ASSERT_TRUE(r.status.ok());
    ASSERT_TRUE(r.summary.converged) << r.summary.brief();
    const map::PointIndex cloud(scene.wall_cloud(0.01), 0.1);
    VehicleConfig vehicle;  // r = 0.25, h = 0.08, v 6, a 20, j 100, thrust 0.5g..3g, 8 rad/s
    verify::VerifierOptions vo;
    // The cloud is sampled at 1 cm (covering radius ≤ 0.75 cm); the optimiser keeps a 2 cm margin.
    vo.safety_margin_m = 0.008;
    const verify::VerifyReport rep = verify::verify(r.traj, cloud, vehicle, vo);
    EXPECT_TRUE(rep.ok) << "free ends " << free_ends << ": " << rep.summary();
    std::printf("verify (free ends %d): %s\n", free_ends, rep.summary().c_str());
  }
}

TEST(VerifySlot, VerifierRejectsTheR3SphereThroughTheSlot) {
  // The R3 optimisation cannot fit; what it returns really does collide with the wall.
  const test::SlotScene scene;
  const OptimResult r = optimize(scene.problem(traj::PieceKind::kR3));
  ASSERT_TRUE(r.status.ok());
  ASSERT_FALSE(r.summary.converged);
  const map::PointIndex cloud(scene.wall_cloud(0.01), 0.1);
  verify::VerifierOptions vo;
  vo.safety_margin_m = 0.008;
  const verify::VerifyReport rep = verify::verify(r.traj, cloud, VehicleConfig{}, vo);
  EXPECT_FALSE(rep.ok);
}

}  // namespace
}  // namespace tn::optim
