// The daemons' systemd notifications, with a NOTIFY_SOCKET this test owns (an AF_UNIX datagram
// socket; no systemd runs here): each daemon, started as systemd would (NOTIFY_SOCKET and
// WATCHDOG_USEC set), must send READY=1 and then WATCHDOG=1 periodically from its main loop. A
// daemon that prints the startup line containing
//     debug stall hook: SIGUSR2
// blocks its main loop for $TN_DEBUG_STALL_S seconds (3 here) on SIGUSR2: its WATCHDOG=1 must stop
// for at least 2 s and then resume (a stuck loop starves the watchdog). A daemon that does not
// print that line is skipped for the stall part (GTEST_SKIP says why); tn-mapper and tn-planner are
// skipped altogether while they send no READY=1. The daemon under test runs beside a tn-driver
// (its own clock running, wait_for_first_command off) on a test-unique shared-memory domain.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "notify_socket.hpp"
#include "test_support.hpp"
#include "tn/transport/participant.hpp"

namespace tn::ops {
namespace {

namespace tt = tn::transport;
using itest::ChildProcess;

constexpr const char* kStallHookLine = "debug stall hook: SIGUSR2";
constexpr double kStallS = 3.0;

struct DaemonCase {
  const char* name;
  const char* binary;
  std::vector<std::string> args;  // relative config paths are under the source tree
  bool must_notify;               // READY/WATCHDOG are implemented (failure if missing)
  bool needs_driver;              // run a helper tn-driver for the clock and sensors
};

void PrintTo(const DaemonCase& c, std::ostream* os) { *os << c.name; }

class Notify : public ::testing::TestWithParam<DaemonCase> {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("tn_ops_notify_" + std::to_string(::getpid()) + "_" + std::string(GetParam().name));
    std::filesystem::create_directories(dir_);
    domain_ = tt::testing::test_domain(60);
    ::setenv("TN_DDS_PROFILE", tt::testing::repo_path(tt::kShmProfileFile).c_str(), 1);
    ::setenv("TN_DDS_DOMAIN", std::to_string(domain_).c_str(), 1);
    ::setenv("TN_VEHICLE", tt::testing::repo_path("config/vehicle.yaml").c_str(), 1);
    ::setenv("TN_DEBUG_STALL_S", "3", 1);
  }
  void TearDown() override {
    if (HasFailure())
      for (auto* c : {daemon_.get(), driver_.get()})
        if (c) std::fprintf(stderr, "---- stderr:\n%s\n---- stdout:\n%s\n", c->err().c_str(), c->out().c_str());
    for (auto* c : {daemon_.get(), driver_.get()})
      if (c) {
        c->signal(SIGTERM);
        c->wait(15);
      }
    daemon_.reset();
    driver_.reset();
    for (const char* v : {"TN_DDS_PROFILE", "TN_DDS_DOMAIN", "TN_VEHICLE", "TN_DEBUG_STALL_S"}) ::unsetenv(v);
    std::error_code ec;
    if (!HasFailure()) std::filesystem::remove_all(dir_, ec);
  }
  /// A copy of config/driver.yaml whose sim clock runs from the start.
  std::string running_driver_config() {
    std::ifstream in(tt::testing::repo_path("config/driver.yaml"));
    std::stringstream ss;
    ss << in.rdbuf();
    std::string text = ss.str();
    const std::string key = "wait_for_first_command: true";
    const auto at = text.find(key);
    EXPECT_NE(at, std::string::npos) << "config/driver.yaml has no '" << key << "'";
    if (at != std::string::npos) text.replace(at, key.size(), "wait_for_first_command: false");
    const auto p = (dir_ / "driver.yaml").string();
    std::ofstream(p) << text;
    return p;
  }
  std::string output() const { return daemon_ ? daemon_->out() + daemon_->err() : ""; }

  std::filesystem::path dir_;
  int domain_ = 0;
  std::unique_ptr<ChildProcess> daemon_, driver_;
};

TEST_P(Notify, ReadyThenWatchdogWhichStopsWhileTheLoopIsStalled) {
  const DaemonCase& dc = GetParam();
  ASSERT_TRUE(std::filesystem::exists(dc.binary)) << dc.binary;
  std::vector<std::string> args = {dc.binary};
  for (const auto& a : dc.args) args.push_back(a.rfind("config/", 0) == 0 ? tt::testing::repo_path(a) : a);
  if (dc.needs_driver) {
    driver_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{TN_DRIVER, "--config", running_driver_config(), "--rate-factor", "0.5"},
        (dir_ / "driver.out").string(), (dir_ / "driver.err").string());
    ASSERT_TRUE(driver_->started());
  } else if (std::string(dc.name) == "tn-driver") {
    args.insert(args.end(), {"--config", running_driver_config(), "--rate-factor", "0.5"});
  }

