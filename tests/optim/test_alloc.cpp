// The cost/gradient evaluation must not touch the heap after setup (real-time budget).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "scenes.hpp"

namespace {
std::atomic<long> g_allocs{0};
}

// The replacements pair malloc with free; GCC's heuristic cannot see that once new is inlined.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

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
    const long before = g_allocs.load();
    for (int i = 0; i < 20; ++i) {
      x[i % x.size()] += 1e-3;
      opt.cost(x, g);
    }
    EXPECT_EQ(g_allocs.load() - before, 0) << traj::to_string(kind);
  }
}

}  // namespace
}  // namespace tn::optim
