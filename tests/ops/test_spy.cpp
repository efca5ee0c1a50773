// `tn spy` against real processes over shared-memory DDS on a test-unique domain:
//   - list shows a topic another process publishes, with its type, writer count and QoS;
//   - echo prints a tn_msgs::Trajectory published by this test field for field (exact doubles);
//   - echo decodes tn_test::SpyProbe, a type `tn` is not compiled against (tests/ops/idl), from the
//     TypeObject its writer announces;
//   - hz measures a 50 Hz publisher within ±10 %, with jitter and bandwidth;
//   - a topic nobody publishes ends echo and hz with exit 1 and one line naming it, after the timeout;
//   - through a discovery server (fast-discovery-server on 127.0.0.1, $ROS_DISCOVERY_SERVER), list and hz work.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../common/temp_files.hpp"
#include "child_process.hpp"
#include "probe_values.hpp"
#include "test_support.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/topics.hpp"

namespace tn::ops {
namespace {

namespace tt = tn::transport;
using itest::ChildProcess;

class Spy : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tn::test::test_case_dir("tn_ops_spy_");
    domain_ = tt::testing::test_domain(40);
    profile_ = tt::testing::repo_path(tt::kShmProfileFile);
  }
  void TearDown() override {
    if (HasFailure())
      for (auto& [name, c] : children_)
        std::fprintf(stderr, "---- %s stderr:\n%s\n---- stdout:\n%s\n", name.c_str(), c->err().c_str(),
                     c->out().c_str());
    // SIGTERM, newest first (the discovery server last), waiting for each: a SIGKILLed participant
    // leaves /dev/shm/fastrtps_* behind.
    for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
      it->second->signal(SIGTERM);
      EXPECT_TRUE(it->second->wait(10).has_value()) << it->first << " did not exit within 10 s of SIGTERM";
    }
    children_.clear();
    std::error_code ec;
    if (!HasFailure()) std::filesystem::remove_all(dir_, ec);
  }
  std::vector<std::string> common() const { return {"--profile", profile_, "--domain", std::to_string(domain_)}; }
  ChildProcess& start(const std::string& name, std::vector<std::string> args, bool add_common = true) {
    if (add_common)
      for (auto& s : common()) args.push_back(s);
    children_.emplace_back(name, std::make_unique<ChildProcess>(args, (dir_ / (name + ".out")).string(),
                                                                (dir_ / (name + ".err")).string()));
    EXPECT_TRUE(children_.back().second->started()) << args[0];
    return *children_.back().second;
  }
  ChildProcess& probe(const std::string& topic, double rate_hz, const std::string& qos) {
    return start("probe", {TN_PROBE_PUB, "--topic", topic, "--rate-hz", std::to_string(rate_hz), "--qos", qos});
  }
  /// Runs `tn spy ...` to completion (bounded) and returns its exit code.
  int spy(const std::string& name, std::vector<std::string> args, double timeout_s, ChildProcess** out = nullptr,
          bool add_common = true) {
    args.insert(args.begin(), {TN_TOOL, "spy"});
    ChildProcess& c = start(name, args, add_common);
    if (out) *out = &c;
    auto code = c.wait(timeout_s);
    EXPECT_TRUE(code.has_value()) << name << " still running after " << timeout_s << " s";
    return code.value_or(-1);
  }

  std::filesystem::path dir_;
  int domain_ = 0;
  std::string profile_;
  std::vector<std::pair<std::string, std::unique_ptr<ChildProcess>>> children_;
};

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) out.push_back(l);
  return out;
}

TEST_F(Spy, ListShowsAnotherProcessTopicWithItsTypeAndQos) {
  probe("test/spy_list", 20, "state");
  ChildProcess* c = nullptr;
  ASSERT_EQ(spy("list", {"list", "--wait-s", "3"}, 30, &c), 0);
  const std::string out = c->out();
  std::string line;
  for (const auto& l : lines_of(out))
    if (l.find("test/spy_list") != std::string::npos) line = l;
  ASSERT_FALSE(line.empty()) << out;
  EXPECT_NE(line.find("tn_test::SpyProbe"), std::string::npos) << line;
  EXPECT_NE(line.find(" 1  0 "), std::string::npos) << "one writer, no reader: " << line;
  EXPECT_NE(line.find("reliable transient-local"), std::string::npos) << line;
  EXPECT_NE(out.find("ops-probe-pub"), std::string::npos) << "the participant name: " << out;
}

