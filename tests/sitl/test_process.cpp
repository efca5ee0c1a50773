// The process supervisor on /bin/sh children: exit codes, output files, stop with a grace period,
// restart (appended output, fresh $TN_DDS_PARTICIPANT_ID), reaping on destruction.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>

#include "tn/sitl/process.hpp"

namespace {

using tn::sitl::Process;
using tn::sitl::ProcessOptions;

/// Output to `log`; the rest as given.
ProcessOptions to(const std::string& log, const std::string& name = "", double grace_s = 0.0,
                  int participant_id = ProcessOptions::kInheritParticipantId) {
  ProcessOptions o;
  o.name = name;
  o.stdout_path = log;
  o.destroy_grace_s = grace_s;
  o.participant_id = participant_id;
  return o;
}

class ProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(::testing::TempDir()) / ("tn_sitl_process_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST_F(ProcessTest, ExitCodeAndSeparateOutputs) {
  Process p({"/bin/sh", "-c", "echo out; echo err >&2; exit 3"}, path("o"), path("e"));
  ASSERT_TRUE(p.started());
  EXPECT_EQ(p.name(), "sh");
  EXPECT_EQ(p.wait(10.0), 3);
  EXPECT_FALSE(p.running());
  EXPECT_EQ(p.out(), "out\n");
  EXPECT_EQ(p.err(), "err\n");
}

TEST_F(ProcessTest, StopEscalatesToSigkill) {
  // Ignores SIGTERM: stop() has to SIGKILL it after the grace period.
  Process p({"/bin/sh", "-c", "trap '' TERM; echo ready; while :; do sleep 0.05; done"}, to(path("log"), "stubborn"));
  ASSERT_TRUE(p.started());
  for (int i = 0; i < 400 && p.out().empty(); ++i) ::usleep(10000);  // the trap is set
  EXPECT_TRUE(p.running());
  EXPECT_EQ(p.stop(0.3), 128 + SIGKILL);
  Process q({"/bin/sleep", "30"}, to(path("q")));
  EXPECT_EQ(q.stop(5.0), 128 + SIGTERM);
}

TEST_F(ProcessTest, RestartAppendsAndSetsTheParticipantId) {
  ::setenv("TN_DDS_PARTICIPANT_ID", "7", 1);
  Process p({"/bin/sh", "-c", "echo id=$TN_DDS_PARTICIPANT_ID"},
            to(path("log"), "tn-x", 0.0, ProcessOptions::kNoParticipantId));
  ASSERT_EQ(p.wait(10.0), 0);
  ASSERT_TRUE(p.restart(42));
  EXPECT_EQ(p.wait(10.0), 0);
  EXPECT_EQ(p.pids().size(), 2u);
  EXPECT_NE(p.pids()[0], p.pids()[1]);
  EXPECT_EQ(p.out(), "id=\n=== tn fly: restarting tn-x (start 2) ===\nid=42\n");
  // The test children inherit the environment as it is.
  Process inherit({"/bin/sh", "-c", "echo id=$TN_DDS_PARTICIPANT_ID"}, path("o"), path("e"));
  EXPECT_EQ(inherit.wait(10.0), 0);
  EXPECT_EQ(inherit.out(), "id=7\n");
  ::unsetenv("TN_DDS_PARTICIPANT_ID");
}

TEST_F(ProcessTest, RestartRefusedWhileRunning) {
  Process p({"/bin/sleep", "30"}, to(path("log")));
  EXPECT_FALSE(p.restart());
  EXPECT_EQ(p.pids().size(), 1u);
}

TEST_F(ProcessTest, DestructionReapsTheChild) {
  pid_t pid = -1;
  {
    Process p({"/bin/sleep", "30"}, to(path("log"), "", 0.5));
    pid = p.pid();
    ASSERT_GT(pid, 0);
  }
  // Reaped: no such child any more.
  errno = 0;
  EXPECT_EQ(::waitpid(pid, nullptr, WNOHANG), -1);
  EXPECT_EQ(errno, ECHILD);
}

TEST_F(ProcessTest, MissingExecutableDoesNotStart) {
  Process p({"/nonexistent/tn-nothing"}, path("o"), path("e"));
  // posix_spawn may report the exec failure as exit 127 of a started child instead.
  if (p.started()) {
    EXPECT_EQ(p.wait(10.0), 127);
  }
}

}  // namespace
