// Multi-resolution search decisions on small synthetic maps built by rasterising obstacle points
// (r = 0.25 → LRM resolution 0.25 m, h = 0.08 → HRM resolution 0.08 m, both inflated by one cell).
#include <gtest/gtest.h>

#include <set>

#include "../common/options_yaml.hpp"
#include "tn/search/mr_search.hpp"

namespace tn::search {
// Readable gtest output for the enums.
void PrintTo(Winner w, std::ostream* os) { *os << to_string(w); }
void PrintTo(Outcome o, std::ostream* os) { *os << to_string(o); }
void PrintTo(FailReason r, std::ostream* os) { *os << to_string(r); }
void PrintTo(SearchMode m, std::ostream* os) { *os << to_string(m); }

namespace {

using map::VoxelGrid;
using Points = std::vector<Eigen::Vector3d>;

constexpr double kR = 0.25, kH = 0.08;

struct Maps {
  VoxelGrid lrm, hrm;
};

Maps rasterise(const Points& pts, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  VoxelGrid l(lo, hi, kR), h(lo, hi, kH);
  for (const auto& p : pts) {
    l.set(p, true);
    h.set(p, true);
  }
  return {l.inflated(1), h.inflated(1)};
}

// A wall x ∈ [2.0, 2.1] spanning y ∈ [0, wall_y_max], z ∈ [0, 2], with a rectangular slot
// y ∈ (1.8, 1.8 + width), z ∈ (0.6, 1.4) (narrow side `width`, long side 0.8 m).
Points wall_with_slot(double width, double wall_y_max = 4.0) {
  Points pts;
  const double step = 0.02;
  const double y0 = 2.0 - width / 2, y1 = 2.0 + width / 2, z0 = 0.6, z1 = 1.4;
  for (int i = 0; i <= 5; ++i)
    for (int j = 0; j * step <= wall_y_max + 1e-9; ++j)
      for (int k = 0; k <= 100; ++k) {
        const Eigen::Vector3d p(2.0 + i * step, j * step, k * step);
        const bool in_slot = p.y() > y0 + 1e-9 && p.y() < y1 - 1e-9 && p.z() > z0 + 1e-9 && p.z() < z1 - 1e-9;
        if (!in_slot) pts.push_back(p);
      }
  return pts;
}

const Eigen::Vector3d kStart(1.0, 2.0, 1.0), kGoal(3.0, 2.0, 1.0);
const Eigen::Vector3d kLo(0, 0, 0), kHi(4, 4, 2);

SearchOptions opts(SearchMode mode) {
  SearchOptions o;
  o.mode = mode;
  o.wall_cap_s = 30;  // safety net only; never reached in these tests
  return o;
}

void expect_path_free(const std::vector<Eigen::Vector3d>& path, const VoxelGrid& g) {
  ASSERT_GE(path.size(), 2u);
  for (const auto& p : path) EXPECT_FALSE(g.occupied(p)) << p.transpose();
  EXPECT_TRUE(g.to_index(path.front()) == g.to_index(kStart));
  EXPECT_TRUE(g.to_index(path.back()) == g.to_index(kGoal));
}

class MrSearchModes : public ::testing::TestWithParam<SearchMode> {};

TEST_P(MrSearchModes, SlotOf40cmOnlyTheHighResolutionSearchPasses) {
  const Maps m = rasterise(wall_with_slot(0.40), kLo, kHi);
  MrSearch s(opts(GetParam()));
  auto d = s.search(m.hrm, m.lrm, kStart, kGoal);
  ASSERT_TRUE(d.ok()) << d.status().to_string();
  EXPECT_EQ(d->winner, Winner::kHRS) << d->reason;
  // The LRS cannot pass: it is either suspended (the HRS got through first) or already exhausted.
  EXPECT_TRUE(d->lrs.outcome == Outcome::kSuspended ||
              (d->lrs.outcome == Outcome::kFailed && d->lrs.reason == FailReason::kExhausted))
      << to_string(d->lrs.outcome);
  EXPECT_EQ(d->hrs.outcome, Outcome::kFound);
  expect_path_free(d->path, m.hrm);
  // The path goes through the slot.
  bool through = false;
  for (const auto& p : d->path) through |= std::abs(p.x() - 2.05) < 0.05 && std::abs(p.y() - 2.0) < 0.2;
  EXPECT_TRUE(through);
  EXPECT_GT(d->cost_m, 1.9);
  // Waking the LRS cannot find a detour: it fails by exhaustion, with the reason.
  const auto w = s.wake_lrs();
  EXPECT_FALSE(w.ok());
  EXPECT_EQ(w.status().code(), ErrorCode::kFailed);
  EXPECT_NE(w.status().message().find("exhausted"), std::string::npos) << w.status().message();
  EXPECT_FALSE(s.lrs_resumable());
  EXPECT_EQ(s.lrs_report().outcome, Outcome::kFailed);
}

TEST_P(MrSearchModes, SlotNarrowerThan2hBothFailWithReasons) {
  const Maps m = rasterise(wall_with_slot(0.12), kLo, kHi);
  MrSearch s(opts(GetParam()));
  auto d = s.search(m.hrm, m.lrm, kStart, kGoal);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->winner, Winner::kNone);
  EXPECT_TRUE(d->path.empty());
  EXPECT_EQ(d->lrs.outcome, Outcome::kFailed);
  EXPECT_EQ(d->hrs.outcome, Outcome::kFailed);
  EXPECT_NE(d->reason.find("LRS"), std::string::npos) << d->reason;
  EXPECT_NE(d->reason.find("HRS"), std::string::npos) << d->reason;
  EXPECT_NE(d->reason.find("exhausted"), std::string::npos) << d->reason;
}

TEST_P(MrSearchModes, FailedSearchCannotWin) {
  // Open space, but the HRS has a tiny budget: it fails, the LRS continues and wins.
  const Maps m = rasterise({}, kLo, kHi);
  SearchOptions o = opts(GetParam());
  o.hrs_max_expansions = 3;
  MrSearch s(o);
  auto d = s.search(m.hrm, m.lrm, kStart, kGoal);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->winner, Winner::kLRS);
  if (GetParam() == SearchMode::kInterleaved) {
    EXPECT_EQ(d->hrs.outcome, Outcome::kFailed);
    EXPECT_EQ(d->hrs.reason, FailReason::kBudgetExceeded);
  } else {  // parallel: the LRS may even finish before the HRS uses up its 3 expansions
    EXPECT_TRUE(d->hrs.outcome == Outcome::kFailed || d->hrs.outcome == Outcome::kCancelled);
  }
  expect_path_free(d->path, m.lrm);
  // Both budgets tiny: none, with both reasons.
  o.lrs_max_expansions = 2;
  ASSERT_TRUE(s.set_options(o).ok());
  d = s.search(m.hrm, m.lrm, kStart, kGoal);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->winner, Winner::kNone);
  EXPECT_NE(d->reason.find("budget"), std::string::npos) << d->reason;
}

