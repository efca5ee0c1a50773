// tn::node: the fatal line's exit code, config paths found as the daemons find them, the stall hook
// blocking exactly once per SIGUSR2.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>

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
