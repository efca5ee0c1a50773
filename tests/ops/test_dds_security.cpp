// DDS Security (issue 16, item 1) with real processes: the credentials of scripts/make_certs.sh
// (a CA, one identity per daemon, tn-spy, tn-gcs, signed governance and permissions), the profile
// config/dds/threadneedle-secure.xml, the real daemons, and tests/ops/sec_probe as the other side:
//   * a participant without credentials (the plain production profile) and one whose certificate
//     comes from another CA (make_certs.sh --ca-name "rogue CA", posing as tn-planner) publish
//     tn/control, tn/mission and tn/trajectory and read tn/odometry: no writer of theirs is matched,
//     no odometry reaches them, tn-driver counts 0 commands, tn-planner never logs their mission,
//     tn-tracker receives 0 trajectories — while a legitimate identity, the control, does all that
//     (tn-gcs reads odometry and its mission reaches the planner; tn-planner's identity delivers a
//     trajectory to the tracker);
//   * the spy's identity: `tn spy echo tn/odometry` decodes a sample; its tn/control writer is
//     refused (not created) and the driver receives nothing;
//   * a `tn fly` with security on (every daemon and tn fly's own watcher) reaches the goal.
// Missing credentials give one error naming the file (in this process).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "test_support.hpp"
#include "tn/transport/participant.hpp"

namespace tn::ops {
namespace {

namespace tt = tn::transport;
using itest::ChildProcess;

/// Sets environment variables for the lifetime of the object ("" unsets), restoring them after.
class ScopedEnv {
 public:
  explicit ScopedEnv(const std::map<std::string, std::string>& vars) {
    for (const auto& [k, v] : vars) {
      const char* old = std::getenv(k.c_str());
      saved_.emplace_back(k, old ? std::optional<std::string>(old) : std::nullopt);
      if (v.empty())
        ::unsetenv(k.c_str());
      else
        ::setenv(k.c_str(), v.c_str(), 1);
    }
  }
  ~ScopedEnv() {
    for (const auto& [k, v] : saved_) {
      if (v)
        ::setenv(k.c_str(), v->c_str(), 1);
      else
        ::unsetenv(k.c_str());
    }
  }

 private:
  std::vector<std::pair<std::string, std::optional<std::string>>> saved_;
};

/// An integer field of the last `TAG {...}` line in `text` (-1 if absent).
long long json_int(const std::string& text, const std::string& tag, const std::string& key) {
  const auto at = text.rfind(tag + " {");
  if (at == std::string::npos) return -1;
  const std::string line = text.substr(at, text.find('\n', at) - at);
  std::smatch m;
  if (!std::regex_search(line, m, std::regex("\"" + key + "\": (-?[0-9]+)"))) return -1;
  return std::stoll(m[1]);
}

struct Probe {
  int exit_code = -1;
  std::string out, err;
  bool participant() const { return out.find("\"participant\": true") != std::string::npos; }
  long long odometry() const { return json_int(out, "PROBE", "odometry_samples"); }
  /// matched readers of `topic`'s writer (-1: no writer: refused or not asked for).
  long long matched(const std::string& topic) const {
    const auto at = out.find("\"matched\": {");
    if (at == std::string::npos) return -1;
    const auto end = out.find('}', at);
    const std::string part = out.substr(at, end - at);
    std::smatch m;
    if (!std::regex_search(part, m, std::regex("\"" + topic + "\": ([0-9]+)"))) return -1;
    return std::stoll(m[1]);
  }
  bool created(const std::string& topic) const {
    return out.find("\"" + topic + "\": true") != std::string::npos &&
           out.find("\"created\": {") < out.find("\"" + topic + "\": true");
  }
};

class DdsSecurity : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("tn_ops_security_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    const std::string make = tt::testing::repo_path("scripts/make_certs.sh");
    ASSERT_EQ(std::system((make + " " + (dir_ / "sec").string() + " >/dev/null").c_str()), 0);
    ASSERT_EQ(std::system((make + " " + (dir_ / "rogue").string() + " --ca-name 'rogue CA' >/dev/null").c_str()), 0);
    static int cases = 0;
    domain_ = tt::testing::test_domain(80 + 7 * cases++);
    env_ = std::make_unique<ScopedEnv>(
        std::map<std::string, std::string>{{"TN_DDS_PROFILE", secure_profile()},
                                           {"TN_DDS_SECURITY_DIR", (dir_ / "sec").string()},
                                           {"TN_DDS_DOMAIN", std::to_string(domain_)},
                                           {"TN_DDS_IDENTITY", ""},
                                           {"TN_VEHICLE", tt::testing::repo_path("config/vehicle.yaml")}});
    std::ifstream in(tt::testing::repo_path("config/driver.yaml"));
    std::stringstream ss;
    ss << in.rdbuf();
    std::string text = ss.str();
    const std::string key = "wait_for_first_command: true";
    ASSERT_NE(text.find(key), std::string::npos);
    text.replace(text.find(key), key.size(), "wait_for_first_command: false");
    std::ofstream((dir_ / "driver.yaml").string()) << text;
    std::ofstream((dir_ / "mission.yaml").string()) << "name: sec\nid: 1\nwaypoints:\n  - {p: [4.0, 0.0, 1.5]}\n";
  }
  void TearDown() override {
    for (auto* c : {tracker_.get(), planner_.get(), driver_.get()})
      if (c) {
        if (HasFailure()) std::fprintf(stderr, "---- stderr:\n%s\n", c->err().substr(0, 4000).c_str());
        c->signal(SIGTERM);
        c->wait(15);
      }
    tracker_.reset();
    planner_.reset();
    driver_.reset();
    env_.reset();
    std::error_code ec;
    if (!HasFailure()) std::filesystem::remove_all(dir_, ec);
  }
  static std::string secure_profile() { return tt::testing::repo_path(tt::kSecureProfileFile); }

