// tn::node: the fatal line's exit code, config paths found as the daemons find them, the stall hook
// blocking exactly once per SIGUSR2.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tn/node/app.hpp"
#include "tn/node/daemon.hpp"

namespace {

namespace fs = std::filesystem;

TEST(Node, FailReturnsItsCode) {
  EXPECT_EQ(tn::node::fail("tn-test", 2, tn::InvalidArgument("x.yaml:3: bad")), 2);
  EXPECT_EQ(tn::node::fail("tn-test", 1, tn::Status(tn::ErrorCode::kFailed, "no")), 1);
}

TEST(Node, ResolvePathPrefersAnExistingPathThenTheRepositorysFile) {
  const fs::path here = fs::path(::testing::TempDir()) / "tn_node_here.yaml";
  std::ofstream(here) << "a: 1\n";
  EXPECT_EQ(tn::node::resolve_path(here.string()), here.string());
  // A path relative to the repository (the tests run in the build tree, below it).
  const std::string v = tn::node::resolve_path("config/vehicle.yaml");
  EXPECT_TRUE(fs::exists(v)) << v;
  EXPECT_EQ(fs::canonical(v), fs::canonical(fs::path(TN_SOURCE_DIR) / "config/vehicle.yaml"));
  EXPECT_EQ(tn::node::resolve_path("config/no_such_file.yaml"), "config/no_such_file.yaml");
  EXPECT_EQ(tn::node::resolve_path(""), "");
}

TEST(Node, TheStallHookBlocksOncePerSignal) {
  ::setenv("TN_DEBUG_STALL_S", "0.2", 1);
  tn::node::install_stall_hook();
  EXPECT_FALSE(tn::node::maybe_stall("tn-test"));  // no signal yet
  ASSERT_EQ(::kill(::getpid(), SIGUSR2), 0);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(tn::node::maybe_stall("tn-test"));
  EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.19);
  EXPECT_FALSE(tn::node::maybe_stall("tn-test"));  // once
}

}  // namespace

namespace {

// The application object: arguments, --help, the config file with unknown keys rejected.
int parse(tn::node::App& app, std::vector<std::string> argv) {
  std::vector<char*> p;
  for (auto& a : argv) p.push_back(a.data());
  const auto rc = app.parse(static_cast<int>(p.size()), p.data());
  return rc ? *rc : -1;  // -1: go on
}

tn::node::AppSpec spec() { return {"tn-test", "usage: tn-test\n", "config/vehicle.yaml", {"log-level"}, {}}; }

TEST(NodeApp, HelpExitsZeroAndBadArgumentsTwo) {
  tn::node::App help(spec());
  EXPECT_EQ(parse(help, {"tn-test", "--help"}), 0);
  tn::node::App unknown(spec());
  EXPECT_EQ(parse(unknown, {"tn-test", "--no-such-flag"}), 2);
  tn::node::App positional(spec());
  EXPECT_EQ(parse(positional, {"tn-test", "stray"}), 2);
  tn::node::App level(spec());
  EXPECT_EQ(parse(level, {"tn-test", "--log-level", "loud"}), 2);
  tn::node::App ok(spec());
  EXPECT_EQ(parse(ok, {"tn-test", "--log-level", "info"}), -1);
  EXPECT_FALSE(ok.check_only());
}

TEST(NodeApp, LoadsTheConfigAndRejectsKeysItDidNotRead) {
  const fs::path file = fs::path(::testing::TempDir()) / "tn_node_app.yaml";
  std::ofstream(file) << "a: 1\nb: 2\n";
  tn::node::App app(spec());
  ASSERT_EQ(parse(app, {"tn-test", "--config", file.string(), "--check-config"}), -1);
  EXPECT_TRUE(app.check_only());
  EXPECT_EQ(app.config_path(), file.string());
  double a = 0;
  const tn::Status s =
      app.load_config([&](const tn::ConfigNode& n) { return n.get("a", a, tn::Range::Closed(0, 9), ""); });
  EXPECT_EQ(a, 1);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("'b'"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("tn_node_app.yaml"), std::string::npos) << s.message();
}

TEST(NodeApp, PeriodGateIsDueFirstThenEveryPeriodAndWhenTimeGoesBack) {
  tn::PeriodGate g(100);
  EXPECT_TRUE(g.due(1000));
  EXPECT_FALSE(g.due(1050));
  EXPECT_TRUE(g.due(1100));
  EXPECT_TRUE(g.due(10));  // a new simulation
}

}  // namespace
