// After warm-up, A* does not allocate: global operator new/delete are counted in this binary.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include "../common/count_allocations.hpp"
#include "tn/search/astar.hpp"

namespace tn::search {
namespace {

map::VoxelGrid cluttered_grid() {
  map::VoxelGrid g(Eigen::Vector3d::Zero(), Eigen::Vector3d(4.0, 3.0, 1.5), 0.08);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> x(0, g.size().x() - 4), y(0, g.size().y() - 4), z(0, g.size().z() - 4);
  for (int k = 0; k < 1500; ++k) {
    const Index3 c(x(rng), y(rng), z(rng));
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int l = 0; l < 3; ++l) g.set(Index3(c.x() + i, c.y() + j, c.z() + l), true);
  }
  g.set(Index3(1, 1, 1), false);
  g.set(Index3(g.size() - Index3(2, 2, 2)), false);
  return g;
}

TEST(AStarAlloc, SecondSearchDoesNotAllocate) {
  const map::VoxelGrid g = cluttered_grid();
  AStar a;
  const IndexBox w = IndexBox::of(g);
  const Index3 s(1, 1, 1), t = g.size() - Index3(2, 2, 2);
  // Warm-up (first use sizes the buffers).
  ASSERT_TRUE(a.start(g, s, t, w).ok());
  ASSERT_TRUE(a.run().found()) << a.message();
  const std::int64_t first_expanded = a.expanded();
  const double first_cost = a.cost();

  tn::test::allocations = 0;
  tn::test::counting = true;
  const Status st = a.start(g, s, t, w);
  StepResult r;
  while ((r = a.step(100)).running()) {
  }
  // A different, shorter query in the same window: still no allocation.
  const Status st2 = a.start(g, Index3(1, 1, 1), Index3(20, 10, 5), w);
  const StepResult r2 = a.run();
  tn::test::counting = false;

  ASSERT_TRUE(st.ok());
  ASSERT_TRUE(st2.ok());
  EXPECT_TRUE(r.found());
  EXPECT_EQ(a.state(), r2.state);
  EXPECT_EQ(tn::test::allocations.load(), 0) << "A* allocated after warm-up";
  // The second identical search reproduces the first.
  ASSERT_TRUE(a.start(g, s, t, w).ok());
  a.run();
  EXPECT_EQ(a.expanded(), first_expanded);
  EXPECT_EQ(a.cost(), first_cost);
  EXPECT_GT(first_expanded, 100);
}

TEST(AStarAlloc, ReserveAvoidsEvenTheFirstAllocation) {
  const map::VoxelGrid g = cluttered_grid();
  AStar a;
  a.reserve(g.num_cells());
  tn::test::allocations = 0;
  tn::test::counting = true;
  const Status st = a.start(g, Index3(1, 1, 1), g.size() - Index3(2, 2, 2), IndexBox::of(g));
  const StepResult r = a.run();
  tn::test::counting = false;
  ASSERT_TRUE(st.ok());
  EXPECT_TRUE(r.found());
  EXPECT_EQ(tn::test::allocations.load(), 0);
}

TEST(AStarAlloc, CounterWorks) {
  tn::test::allocations = 0;
  tn::test::counting = true;
  auto* v = new std::vector<int>(100);
  tn::test::counting = false;
  delete v;
  EXPECT_GE(tn::test::allocations.load(), 2);
}

}  // namespace
}  // namespace tn::search