  std::unique_ptr<ChildProcess> start(const std::string& name, std::vector<std::string> args) {
    auto c = std::make_unique<ChildProcess>(args, (dir_ / (name + ".out")).string(), (dir_ / (name + ".err")).string());
    EXPECT_TRUE(c->started()) << name;
    return c;
  }
  void start_driver() {
    driver_ = start("driver", {TN_DRIVER, "--config", (dir_ / "driver.yaml").string(), "--rate-factor", "0.5"});
  }
  void start_planner() {
    planner_ = start("planner",
                     {TN_PLANNER, "--config", tt::testing::repo_path("config/planner_node.yaml"), "--planner",
                      tt::testing::repo_path("config/planner.yaml"), "--mission", (dir_ / "mission.yaml").string()});
  }
  void start_tracker() {
    tracker_ = start("tracker", {TN_TRACKER, "--config", tt::testing::repo_path("config/tracker.yaml")});
  }
  /// Stops `c` (SIGTERM) and returns its stdout + stderr.
  static std::string stop(std::unique_ptr<ChildProcess>& c) {
    c->signal(SIGTERM);
    EXPECT_TRUE(c->wait(15).has_value());
    std::string s = c->out() + c->err();
    c.reset();
    return s;
  }
  /// Runs sec_probe with `env` on top of the test's (secure) environment ("" unsets). Through
  /// env(1), so that probes can run in parallel threads without touching this process's environment.
  Probe probe(const std::map<std::string, std::string>& env, std::vector<std::string> args, const std::string& name) {
    std::vector<std::string> argv = {"/usr/bin/env"};
    for (const auto& [k, v] : env)  // env(1): options (-u) before assignments
      if (v.empty()) argv.insert(argv.end(), {"-u", k});
    for (const auto& [k, v] : env)
      if (!v.empty()) argv.push_back(k + "=" + v);
    argv.push_back(TN_SEC_PROBE);
    argv.insert(argv.end(), args.begin(), args.end());
    ChildProcess c(argv, (dir_ / (name + ".out")).string(), (dir_ / (name + ".err")).string());
    Probe p;
    const auto code = c.wait(60);
    p.exit_code = code ? *code : -1;
    p.out = c.out();
    p.err = c.err();
    return p;
  }
  std::map<std::string, std::string> plain() const {
    return {{"TN_DDS_PROFILE", tt::testing::repo_path(tt::kDefaultProfileFile)}, {"TN_DDS_SECURITY_DIR", ""}};
  }
  std::map<std::string, std::string> rogue() const {
    return {{"TN_DDS_SECURITY_DIR", (dir_ / "rogue").string()}, {"TN_DDS_IDENTITY", "tn-planner"}};
  }

