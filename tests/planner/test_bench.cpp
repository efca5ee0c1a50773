// Smoke run of `tn bench` on the smallest configuration (one 1-gap maze, every method, one plan
// each): the table's files are written with the expected columns and one row per method, and bad
// input exits 2 with one line. The full bench is not part of CI.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "../common/run_tn.hpp"

namespace {

using tn::test::CliRun;
using tn::test::run_tn;
using tn::test::slurp;

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string l; std::getline(ss, l);)
    if (!l.empty()) out.push_back(l);
  return out;
}

std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string f; std::getline(ss, f, ',');) out.push_back(f);
  return out;
}

TEST(BenchCli, TinyMazeWritesTableFilesWithOneRowPerMethod) {
  const std::string dir = ::testing::TempDir() + "tn_bench_smoke";
  const CliRun r =
      run_tn("bench --suite maze --repeat 1 --maze-walls 1 --maze-seeds 1 --timeout-s 120 --no-plots --out " + dir);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  // Progress: one line per plan.
  for (const char* m : {"mr", "han", "r3"})
    EXPECT_NE(r.out.find(std::string("maze_w1_s100 ") + m + ":"), std::string::npos) << r.out;

  const auto summary = lines(slurp(dir + "/summary.csv"));
  ASSERT_EQ(summary.size(), 4u) << slurp(dir + "/summary.csv");
  EXPECT_EQ(summary[0],
            "suite,method,runs,success,timeouts,tc_median_s,tc_p90_s,fail_tc_median_s,length_m,duration_s,se3_pieces,"
            "map_build_s");
  std::vector<std::string> methods;
  for (std::size_t i = 1; i < summary.size(); ++i) {
    const auto f = fields(summary[i]);
    ASSERT_EQ(f.size(), 12u) << summary[i];
    EXPECT_EQ(f[0], "maze");
    methods.push_back(f[1]);
    EXPECT_EQ(f[2], "1");                     // one plan
    EXPECT_TRUE(f[3] == "0" || f[3] == "1");  // success count
    // t_c is over verified plans only: empty for a method that solved nothing, whose time is
    // fail_tc_median_s instead.
    EXPECT_EQ(f[5].empty(), f[3] == "0") << summary[i];
    EXPECT_EQ(f[7].empty(), f[3] == "1") << summary[i];
    if (f[3] == "1") {
      EXPECT_GT(std::stod(f[5]), 0.0);
      EXPECT_GT(std::stod(f[8]), 3.0);  // the route is ≥ 3 m long
      EXPECT_GT(std::stod(f[9]), 0.0);
    }
  }
  EXPECT_EQ(methods, (std::vector<std::string>{"mr", "han", "r3"}));

  const auto runs = lines(slurp(dir + "/runs.csv"));
  ASSERT_EQ(runs.size(), 4u);
  EXPECT_EQ(runs[0].rfind("suite,case,walls,seed,method,repeat,ok,timeout,planning_time_s,", 0), 0u) << runs[0];

  const auto maze = lines(slurp(dir + "/maze.csv"));
  ASSERT_EQ(maze.size(), 4u);
  EXPECT_EQ(maze[0], "gaps,method,runs,success,timeouts,tc_median_s,tc_p90_s,fail_tc_median_s");
  for (std::size_t i = 1; i < maze.size(); ++i) EXPECT_EQ(fields(maze[i])[0], "1");

  const std::string json = slurp(dir + "/summary.json");
  EXPECT_NE(json.find("\"format\": \"threadneedle.bench/1\""), std::string::npos);
  for (const char* key : {"\"summary\": [", "\"maze\": [", "\"runs\": [", "\"tc_median_s\"", "\"tc_p90_s\"",
                          "\"length_m\"", "\"duration_s\"", "\"se3_pieces\"", "\"success\""})
    EXPECT_NE(json.find(key), std::string::npos) << key;
  std::size_t count = 0;
  for (std::size_t p = json.find("\"suite\": \"maze\", \"method\""); p != std::string::npos;
       p = json.find("\"suite\": \"maze\", \"method\"", p + 1))
    ++count;
  EXPECT_EQ(count, 3u + 3u);  // summary rows + maze rows
  // The R3-only baseline cannot pass a gap narrower than its sphere: an honest failure, shown as
  // "fail" in the table, never as a time.
  EXPECT_EQ(fields(summary[3])[3], "0") << summary[3];
  bool r3_row = false;
  for (const auto& l : lines(r.out)) {
    if (l.rfind("maze    r3 ", 0) != 0) continue;
    r3_row = true;
    EXPECT_NE(l.find("0/1"), std::string::npos) << l;
    EXPECT_NE(l.find("fail"), std::string::npos) << l;
    EXPECT_EQ(l.find(" ms"), std::string::npos) << l;
  }
  EXPECT_TRUE(r3_row) << r.out;
  // Speed-ups only over the queries both solved: mr vs r3 has none in common.
  const auto speed = lines(slurp(dir + "/speedup.csv"));
  ASSERT_EQ(speed.size(), 5u) << slurp(dir + "/speedup.csv");  // han, r3 x (suite, 1 gap)
  EXPECT_EQ(speed[0], "suite,gaps,method,queries,common,mr_tc_median_s,method_tc_median_s,speedup");
  for (std::size_t i = 1; i < speed.size(); ++i) {
    const auto f = fields(speed[i]);
    ASSERT_GE(f.size(), 7u) << speed[i];
    EXPECT_EQ(f[3], "1") << speed[i];
    if (f[2] == "r3") {
      EXPECT_EQ(f[4], "0") << speed[i];
      EXPECT_TRUE(f.size() == 7 || f[7].empty()) << speed[i];  // no ratio without a common success
    }
  }
  EXPECT_NE(r.out.find("none in common"), std::string::npos) << r.out;
  // The picture world's trajectories are kept for the figures.
  for (const char* m : {"mr", "han", "r3"})
    EXPECT_FALSE(slurp(dir + "/traj_maze_" + std::string(m) + ".json").empty()) << m;
}

TEST(BenchCli, BadInputExitsTwoWithOneLine) {
  for (const std::string args : {"bench --suite jungle", "bench --repeat 0", "bench --methods mr,fast",
                                 "bench --timeout-s -1", "bench --maze-walls 11", "bench --frobnicate 1"}) {
    const CliRun r = run_tn(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
  }
}

}  // namespace
