// ShutdownFlag: SIGTERM/SIGINT set it and wake wait_for; one per process; handlers restored.
#include <gtest/gtest.h>

#include <csignal>

#include "tn/transport/shutdown.hpp"

namespace tn::transport {
namespace {

TEST(ShutdownFlag, SignalSetsTheFlagAndWakesWaiters) {
  auto flag = ShutdownFlag::install();
  ASSERT_TRUE(flag.ok()) << flag.status().to_string();
  EXPECT_FALSE((*flag)->requested());
  EXPECT_FALSE((*flag)->wait_for(0.01));
  EXPECT_FALSE(ShutdownFlag::install().ok()) << "only one at a time";
  std::raise(SIGTERM);
  EXPECT_TRUE((*flag)->requested());
  EXPECT_EQ((*flag)->signal(), SIGTERM);
  EXPECT_TRUE((*flag)->wait_for(5.0));
  EXPECT_TRUE((*flag)->wait_for(5.0)) << "stays requested";
}

TEST(ShutdownFlag, ReinstallableAndProgrammaticRequest) {
  {
    auto flag = ShutdownFlag::install();
    ASSERT_TRUE(flag.ok());
    EXPECT_FALSE((*flag)->requested()) << "a new flag starts clear";
    (*flag)->request();
    EXPECT_TRUE((*flag)->wait_for(5.0));
    EXPECT_EQ((*flag)->signal(), -1);
  }
  // Handlers are restored: a new flag can be installed and starts clear again.
  auto again = ShutdownFlag::install();
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE((*again)->requested());
}

}  // namespace
}  // namespace tn::transport
