// `tn` as a user runs it: the version, `tn help CMD` = `tn CMD --help` for every command, the
// deprecated `fly --timeout` spelling, and `tn world --mission-out` writing the mission that
// `tn mission check` and `tn fly --mission` take.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "../common/run_tn.hpp"
#include "tn/map/world.hpp"
#include "tn/planner/receding.hpp"

namespace {

namespace fs = std::filesystem;
using tn::test::CliRun;
using tn::test::run_tn;

/// The command names `tn help` lists (the lines "  NAME  summary" after "commands:").
std::vector<std::string> listed_commands() {
  const CliRun r = run_tn("help");
  EXPECT_EQ(r.code, 0) << r.err;
  std::vector<std::string> names;
  std::stringstream ss(r.out);
  bool in_list = false;
  for (std::string line; std::getline(ss, line);) {
    if (line == "commands:") {
      in_list = true;
      continue;
    }
    if (!in_list) continue;
    if (line.empty()) break;
    std::stringstream ls(line);
    std::string name;
    ls >> name;
    names.push_back(name);
  }
  return names;
}

TEST(TnCli, VersionIsTheProjectVersion) {
  const CliRun r = run_tn("--version");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(std::regex_match(r.out, std::regex("tn [0-9]+\\.[0-9]+\\.[0-9]+\n"))) << r.out;
  EXPECT_EQ(run_tn("-V").out, r.out);
}

TEST(TnCli, HelpCmdIsCmdHelpForEveryCommand) {
  const std::vector<std::string> names = listed_commands();
  ASSERT_GE(names.size(), 8u) << "tn help lists the commands";
  const std::string general = run_tn("help").out;
  for (const std::string& name : names) {
    const CliRun a = run_tn("help " + name), b = run_tn(name + " --help");
    EXPECT_EQ(a.code, 0) << name << ": " << a.err;
    EXPECT_EQ(b.code, 0) << name << ": " << b.err;
    EXPECT_EQ(a.out, b.out) << name;
    EXPECT_NE(a.out, general) << "`tn help " << name << "` printed the general list";
    EXPECT_NE(a.out.find("usage: tn " + name), std::string::npos) << name << ":\n" << a.out;
  }
}

TEST(TnCli, HelpOfAnUnknownCommandIsBadInput) {
  const CliRun r = run_tn("help nosuch");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown command 'nosuch'"), std::string::npos) << r.err;
}

class WorldMission : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::path(::testing::TempDir()) / "tn_cli_world";
    fs::remove_all(dir_);
    const CliRun r = run_tn("world maze --walls 2 --seed 4 --out " + (dir_ / "w").string() + " --mission-out " +
                            (dir_ / "sub" / "m.yaml").string());
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static fs::path dir_;
};
fs::path WorldMission::dir_;

TEST_F(WorldMission, TheMissionFliesToTheWorldsGoal) {
  auto info = tn::map::load_world_info((dir_ / "w.yaml").string());
  ASSERT_TRUE(info.ok()) << info.status().message();
  auto mission = tn::planner::load_mission((dir_ / "sub" / "m.yaml").string());
  ASSERT_TRUE(mission.ok()) << mission.status().message();
  EXPECT_EQ(mission->name, "maze2-seed4");
  ASSERT_EQ(mission->waypoints.size(), 1u);
  EXPECT_LT((mission->waypoints[0] - info->goal).norm(), 1e-6);
  const CliRun check = run_tn("mission check " + (dir_ / "sub" / "m.yaml").string());
  EXPECT_EQ(check.code, 0) << check.err;
}

TEST_F(WorldMission, FlyTakesTimeoutSAndTheOldSpellingWithAWarning) {
  const std::string files =
      " --world " + (dir_ / "w.stl").string() + " --mission " + (dir_ / "sub" / "m.yaml").string();
  // A bad value stops `tn fly` before any daemon starts; the message names the one spelling.
  const CliRun now = run_tn("fly" + files + " --timeout-s 0");
  EXPECT_EQ(now.code, 2);
  EXPECT_NE(now.err.find("--timeout-s and --gap-band must be > 0"), std::string::npos) << now.err;
  EXPECT_EQ(now.err.find("deprecated"), std::string::npos) << now.err;
  const CliRun old = run_tn("fly" + files + " --timeout 0");
  EXPECT_EQ(old.code, 2);
  EXPECT_NE(old.err.find("tn fly: --timeout is deprecated, use --timeout-s"), std::string::npos) << old.err;
  EXPECT_NE(old.err.find("--timeout-s and --gap-band must be > 0"), std::string::npos) << old.err;
  const CliRun bad = run_tn("fly" + files + " --timeout=abc");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--timeout-s = 'abc' is not a number"), std::string::npos) << bad.err;
}

}  // namespace