  std::filesystem::path dir_;
  int domain_ = 0;
  std::unique_ptr<ScopedEnv> env_;
  std::unique_ptr<ChildProcess> driver_, planner_, tracker_;
};

TEST_F(DdsSecurity, MissingCredentialsAreOneErrorNamingTheFile) {
  // The secure profile's QoS is the production profile's (same table as tests/transport).
  ASSERT_TRUE(tt::load_profile_file(secure_profile()).ok());
  tt::testing::expect_profiles_as_configured();
  ScopedEnv e({{"TN_DDS_SECURITY_DIR", (dir_ / "nowhere").string()}});
  tt::ParticipantOptions o;
  o.name = "tn-planner";
  auto p = tt::Participant::create(o);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find((dir_ / "nowhere" / "ca.pem").string()), std::string::npos)
      << p.status().message();
  EXPECT_NE(p.status().message().find("make_certs.sh"), std::string::npos) << p.status().message();
  ScopedEnv e2({{"TN_DDS_SECURITY_DIR", (dir_ / "sec").string()}, {"TN_DDS_IDENTITY", "tn-nobody"}});
  auto q = tt::Participant::create(o);
  ASSERT_FALSE(q.ok());
  EXPECT_NE(q.status().message().find("tn-nobody.pem"), std::string::npos) << q.status().message();
}

TEST_F(DdsSecurity, WithoutValidCredentialsNothingGetsInOrOut) {
  start_driver();
  start_planner();
  std::this_thread::sleep_for(std::chrono::seconds(3));
  ASSERT_TRUE(driver_->running() && planner_->running()) << driver_->err() << planner_->err();
  // The attackers, side by side: no credentials at all, and a certificate from another CA.
  const std::vector<std::string> attack = {"--seconds", "4", "--control", "--trajectory", "4242", "--odometry"};
  Probe a_plain, a_rogue;
  {
    std::thread t([&] {
      auto args = attack;
      args.insert(args.end(), {"--mission", "4242"});
      a_plain = probe(plain(), args, "plain");
    });
    auto args = attack;
    args.insert(args.end(), {"--mission", "4243"});
    a_rogue = probe(rogue(), args, "rogue");
    t.join();
  }
  std::printf("no credentials:      %s", a_plain.out.c_str());
  std::printf("another CA's cert:   %s", a_rogue.out.c_str());
  for (const Probe* p : {&a_plain, &a_rogue}) {
    SCOPED_TRACE(p == &a_plain ? "plain participant" : "certificate from another CA");
    EXPECT_EQ(p->exit_code, 0) << p->err;
    ASSERT_TRUE(p->participant()) << p->out << p->err;
    EXPECT_EQ(p->odometry(), 0) << "tn/odometry reached a participant without valid credentials";
    for (const char* topic : {"tn/control", "tn/mission", "tn/trajectory"})
      EXPECT_LE(p->matched(topic), 0) << topic << " writer matched a reader of the stack: " << p->out;
  }
  // The control: a legitimate identity reads odometry and its mission reaches the planner.
  const Probe gcs =
      probe({{"TN_DDS_IDENTITY", "tn-gcs"}}, {"--seconds", "4", "--mission", "4244", "--odometry"}, "gcs");
  std::printf("tn-gcs (control):    %s", gcs.out.c_str());
  ASSERT_TRUE(gcs.participant()) << gcs.err;
  EXPECT_GT(gcs.odometry(), 0) << "the control identity read no odometry: the check proves nothing";
  EXPECT_GE(gcs.matched("tn/mission"), 1) << gcs.out;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::string planner_log = planner_->err() + planner_->out();
  EXPECT_NE(planner_log.find("new mission 4244 from tn/mission"), std::string::npos)
      << "the control mission did not arrive";
  EXPECT_EQ(planner_log.find("new mission 4242"), std::string::npos) << "the plain participant's mission arrived";
  EXPECT_EQ(planner_log.find("new mission 4243"), std::string::npos) << "the foreign-CA participant's mission arrived";
  // No tracker ran: every command the driver counted came from an attacker.
  const std::string drv = stop(driver_);
  EXPECT_EQ(json_int(drv, "DRIVER", "commands"), 0) << "tn-driver received tn/control from an attacker";
  EXPECT_GT(json_int(drv, "DRIVER", "odometry"), 20);

  // tn/trajectory into a real tracker (odometry and clock from a fresh driver).
  start_driver();
  start_tracker();
  std::this_thread::sleep_for(std::chrono::seconds(3));
  {
    std::thread t([&] { a_plain = probe(plain(), {"--seconds", "3", "--trajectory", "4245"}, "plain2"); });
    a_rogue = probe(rogue(), {"--seconds", "3", "--trajectory", "4246"}, "rogue2");
    t.join();
  }
  std::string trk = stop(tracker_);
  std::printf("tracker after the attackers' trajectories: traj_received %lld, planner heartbeats %lld\n",
              json_int(trk, "TRACKER", "traj_received"), json_int(trk, "TRACKER", "planner_heartbeats"));
  EXPECT_EQ(json_int(trk, "TRACKER", "traj_received"), 0) << "tn-tracker received a trajectory from an attacker";
  EXPECT_GT(json_int(trk, "TRACKER", "planner_heartbeats"), 0) << "the tracker heard no planner: DDS was down";
  // The control: the planner's own identity delivers one.
  start_tracker();
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const Probe legit = probe({{"TN_DDS_IDENTITY", "tn-planner"}}, {"--seconds", "2", "--trajectory", "4247"}, "legit");
  EXPECT_GE(legit.matched("tn/trajectory"), 1) << legit.out << legit.err;
  trk = stop(tracker_);
  EXPECT_GT(json_int(trk, "TRACKER", "traj_received"), 0)
      << "the control trajectory did not arrive: the check proves nothing";
}

