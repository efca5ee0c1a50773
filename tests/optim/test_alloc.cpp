// The cost/gradient evaluation must not touch the heap after setup (real-time budget).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "../common/count_allocations.hpp"
#include "scenes.hpp"

namespace tn::optim {
namespace {

TEST(Allocation, CostEvaluationDoesNotAllocate) {
  for (auto kind : {traj::PieceKind::kSE3, traj::PieceKind::kR3}) {
    OptimProblem p = kind == traj::PieceKind::kSE3 ? test::SlotScene().problem(kind) : test::bent_corridor_problem();
    p.free_head_vaj = true;
    p.free_tail_vaj = true;
    TrajectoryOptimizer opt;
    ASSERT_TRUE(opt.setup(p, OptimOptions{}).ok());
    Eigen::VectorXd x = opt.initial_x(), g(opt.dimension());
    opt.cost(x, g);  // first call
    const long before = tn::test::allocations.load();
    for (int i = 0; i < 20; ++i) {
      x[i % x.size()] += 1e-3;
      opt.cost(x, g);
    }
    EXPECT_EQ(tn::test::allocations.load() - before, 0) << traj::to_string(kind);
  }
}

}  // namespace
}  // namespace tn::optim