  const std::string sock = (dir_ / "notify.sock").string();
  NotifySocket ns(sock);
  ASSERT_TRUE(ns.ok()) << "cannot bind " << sock;
  ::setenv("NOTIFY_SOCKET", sock.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "2000000", 1);
  // No WATCHDOG_PID: the child's pid is not known before the spawn (sd_watchdog_enabled accepts that).
  daemon_ = std::make_unique<ChildProcess>(args, (dir_ / "daemon.out").string(), (dir_ / "daemon.err").string());
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  ASSERT_TRUE(daemon_->started());

  const auto t0 = Clock::now();
  // A daemon that must notify gets 30 s; one that may not yet (no hook line either) 8 s.
  bool ready = false, hook = false;
  while (!(ready = ns.wait_for("READY=1", 0.1))) {
    hook = output().find(kStallHookLine) != std::string::npos;
    const double waited = seconds(Clock::now() - t0);
    if (waited > 30 || (waited > 8 && !dc.must_notify && !hook) || !daemon_->running()) break;
  }
  hook = output().find(kStallHookLine) != std::string::npos;
  if (!ready) {
    ASSERT_TRUE(daemon_->running()) << dc.name << " exited early";
    if (!dc.must_notify && !hook)
      GTEST_SKIP() << dc.name << " sent no READY=1 within 8 s and prints no '" << kStallHookLine
                   << "' line: sd_notify is not implemented in it yet";
    FAIL() << dc.name << " sent no READY=1 within 30 s";
  }
  std::printf("%s: READY=1 after %.2f s\n", dc.name, seconds(ns.times("READY=1").front() - t0));

  // Periodic WATCHDOG=1 after READY, faster than WATCHDOG_USEC / 2.
  const auto ready_at = ns.times("READY=1").front();
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const auto before = ns.times("WATCHDOG=1", ready_at);
  ASSERT_GE(before.size(), 3u) << dc.name << ": WATCHDOG=1 within 3 s of READY=1";
  double max_gap = 0;
  for (std::size_t i = 1; i < before.size(); ++i) max_gap = std::max(max_gap, seconds(before[i] - before[i - 1]));
  std::printf("%s: %zu WATCHDOG=1 in the 3 s after READY, max gap %.3f s\n", dc.name, before.size(), max_gap);
  EXPECT_LT(max_gap, 1.0) << "WATCHDOG_USEC is 2 s: notify at least twice per period";

  const bool hook_now = output().find(kStallHookLine) != std::string::npos;
  if (!hook_now)
    GTEST_SKIP() << dc.name << " prints no '" << kStallHookLine
                 << "' line at startup: the SIGUSR2 stall hook is not implemented, stall part skipped";

  // Stall the main loop: the watchdog must starve for >= 2 s, then come back.
  const auto stall_at = Clock::now();
  daemon_->signal(SIGUSR2);
  const auto resume_deadline =
      stall_at + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(kStallS + 5.0));
  Clock::time_point resumed{};
  // The first WATCHDOG after a silence of at least 2 s is the resumption.
  while (Clock::now() < resume_deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const auto after = ns.times("WATCHDOG=1", stall_at);
    Clock::time_point prev = stall_at;
    for (const auto& t : after) {
      if (seconds(t - prev) >= 2.0) {
        resumed = t;
        break;
      }
      prev = t;
    }
    if (resumed != Clock::time_point{}) break;
  }
  ASSERT_NE(resumed, Clock::time_point{})
      << dc.name << ": no WATCHDOG=1 gap of >= 2 s followed by a resumption within " << kStallS + 5 << " s of SIGUSR2";
  const auto after = ns.times("WATCHDOG=1", stall_at);
  double gap = 0;
  Clock::time_point prev = stall_at;
  for (const auto& t : after) {
    gap = std::max(gap, seconds(t - prev));
    prev = t;
    if (t >= resumed) break;
  }
  std::printf("%s: WATCHDOG=1 silent for %.2f s after SIGUSR2 (stall %.1f s), then resumed\n", dc.name, gap, kStallS);
  EXPECT_GE(gap, 2.0);
  EXPECT_LT(gap, kStallS + 2.0);
  // Resumed for good: more watchdogs in the next second, and the daemon still runs.
  std::this_thread::sleep_for(std::chrono::seconds(1));
  EXPECT_GE(ns.times("WATCHDOG=1", resumed).size(), 2u);
  EXPECT_TRUE(daemon_->running());
}

INSTANTIATE_TEST_SUITE_P(
    Daemons, Notify,
    ::testing::Values(DaemonCase{"tn-driver", TN_DRIVER, {}, true, false},
                      DaemonCase{"tn-tracker", TN_TRACKER, {"--config", "config/tracker.yaml"}, true, true},
                      DaemonCase{"tn-mapper", TN_MAPPER, {"--config", "config/mapper.yaml"}, false, true},
                      DaemonCase{"tn-planner",
                                 TN_PLANNER,
                                 {"--config", "config/planner_node.yaml", "--planner", "config/planner.yaml"},
                                 false,
                                 true}),
    [](const ::testing::TestParamInfo<DaemonCase>& param) {
      std::string n = param.param.name;
      for (char& c : n)
        if (c == '-') c = '_';
      return n;
    });

}  // namespace
}  // namespace tn::ops