TEST_P(MrSearchModes, OpenSpaceGivesAPathAndTheLoserIsStopped) {
  const Maps m = rasterise({}, kLo, kHi);
  MrSearch s(opts(GetParam()));
  for (int rep = 0; rep < 20; ++rep) {  // also exercises reuse of the worker threads
    auto d = s.search(m.hrm, m.lrm, kStart, kGoal);
    ASSERT_TRUE(d.ok());
    if (GetParam() == SearchMode::kInterleaved) {
      // Deterministic: the LRS needs 9 expansions, the HRS 26.
      ASSERT_EQ(d->winner, Winner::kLRS);
      EXPECT_EQ(d->lrs.expanded, 9);
      EXPECT_EQ(d->hrs.outcome, Outcome::kCancelled);
    }
    // Parallel: whoever reached the goal first in wall time; the loser is stopped (or had also
    // finished in the same instant).
    ASSERT_NE(d->winner, Winner::kNone);
    if (d->winner == Winner::kLRS) {
      expect_path_free(d->path, m.lrm);
      EXPECT_TRUE(d->hrs.outcome == Outcome::kCancelled || d->hrs.outcome == Outcome::kFound);
      EXPECT_NEAR(d->cost_m, 2.0, 1e-9);
    } else {
      expect_path_free(d->path, m.hrm);
      EXPECT_TRUE(d->lrs.outcome == Outcome::kSuspended || d->lrs.outcome == Outcome::kFound);
      auto w = s.wake_lrs();
      ASSERT_TRUE(w.ok());
      expect_path_free(*w, m.lrm);
    }
  }
}

// A wall with the 0.4 m slot and, far to the side, an opening the LRS can use: the HRS wins
// through the slot while the LRS is still detouring; it is suspended and woken later.
struct DetourScene {
  Maps m = rasterise(wall_with_slot(0.40, 4.9), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(4, 6, 2));
};