TEST_F(Spy, EchoPrintsOurTrajectoryFieldForField) {
  tt::ParticipantOptions o;
  o.domain_id = domain_;
  o.profile_file = profile_;
  auto dp = tt::Participant::create(o);
  ASSERT_TRUE(dp) << dp.status().to_string();
  auto pub = tt::Publisher<tn_msgs::Trajectory>::create(*dp, tt::topics::kTrajectory);
  ASSERT_TRUE(pub) << pub.status().to_string();
  tn_msgs::Trajectory m;
  m.header().stamp_ns(1765000000123456789LL);
  m.header().frame_id("world");
  m.plan_id(42);
  m.start_time_ns(-5);
  m.body_radius_m(0.25);
  m.body_half_height_m(0.08);
  m.v_max_mps(6);
  m.a_max_mps2(20);
  m.j_max_mps3(100);
  for (int i = 0; i < 3; ++i) {
    tn_msgs::TrajectoryPiece p;
    p.duration_s(0.7 + i / 7.0);
    p.kind(i == 1 ? tn_msgs::PIECE_KIND_SE3 : tn_msgs::PIECE_KIND_R3);
    for (int k = 0; k < 24; ++k) p.coeffs()[k] = std::pow(-1.1, k) / (i + 1) + 1e-17 * k;
    m.pieces().push_back(p);
  }
  ASSERT_TRUE(pub->publish(m).ok());  // state QoS: a late reader still gets it

  ChildProcess* c = nullptr;
  ASSERT_EQ(spy("echo", {"echo", "tn/trajectory", "--count", "1", "--timeout-s", "20"}, 40, &c), 0);
  const auto docs = YAML::LoadAll(c->out());
  ASSERT_EQ(docs.size(), 1u) << c->out();
  const YAML::Node y = docs[0];
  EXPECT_EQ(y["header"]["stamp_ns"].as<long long>(), 1765000000123456789LL);
  EXPECT_EQ(y["header"]["frame_id"].as<std::string>(), "world");
  EXPECT_EQ(y["plan_id"].as<unsigned long long>(), 42u);
  EXPECT_EQ(y["start_time_ns"].as<long long>(), -5);
  EXPECT_EQ(y["body_radius_m"].as<double>(), 0.25);
  EXPECT_EQ(y["body_half_height_m"].as<double>(), 0.08);
  EXPECT_EQ(y["j_max_mps3"].as<double>(), 100.0);
  ASSERT_EQ(y["pieces"].size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const YAML::Node p = y["pieces"][i];
    EXPECT_EQ(p["duration_s"].as<double>(), 0.7 + i / 7.0);  // shortest round-trip text: exact
    EXPECT_EQ(p["kind"].as<std::string>(), i == 1 ? "PIECE_KIND_SE3" : "PIECE_KIND_R3");
    ASSERT_EQ(p["coeffs"].size(), 24u);
    for (int k = 0; k < 24; ++k) EXPECT_EQ(p["coeffs"][k].as<double>(), m.pieces()[i].coeffs()[k]) << i << "," << k;
  }
  EXPECT_NE(c->err().find("tn_msgs::Trajectory"), std::string::npos) << c->err();
}

TEST_F(Spy, EchoDecodesATypeTnIsNotCompiledAgainst) {
  probe("test/spy_probe", 20, "state");
  ChildProcess* c = nullptr;
  ASSERT_EQ(spy("echo", {"echo", "test/spy_probe", "--count", "3", "--timeout-s", "20"}, 40, &c), 0);
  const auto docs = YAML::LoadAll(c->out());
  ASSERT_EQ(docs.size(), 3u) << c->out();
  std::uint64_t last = 0;
  for (std::size_t d = 0; d < docs.size(); ++d) {
    const YAML::Node y = docs[d];
    const auto seq = y["seq"].as<std::uint64_t>();
    if (d > 0) {
      EXPECT_GT(seq, last) << "samples in order";
    }
    last = seq;
    const ProbeValues v = probe_values(seq);
    EXPECT_EQ(y["raw"].as<int>(), v.raw);
    EXPECT_EQ(y["small"].as<int>(), v.small);
    EXPECT_EQ(y["usmall"].as<int>(), v.usmall);
    EXPECT_EQ(y["counter"].as<int>(), v.counter);
    EXPECT_EQ(y["big"].as<std::uint32_t>(), v.big);
    EXPECT_EQ(y["wide"].as<long long>(), v.wide);
    EXPECT_EQ(y["uwide"].as<unsigned long long>(), v.uwide);
    EXPECT_EQ(static_cast<float>(y["ratio"].as<double>()), v.ratio);
    EXPECT_EQ(y["value"].as<double>(), v.value);
    EXPECT_EQ(y["odd"].as<bool>(), v.odd);
    EXPECT_EQ(y["letter"].as<std::string>(), std::string(1, v.letter));
    EXPECT_EQ(y["label"].as<std::string>(), v.label) << "quotes, newline and tab escaped";
    ASSERT_EQ(y["samples"].size(), 3u);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(y["samples"][i].as<double>(), v.samples[i]);
    ASSERT_EQ(y["history"].size(), v.history.size());
    for (std::size_t i = 0; i < v.history.size(); ++i) EXPECT_EQ(y["history"][i].as<int>(), v.history[i]);
    ASSERT_EQ(y["readings"].size(), v.readings.size()) << "seq " << seq;
    for (std::size_t i = 0; i < v.readings.size(); ++i) EXPECT_EQ(y["readings"][i].as<double>(), v.readings[i]);
  }
  EXPECT_NE(c->err().find("tn_test::SpyProbe"), std::string::npos) << c->err();
}

