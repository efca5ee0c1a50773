// A*: optimality against a brute-force Dijkstra, determinism, stepwise resume, failure reasons.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <queue>
#include <random>
#include <set>

#include "tn/search/astar.hpp"

namespace tn::search {
namespace {

using map::VoxelGrid;

VoxelGrid random_grid(std::mt19937& rng, double density, Index3* dims_out = nullptr) {
  std::uniform_int_distribution<int> dim(2, 9);
  const Index3 d(dim(rng), dim(rng), std::uniform_int_distribution<int>(1, 6)(rng));
  VoxelGrid g(Eigen::Vector3d::Zero(), d.cast<double>() * 0.1, 0.1);
  std::bernoulli_distribution occ(density);
  for (int z = 0; z < d.z(); ++z)
    for (int y = 0; y < d.y(); ++y)
      for (int x = 0; x < d.x(); ++x)
        if (occ(rng)) g.set(Index3(x, y, z), true);
  if (dims_out) *dims_out = d;
  return g;
}

// Brute-force Dijkstra inside `w` with `step(m)` the cost of the move m; `inf` where t is unreachable.
template <class Cost, class Step>
Cost dijkstra_with(const VoxelGrid& g, const Index3& s, const Index3& t, const IndexBox& w, Step step) {
  constexpr Cost kInf = std::numeric_limits<Cost>::has_infinity ? std::numeric_limits<Cost>::infinity()
                                                                : std::numeric_limits<Cost>::max();
  std::vector<Cost> dist(g.num_cells(), kInf);
  using Item = std::pair<Cost, std::size_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
  dist[g.linear(s)] = 0;
  q.push({0, g.linear(s)});
  while (!q.empty()) {
    auto [d, l] = q.top();
    q.pop();
    if (d != dist[l]) continue;
    const Index3 c = g.unlinear(l);
    for (const Index3& m : neighbour_moves()) {
      const Index3 n = c + m;
      if (!w.contains(n) || g.occupied(n)) continue;
      const Cost nd = d + step(m);
      if (nd < dist[g.linear(n)]) {
        dist[g.linear(n)] = nd;
        q.push({nd, g.linear(n)});
      }
    }
  }
  return dist[g.linear(t)];
}

// With the same fixed-point 26-connected costs as AStar; -1 where unreachable.
std::int64_t dijkstra(const VoxelGrid& g, const Index3& s, const Index3& t, const IndexBox& w) {
  if (!w.contains(s) || !w.contains(t) || g.occupied(s) || g.occupied(t)) return -1;
  const std::int64_t d =
      dijkstra_with<std::int64_t>(g, s, t, w, [](const Index3& m) { return AStar::kStepCost[m.cwiseAbs().sum() - 1]; });
  return d == std::numeric_limits<std::int64_t>::max() ? -1 : d;
}

// The same with real-valued costs (1, sqrt 2, sqrt 3), in cell edges.
double dijkstra_real(const VoxelGrid& g, const Index3& s, const Index3& t, const IndexBox& w) {
  return dijkstra_with<double>(g, s, t, w,
                               [](const Index3& m) { return std::sqrt(static_cast<double>(m.cwiseAbs().sum())); });
}

Index3 random_cell(std::mt19937& rng, const Index3& d) {
  return Index3(std::uniform_int_distribution<int>(0, d.x() - 1)(rng),
                std::uniform_int_distribution<int>(0, d.y() - 1)(rng),
                std::uniform_int_distribution<int>(0, d.z() - 1)(rng));
}

void check_path(const AStar& a, const VoxelGrid& g, const Index3& s, const Index3& t, const IndexBox& w) {
  const auto& p = a.path();
  ASSERT_FALSE(p.empty());
  EXPECT_EQ(p.front(), s);
  EXPECT_EQ(p.back(), t);
  std::int64_t cost = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_TRUE(w.contains(p[i]));
    EXPECT_FALSE(g.occupied(p[i]));
    if (i > 0) {
      const Index3 m = p[i] - p[i - 1];
      ASSERT_LE(m.cwiseAbs().maxCoeff(), 1);
      ASSERT_GE(m.cwiseAbs().sum(), 1);
      cost += AStar::kStepCost[m.cwiseAbs().sum() - 1];
    }
  }
  EXPECT_EQ(cost, a.cost_units());
  ASSERT_EQ(a.path_points().size(), p.size());
  EXPECT_TRUE(a.path_points().front().isApprox(g.to_center(s)));
}

TEST(AStar, OctileHeuristicIsExactInFreeSpace) {
  VoxelGrid g(Eigen::Vector3d::Zero(), Eigen::Vector3d(1.2, 1.0, 0.8), 0.1);
  AStar a;
  std::mt19937 rng(7);
  for (int k = 0; k < 50; ++k) {
    const Index3 s = random_cell(rng, g.size()), t = random_cell(rng, g.size());
    ASSERT_TRUE(a.start(g, s, t, IndexBox::of(g)).ok());
    ASSERT_TRUE(a.run().found());
    EXPECT_EQ(a.cost_units(), AStar::octile_units(s, t));
    // With an exact heuristic and ties broken toward larger g, only the path is expanded.
    EXPECT_EQ(a.expanded(), static_cast<std::int64_t>(a.path().size()));
  }
}

TEST(AStar, CostEqualsBruteForceDijkstraOnRandomGrids) {
  std::mt19937 rng(12345);
  AStar a;
  int found = 0, unreachable = 0;
  for (int trial = 0; trial < 400; ++trial) {
    Index3 d;
    const VoxelGrid g = random_grid(rng, 0.1 + 0.3 * (trial % 4) / 3.0, &d);
    const Index3 s = random_cell(rng, d), t = random_cell(rng, d);
    IndexBox w = IndexBox::of(g);
    if (trial % 3 == 0) w = IndexBox::around(s, t, trial % 2);  // a restricted window
    ASSERT_TRUE(a.start(g, s, t, w).ok());
    const StepResult r = a.run();
    const std::int64_t ref = dijkstra(g, s, t, w.clipped_to(g));
    if (ref < 0) {
      ASSERT_TRUE(r.failed()) << "trial " << trial;
      ++unreachable;
      continue;
    }
    ASSERT_TRUE(r.found()) << "trial " << trial << ": " << a.message();
    ++found;
    EXPECT_EQ(a.cost_units(), ref) << "trial " << trial;
    EXPECT_NEAR(a.cost(), dijkstra_real(g, s, t, w.clipped_to(g)) * g.resolution(), 1e-8) << "trial " << trial;
    check_path(a, g, s, t, w.clipped_to(g));
  }
  EXPECT_GT(found, 100);
  EXPECT_GT(unreachable, 10);
}

TEST(AStar, NeverExpandsACellTwiceAndIsDeterministic) {
  std::mt19937 rng(99);
  for (int trial = 0; trial < 50; ++trial) {
    Index3 d;
    const VoxelGrid g = random_grid(rng, 0.25, &d);
    const Index3 s = random_cell(rng, d), t = random_cell(rng, d);
    std::vector<Index3> log1, log2;
    AStar a, b;
    a.set_expansion_log(&log1);
    b.set_expansion_log(&log2);
    ASSERT_TRUE(a.start(g, s, t, IndexBox::of(g)).ok());
    ASSERT_TRUE(b.start(g, s, t, IndexBox::of(g)).ok());
    a.run();
    // b runs in steps of 1..3 expansions: same order as one uninterrupted run.
    int k = 0;
    while (b.step(1 + (k++ % 3)).running()) {
    }
    EXPECT_EQ(log1, log2);
    EXPECT_EQ(a.state(), b.state());
    EXPECT_EQ(a.path(), b.path());
    std::set<std::size_t> seen;
    for (const Index3& c : log1) EXPECT_TRUE(seen.insert(g.linear(c)).second) << "expanded twice";
    EXPECT_EQ(static_cast<std::int64_t>(log1.size()), a.expanded());
  }
}

TEST(AStar, FailureReasons) {
  VoxelGrid g(Eigen::Vector3d::Zero(), Eigen::Vector3d(1.0, 1.0, 0.5), 0.1);
  // A full wall at x = 5.
  for (int z = 0; z < 5; ++z)
    for (int y = 0; y < 10; ++y) g.set(Index3(5, y, z), true);
  AStar a;
  ASSERT_TRUE(a.start(g, Index3(1, 1, 1), Index3(8, 8, 2), IndexBox::of(g)).ok());
  StepResult r = a.run();
  EXPECT_TRUE(r.failed());
  EXPECT_EQ(r.reason, FailReason::kExhausted);
  EXPECT_EQ(a.expanded(), 5 * 10 * 5);  // the whole reachable half, once each
  EXPECT_NE(a.message().find("exhausted"), std::string::npos);

  ASSERT_TRUE(a.start(g, Index3(5, 1, 1), Index3(8, 8, 2), IndexBox::of(g)).ok());
  EXPECT_EQ(a.step(10).reason, FailReason::kStartBlocked);
  ASSERT_TRUE(a.start(g, Index3(1, 1, 1), Index3(5, 8, 2), IndexBox::of(g)).ok());
  EXPECT_EQ(a.step(10).reason, FailReason::kGoalBlocked);
  // Goal outside the window counts as blocked.
  ASSERT_TRUE(a.start(g, Index3(1, 1, 1), Index3(3, 3, 1), IndexBox{Index3(0, 0, 0), Index3(2, 2, 2)}).ok());
  EXPECT_EQ(a.step(10).reason, FailReason::kGoalBlocked);

  g.clear();
  ASSERT_TRUE(a.start(g, Index3(0, 0, 0), Index3(9, 9, 4), IndexBox::of(g), SearchBudget{5}).ok());
  r = a.run();
  EXPECT_EQ(r.reason, FailReason::kBudgetExceeded);
  EXPECT_EQ(a.expanded(), 5);
  EXPECT_TRUE(a.path().empty());
  EXPECT_TRUE(std::isinf(a.cost()));

  // Start == goal: a one-cell path of cost 0.
  ASSERT_TRUE(a.start(g, Index3(2, 2, 2), Index3(2, 2, 2), IndexBox::of(g)).ok());
  EXPECT_TRUE(a.run().found());
  EXPECT_EQ(a.path().size(), 1u);
  EXPECT_EQ(a.cost(), 0.0);
}

TEST(AStar, RejectsBadInput) {
  VoxelGrid g(Eigen::Vector3d::Zero(), Eigen::Vector3d(1.0, 1.0, 0.5), 0.1);
  AStar a;
  EXPECT_EQ(a.start(VoxelGrid{}, Index3(0, 0, 0), Index3(1, 1, 1), IndexBox::of(g)).code(),
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(a.start(g, Index3(0, 0, 0), Index3(1, 1, 1), IndexBox{Index3(20, 20, 20), Index3(30, 30, 30)}).code(),
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(a.start(g, Index3(0, 0, 0), Index3(1, 1, 1), IndexBox::of(g), SearchBudget{0}).code(),
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(a.state(), SearchState::kIdle);
  EXPECT_EQ(a.step(5).state, SearchState::kIdle);
}

TEST(AStar, WindowRestrictsTheSearch) {
  // A wall with a gap outside the window: unreachable in the window, reachable in the grid.
  VoxelGrid g(Eigen::Vector3d::Zero(), Eigen::Vector3d(2.0, 2.0, 0.1), 0.1);
  for (int y = 0; y < 18; ++y) g.set(Index3(10, y, 0), true);
  AStar a;
  ASSERT_TRUE(
      a.start(g, Index3(5, 5, 0), Index3(15, 5, 0), IndexBox::around(Index3(5, 5, 0), Index3(15, 5, 0), 5)).ok());
  EXPECT_EQ(a.run().reason, FailReason::kExhausted);
  ASSERT_TRUE(a.start(g, Index3(5, 5, 0), Index3(15, 5, 0), IndexBox::of(g)).ok());
  ASSERT_TRUE(a.run().found());
  for (const Index3& c : a.path()) EXPECT_FALSE(g.occupied(c));
}

}  // namespace
}  // namespace tn::search