void check_wake_equals_uninterrupted(const DetourScene& sc, MrSearch& s, std::vector<Index3>& lrs_log) {
  const std::size_t before_wake = lrs_log.size();
  EXPECT_TRUE(s.lrs_resumable());
  auto w = s.wake_lrs();
  ASSERT_TRUE(w.ok()) << w.status().to_string();
  expect_path_free(*w, sc.m.lrm);
  EXPECT_GT(lrs_log.size(), before_wake);
  // The uninterrupted reference run of the same LRS.
  AStar ref;
  std::vector<Index3> ref_log;
  ref.set_expansion_log(&ref_log);
  ASSERT_TRUE(ref.start(sc.m.lrm, sc.m.lrm.to_index(kStart), sc.m.lrm.to_index(kGoal),
                        MrSearch::window_for(sc.m.lrm, kStart, kGoal, s.options().window_margin_m),
                        SearchBudget{s.options().lrs_max_expansions})
                  .ok());
  ASSERT_TRUE(ref.run().found());
  EXPECT_EQ(lrs_log, ref_log) << "the woken LRS must expand exactly the uninterrupted run's nodes, in order";
  std::set<std::size_t> seen;
  for (const Index3& c : lrs_log) EXPECT_TRUE(seen.insert(sc.m.lrm.linear(c)).second) << "expanded twice";
  EXPECT_EQ(s.lrs().expanded(), ref.expanded());
  EXPECT_EQ(s.lrs().cost(), ref.cost());
  EXPECT_EQ(*w, ref.path_points());
  EXPECT_EQ(s.lrs_report().outcome, Outcome::kFound);
  EXPECT_FALSE(s.lrs_resumable());
}

TEST_P(MrSearchModes, SuspendedLrsWokenLaterExpandsExactlyTheUninterruptedNodes) {
  DetourScene sc;
  SearchOptions o = opts(GetParam());
  o.window_margin_m = 4.5;
  o.batch_expansions = 16;
  MrSearch s(o);
  std::vector<Index3> lrs_log, hrs_log;
  s.set_expansion_logs(&lrs_log, &hrs_log);
  auto d = s.search(sc.m.hrm, sc.m.lrm, kStart, kGoal);
  ASSERT_TRUE(d.ok());
  ASSERT_NE(d->winner, Winner::kNone);
  if (GetParam() == SearchMode::kInterleaved) {
    ASSERT_EQ(d->winner, Winner::kHRS);
    EXPECT_EQ(d->lrs.outcome, Outcome::kSuspended);
    EXPECT_LT(d->hrs.expanded, d->lrs.expanded + o.batch_expansions);
  }
  if (d->winner == Winner::kHRS) {
    EXPECT_EQ(static_cast<std::int64_t>(lrs_log.size()), d->lrs.expanded);
    check_wake_equals_uninterrupted(sc, s, lrs_log);
  } else {  // parallel, the LRS got there first: its path is the uninterrupted one
    EXPECT_EQ(d->path, s.lrs().path_points());
    EXPECT_EQ(d->hrs.outcome == Outcome::kCancelled || d->hrs.outcome == Outcome::kFound, true);
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, MrSearchModes, ::testing::Values(SearchMode::kInterleaved, SearchMode::kParallel),
                         [](const auto& param_info) { return std::string(to_string(param_info.param)); });

TEST(MrSearchInterleaved, DecisionDoesNotDependOnTheBatchSize) {
  DetourScene sc;
  std::int64_t hrs_expanded = -1;
  for (int batch : {1, 3, 16, 100, 4096}) {
    SearchOptions o = opts(SearchMode::kInterleaved);
    o.window_margin_m = 4.5;
    o.batch_expansions = batch;
    MrSearch s(o);
    auto d = s.search(sc.m.hrm, sc.m.lrm, kStart, kGoal);
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d->winner, Winner::kHRS) << "batch " << batch;
    if (hrs_expanded < 0) hrs_expanded = d->hrs.expanded;
    EXPECT_EQ(d->hrs.expanded, hrs_expanded);
  }
}