TEST_F(Spy, HzMeasuresA50HzPublisher) {
  probe("test/spy_hz", 50, "sensor");
  ChildProcess* c = nullptr;
  ASSERT_EQ(spy("hz", {"hz", "test/spy_hz", "--window-s", "2", "--windows", "2", "--timeout-s", "30"}, 45, &c), 0);
  const auto lines = lines_of(c->out());
  ASSERT_EQ(lines.size(), 2u) << c->out();
  const YAML::Node h = YAML::Load(lines.back())["hz"];
  const double rate = h["rate_hz"].as<double>();
  std::printf("tn spy hz: %s\n", lines.back().c_str());
  EXPECT_NEAR(rate, 50.0, 5.0);
  EXPECT_GT(h["samples"].as<int>(), 80);
  EXPECT_GT(h["jitter_ms"].as<double>(), 0.0);
  EXPECT_LT(h["jitter_ms"].as<double>(), 10.0);
  // Bandwidth = rate × serialized size (a sample is 100–200 bytes).
  const double bytes = h["mean_bytes"].as<double>();
  EXPECT_GT(bytes, 80);
  EXPECT_LT(bytes, 300);
  EXPECT_NEAR(h["bandwidth_Bps"].as<double>(), bytes * h["samples"].as<double>() / 2.0, 1.0);
}

TEST_F(Spy, UnknownTopicFailsWithOneLineAfterTheTimeout) {
  for (const std::string sub : {"echo", "hz"}) {
    const auto t0 = std::chrono::steady_clock::now();
    ChildProcess* c = nullptr;
    EXPECT_EQ(spy(sub, {sub, "tn/no_such_topic", "--timeout-s", "2"}, 20, &c), 1) << sub;
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_GE(took, 2.0) << sub;
    EXPECT_LT(took, 8.0) << sub;
    const auto err = lines_of(c->err());
    ASSERT_EQ(err.size(), 1u) << c->err();
    EXPECT_NE(err[0].find("'tn/no_such_topic'"), std::string::npos) << err[0];
    EXPECT_NE(err[0].find("within 2 s"), std::string::npos) << err[0];
    EXPECT_TRUE(c->out().empty()) << c->out();
  }
}

TEST_F(Spy, SeesAPublisherThroughADiscoveryServer) {
  // `fastdds discovery` is a wrapper; its server binary is signalled directly (FASTDDS-NOTES.md).
  const std::string server = "/usr/bin/fast-discovery-server";
  ASSERT_TRUE(std::filesystem::exists(server)) << server << " (package fastdds-tools)";
  const int port = 20000 + static_cast<int>(::getpid() % 20000);
  children_.emplace_back("server",
                         std::make_unique<ChildProcess>(
                             std::vector<std::string>{server, "-i", "0", "-l", "127.0.0.1", "-p", std::to_string(port)},
                             (dir_ / "server.out").string(), (dir_ / "server.err").string()));
  ASSERT_TRUE(children_.back().second->started());
  // The production profile (SHM + UDPv4): the SHM-only one cannot reach a server.
  profile_ = tt::testing::repo_path(tt::kDefaultProfileFile);
  ::setenv("ROS_DISCOVERY_SERVER", ("127.0.0.1:" + std::to_string(port)).c_str(), 1);
  probe("test/spy_ds", 20, "state");
  ChildProcess* c = nullptr;
  const int code = spy("list", {"list", "--wait-s", "4"}, 30, &c);
  ChildProcess* hz = nullptr;
  const int hz_code =
      spy("hz", {"hz", "test/spy_ds", "--window-s", "1", "--windows", "2", "--timeout-s", "20"}, 30, &hz);
  ::unsetenv("ROS_DISCOVERY_SERVER");
  ASSERT_EQ(code, 0);
  EXPECT_NE(c->out().find("test/spy_ds"), std::string::npos) << c->out();
  EXPECT_NE(c->out().find("Server"), std::string::npos) << "the server is a participant: " << c->out();
  ASSERT_EQ(hz_code, 0) << hz->err();
  const auto lines = lines_of(hz->out());
  ASSERT_FALSE(lines.empty());
  EXPECT_NEAR(YAML::Load(lines.back())["hz"]["rate_hz"].as<double>(), 20.0, 2.0) << lines.back();
  // Known: in discovery-server mode Fast DDS 2.9 leaves two SHM port files of the domain
  // (fastrtps_port<7410 + 250 d>, <…+2>) behind even though every process exits cleanly.
}

TEST_F(Spy, BadInputExitsTwoWithOneLine) {
  ChildProcess* c = nullptr;
  EXPECT_EQ(spy("bad1", {"echo"}, 10, &c), 2);
  EXPECT_EQ(lines_of(c->err()).size(), 1u) << c->err();
  EXPECT_EQ(spy("bad2", {"hz", "tn/odometry", "--window-s", "-1"}, 10, &c), 2);
  EXPECT_NE(c->err().find("--window-s"), std::string::npos) << c->err();
  EXPECT_EQ(spy("bad3", {"list", "--profile", "/nonexistent.xml"}, 10, &c, false), 2);
  EXPECT_NE(c->err().find("/nonexistent.xml"), std::string::npos) << c->err();
}

}  // namespace
}  // namespace tn::ops