TEST_F(DdsSecurity, SpyIdentityEchoesButItsPublicationsAreRefused) {
  start_driver();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  {
    ChildProcess spy({TN_TOOL, "spy", "echo", "tn/odometry", "--count", "1", "--timeout-s", "20"},
                     (dir_ / "spy.out").string(), (dir_ / "spy.err").string());
    const auto code = spy.wait(40);
    ASSERT_TRUE(code.has_value());
    EXPECT_EQ(*code, 0) << spy.err();
    EXPECT_NE(spy.out().find("position:"), std::string::npos) << spy.out() << spy.err();
  }
  const Probe p = probe({{"TN_DDS_IDENTITY", "tn-spy"}},
                        {"--seconds", "3", "--control", "--mission", "4250", "--odometry"}, "spyprobe");
  std::printf("tn-spy identity:     %s", p.out.c_str());
  ASSERT_TRUE(p.participant()) << p.err;
  EXPECT_FALSE(p.created("tn/control")) << "the spy identity may not publish tn/control: " << p.out;
  EXPECT_FALSE(p.created("tn/mission")) << p.out;
  EXPECT_GT(p.odometry(), 0) << "the spy identity may read";
  const std::string drv = stop(driver_);
  EXPECT_EQ(json_int(drv, "DRIVER", "commands"), 0);
}

TEST_F(DdsSecurity, FlightWithSecurityReachesTheGoal) {
  const std::string prefix = (dir_ / "maze").string();
  ASSERT_EQ(
      std::system((std::string(TN_TOOL) + " world maze --walls 1 --seed 3 --out " + prefix + " >/dev/null").c_str()),
      0);
  std::ifstream in(prefix + ".yaml");
  std::string line, goal;
  while (std::getline(in, line))
    if (line.rfind("goal: [", 0) == 0) goal = line.substr(6);
  ASSERT_FALSE(goal.empty());
  std::ofstream((dir_ / "maze_mission.yaml").string())
      << "name: sec-flight\nid: 1\nwaypoints:\n  - {p: " << goal << "}\n";
  ScopedEnv e(std::map<std::string, std::string>{{"TN_DDS_DOMAIN", ""}});  // tn fly picks its own
  ChildProcess fly({TN_TOOL, "fly", "--world", prefix + ".stl", "--mission", (dir_ / "maze_mission.yaml").string(),
                    "--out", (dir_ / "fly").string(), "--timeout-s", "60"},
                   (dir_ / "fly.out").string(), (dir_ / "fly.err").string());
  const auto code = fly.wait(240);
  ASSERT_TRUE(code.has_value()) << "tn fly did not end";
  const std::string out = fly.out();
  EXPECT_NE(out.find("FLY {\"reached\": true, \"contacts\": 0"), std::string::npos)
      << out.substr(out.size() > 3000 ? out.size() - 3000 : 0) << fly.err();
  // Every daemon ran with its own identity (a participant failing security would have exited).
  for (const char* d : {"tn-driver", "tn-mapper", "tn-planner", "tn-tracker"})
    EXPECT_NE(out.find(std::string("\"") + d + "\": 0"), std::string::npos) << d << " did not exit 0";
}

}  // namespace
}  // namespace tn::ops