TEST(MrSearchInterleaved, ExpansionWeightsModelPerExpansionCost) {
  // If an HRS expansion were 100× as expensive as an LRS one, the LRS detour would finish first.
  DetourScene sc;
  SearchOptions o = opts(SearchMode::kInterleaved);
  o.window_margin_m = 4.5;
  MrSearch s(o);
  auto d = s.search(sc.m.hrm, sc.m.lrm, kStart, kGoal);
  ASSERT_TRUE(d.ok());
  ASSERT_EQ(d->winner, Winner::kHRS);
  const std::int64_t e_h = d->hrs.expanded;
  ASSERT_TRUE(s.wake_lrs().ok());
  const std::int64_t e_l = s.lrs().expanded();
  ASSERT_GT(e_l, e_h);
  o.hrs_expansion_weight = 2.0 * static_cast<double>(e_l) / static_cast<double>(e_h);
  ASSERT_TRUE(s.set_options(o).ok());
  d = s.search(sc.m.hrm, sc.m.lrm, kStart, kGoal);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->winner, Winner::kLRS);
  EXPECT_EQ(d->lrs.expanded, e_l);
  EXPECT_EQ(d->hrs.outcome, Outcome::kCancelled);
}

TEST(MrSearch, PerCallThreadsGiveTheSameForcedDecisions) {
  const Maps m = rasterise(wall_with_slot(0.40), kLo, kHi);
  SearchOptions o = opts(SearchMode::kParallel);
  o.persistent_workers = false;
  MrSearch s(o);
  for (int rep = 0; rep < 5; ++rep) {
    auto d = s.search(m.hrm, m.lrm, kStart, kGoal);
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d->winner, Winner::kHRS);
  }
}

TEST(MrSearch, BadInputAndNothingToWake) {
  MrSearch s;
  EXPECT_EQ(s.wake_lrs().status().code(), ErrorCode::kFailed);
  const Maps m = rasterise({}, kLo, kHi);
  EXPECT_EQ(s.search(VoxelGrid{}, m.lrm, kStart, kGoal).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(s.search(m.hrm, m.lrm, Eigen::Vector3d(NAN, 0, 0), kGoal).status().code(), ErrorCode::kInvalidArgument);
  // Far outside the maps: the window does not meet the grid.
  auto d = s.search(m.hrm, m.lrm, Eigen::Vector3d(50, 50, 50), Eigen::Vector3d(60, 50, 50));
  EXPECT_EQ(d.status().code(), ErrorCode::kInvalidArgument);
  // A start inside an obstacle: both fail with "start blocked".
  const Maps w = rasterise(wall_with_slot(0.4), kLo, kHi);
  d = s.search(w.hrm, w.lrm, Eigen::Vector3d(2.05, 0.5, 0.5), kGoal);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->winner, Winner::kNone);
  EXPECT_EQ(d->lrs.reason, FailReason::kStartBlocked);
  EXPECT_EQ(d->hrs.reason, FailReason::kStartBlocked);
  SearchOptions bad;
  bad.batch_expansions = 0;
  EXPECT_FALSE(s.set_options(bad).ok());
}

TEST(SearchOptions, LoadsYamlWithBounds) {
  const auto o = tn::test::load_yaml<SearchOptions>(
      "lrs_max_expansions: 1000\nhrs_max_expansions: 50000\nwindow_margin: 0.5\nbatch_expansions: 64\n"
      "mode: interleaved\nwall_cap: 0.2\nhrs_expansion_weight: 1.5\npersistent_workers: false\n",
      "search.yaml");
  EXPECT_EQ(o.lrs_max_expansions, 1000);
  EXPECT_EQ(o.hrs_max_expansions, 50000);
  EXPECT_EQ(o.window_margin_m, 0.5);
  EXPECT_EQ(o.batch_expansions, 64);
  EXPECT_EQ(o.mode, SearchMode::kInterleaved);
  EXPECT_EQ(o.wall_cap_s, 0.2);
  EXPECT_EQ(o.hrs_expansion_weight, 1.5);
  EXPECT_FALSE(o.persistent_workers);

  for (const char* bad : {"mode: fast\n", "wall_cap: -1\n", "batch_expansions: 0\n", "lrs_max_expansions: 1.5\n",
                          "window_margin: 1000\n"}) {
    const Status st = tn::test::load_yaml_status<SearchOptions>(bad, "search.yaml");
    EXPECT_FALSE(st.ok()) << bad;
    EXPECT_NE(st.message().find("search.yaml"), std::string::npos) << st.message();
  }
  const Status unknown = tn::test::load_yaml_status<SearchOptions>("wall_cap: 0.5\nbogus: 1\n", "search.yaml");
  EXPECT_NE(unknown.message().find("bogus"), std::string::npos) << unknown.message();
}

}  // namespace
}  // namespace tn::search
