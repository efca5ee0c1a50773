// `tn` as a user runs it: the version, `tn help CMD` = `tn CMD --help` for every command, the
// deprecated `fly --timeout` spelling, `tn world --mission-out` writing the mission that
// `tn mission check` and `tn fly --mission` take, and `tn config check` / `tn config show`.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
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

namespace {

std::string repo(const std::string& rel) { return std::string(TN_SOURCE_DIR) + "/" + rel; }

TEST(TnConfig, TheShippedConfigFilesAreValid) {
  for (const char* f :
       {"config/planner.yaml", "config/vehicle.yaml", "config/missions/maze3.yaml", "config/driver.yaml",
        "config/mapper.yaml", "config/tracker.yaml", "config/planner_node.yaml"}) {
    const CliRun r = run_tn("config check " + repo(f));
    EXPECT_EQ(r.code, 0) << f << ": " << r.err;
    EXPECT_NE(r.out.find("valid"), std::string::npos) << f << ": " << r.out;
  }
}

TEST(TnConfig, ABadFileIsBadInputWithOneLineNamingFileLineAndKey) {
  const fs::path dir = fs::path(::testing::TempDir()) / "tn_cli_config";
  fs::create_directories(dir);
  std::ofstream(dir / "planner.yaml") << "optim_se3:\n  lbfgs:\n    max_iterations: 100001\n";
  CliRun r = run_tn("config check " + (dir / "planner.yaml").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("planner.yaml:3: optim_se3.lbfgs.max_iterations = 100001 is outside [1, 100000]"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // A daemon's config, checked by the daemon's own loader.
  {
    std::ifstream in(repo("config/tracker.yaml"));
    std::ofstream out(dir / "tracker.yaml");
    out << in.rdbuf() << "\nbogus_key: 1\n";
  }
  r = run_tn("config check " + (dir / "tracker.yaml").string());
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("bogus_key"), std::string::npos) << r.err;
  std::ofstream(dir / "other.yaml") << "a: 1\n";
  r = run_tn("config check " + (dir / "other.yaml").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--kind"), std::string::npos) << r.err;
  r = run_tn("config check " + (dir / "other.yaml").string() + " --kind planner");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown key 'a'"), std::string::npos) << r.err;
}

TEST(TnConfig, ShowPlannerListsEveryKeyAndIsTheReferenceInDocs) {
  const CliRun r = run_tn("config show planner");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("| `optim_se3.lbfgs.max_iterations` |  | 400 | [1, 100000] | L-BFGS iteration cap |"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("| `search.mode` |"), std::string::npos);
  EXPECT_NE(r.out.find("| `se3_attempts[].pieces` |"), std::string::npos);
  EXPECT_NE(r.out.find("| `verify.safety_margin` | m | 0.04 | [0, 1] |"), std::string::npos);
  const std::string doc = tn::test::slurp(repo("docs/config.md"));
  EXPECT_NE(doc.find(r.out), std::string::npos) << "docs/config.md is not `tn config show planner` (regenerate it)";
  // --from shows a file's values.
  const CliRun f = run_tn("config show planner --from " + repo("config/planner.yaml"));
  ASSERT_EQ(f.code, 0) << f.err;
  EXPECT_NE(f.out, r.out);
}

TEST(TnConfig, ShowMapperAndPlannerNodeAreInTheDocsToo) {
  const std::string doc = tn::test::slurp(repo("docs/config.md"));
  for (const char* kind : {"mapper", "planner_node"}) {
    const CliRun r = run_tn(std::string("config show ") + kind);
    ASSERT_EQ(r.code, 0) << kind << ": " << r.err;
    EXPECT_NE(doc.find(r.out), std::string::npos) << "docs/config.md is not `tn config show " << kind << "`";
    const CliRun f =
        run_tn(std::string("config show ") + kind + " --from " + repo(std::string("config/") + kind + ".yaml"));
    EXPECT_EQ(f.code, 0) << f.err;
  }
  EXPECT_NE(run_tn("config show mapper").out.find("| `publish_rate` | Hz | 10 | [5, 100] |"), std::string::npos);
  EXPECT_NE(run_tn("config show planner_node").out.find("| `plan_deadline_margin` | s | 2 | (0, 600] |"),
            std::string::npos);
  EXPECT_EQ(run_tn("config show tracker").code, 2);
}

TEST_F(WorldMission, TnConfigCheckKnowsAWorldFileAndAMission) {
  CliRun r = run_tn("config check " + (dir_ / "w.yaml").string());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("valid world config"), std::string::npos) << r.out;
  r = run_tn("config check " + (dir_ / "sub" / "m.yaml").string() + " --kind mission");
  EXPECT_EQ(r.code, 0) << r.err;
}

}  // namespace
