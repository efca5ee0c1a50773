// `tn mission send FILE` with a real subscriber process (`tn spy echo tn/mission`) on a
// test-unique shared-memory domain: what arrives is the file's mission; bad files are exit 2 with
// one line naming file:line: field and nothing is published; no subscriber is exit 1.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "../common/temp_files.hpp"
#include "child_process.hpp"
#include "test_support.hpp"
#include "tn/transport/participant.hpp"

namespace tn::ops {
namespace {

namespace tt = tn::transport;
using itest::ChildProcess;

class MissionSend : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tn::test::test_case_dir("tn_ops_mission_");
    domain_ = tt::testing::test_domain(50);
  }
  void TearDown() override {
    if (HasFailure())
      for (auto& [name, c] : children_)
        std::fprintf(stderr, "---- %s stderr:\n%s\n---- stdout:\n%s\n", name.c_str(), c->err().c_str(),
                     c->out().c_str());
    for (auto& [name, c] : children_) c->signal(SIGTERM);  // a SIGKILLed participant leaves /dev/shm files
    for (auto& [name, c] : children_) c->wait(10);
    children_.clear();
    std::error_code ec;
    if (!HasFailure()) std::filesystem::remove_all(dir_, ec);
  }
  std::string write(const std::string& name, const std::string& text) {
    const auto p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  ChildProcess& start(const std::string& name, std::vector<std::string> args) {
    for (const std::string& s : {std::string("--profile"), tt::testing::repo_path(tt::kShmProfileFile),
                                 std::string("--domain"), std::to_string(domain_)})
      args.push_back(s);
    children_.emplace_back(name, std::make_unique<ChildProcess>(args, (dir_ / (name + ".out")).string(),
                                                                (dir_ / (name + ".err")).string()));
    EXPECT_TRUE(children_.back().second->started());
    return *children_.back().second;
  }
  static std::vector<std::string> lines_of(const std::string& s) {
    std::vector<std::string> out;
    std::istringstream in(s);
    for (std::string l; std::getline(in, l);)
      if (!l.empty()) out.push_back(l);
    return out;
  }

  std::filesystem::path dir_;
  int domain_ = 0;
  std::vector<std::pair<std::string, std::unique_ptr<ChildProcess>>> children_;
};

TEST_F(MissionSend, ASubscriberProcessReceivesTheFilesMission) {
  const std::string file = write("m.yaml",
                                 "name: ops\nid: 77\nspeed_limit: 2.5\nwaypoints:\n"
                                 "  - {p: [4.0, 0.0, 1.5]}\n  - {p: [4.0, 2.25, 1.5]}\n  - {p: [-1e-3, 3.0, 0.75]}\n");
  ChildProcess& echo = start("echo", {TN_TOOL, "spy", "echo", "tn/mission", "--count", "1", "--timeout-s", "30"});
  ChildProcess& send = start("send", {TN_TOOL, "mission", "send", file, "--wait-s", "20"});
  const auto send_code = send.wait(40);
  ASSERT_TRUE(send_code.has_value());
  EXPECT_EQ(*send_code, 0) << send.err();
  EXPECT_NE(send.out().find("id 77, 3 waypoints"), std::string::npos) << send.out();
  const auto echo_code = echo.wait(40);
  ASSERT_TRUE(echo_code.has_value());
  ASSERT_EQ(*echo_code, 0);
  const YAML::Node y = YAML::Load(echo.out());
  EXPECT_EQ(y["mission_id"].as<unsigned long long>(), 77u);
  EXPECT_EQ(y["header"]["frame_id"].as<std::string>(), "world");
  EXPECT_GT(y["header"]["stamp_ns"].as<long long>(), 0);
  EXPECT_TRUE(y["has_speed_limit"].as<bool>());
  EXPECT_EQ(y["speed_limit_mps"].as<double>(), 2.5);
  ASSERT_EQ(y["waypoints"].size(), 3u) << echo.out();
  const double want[3][3] = {{4.0, 0.0, 1.5}, {4.0, 2.25, 1.5}, {-1e-3, 3.0, 0.75}};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(y["waypoints"][i]["x"].as<double>(), want[i][0]);
    EXPECT_EQ(y["waypoints"][i]["y"].as<double>(), want[i][1]);
    EXPECT_EQ(y["waypoints"][i]["z"].as<double>(), want[i][2]);
  }
  EXPECT_NE(echo.err().find("reliable transient-local"), std::string::npos) << "state QoS: " << echo.err();
}

TEST_F(MissionSend, BadFilesExitTwoWithFileLineAndField) {
  struct Case {
    std::string name, text, expect;
  };
  const std::vector<Case> cases = {
      {"unknown.yaml", "name: x\nwaypoints:\n  - {p: [1, 2, 3]}\nspeed: 2\n", ".yaml:4: unknown key 'speed'"},
      {"range.yaml", "name: x\nspeed_limit: 50\nwaypoints:\n  - {p: [1, 2, 3]}\n", ".yaml:2: speed_limit = 50"},
      {"nop.yaml", "waypoints:\n  - {p: [1, 2, 3]}\n  - {q: [1, 2, 3]}\n", ".yaml:3: waypoints[1].p is missing"},
      {"nan.yaml", "waypoints:\n  - {p: [1, .nan, 3]}\n", ".yaml:2: waypoints[0].p[1] = .nan"},
      {"short.yaml", "waypoints:\n  - {p: [1, 2]}\n", ".yaml:2: waypoints[0].p must be [x, y, z]"},
      {"empty.yaml", "name: x\nwaypoints: []\n", ".yaml:2: waypoints is empty"},
      {"malformed.yaml", "waypoints:\n  - {p: [1, 2, 3]\n", ".yaml:3: malformed YAML"},
  };
  for (const auto& c : cases) {
    const std::string file = write(c.name, c.text);
    ChildProcess& send = start("send_" + c.name, {TN_TOOL, "mission", "send", file, "--wait-s", "1"});
    const auto code = send.wait(20);
    ASSERT_TRUE(code.has_value()) << c.name;
    EXPECT_EQ(*code, 2) << c.name;
    const auto err = lines_of(send.err());
    ASSERT_EQ(err.size(), 1u) << c.name << ": " << send.err();
    EXPECT_NE(err[0].find(file.substr(0, file.size() - c.name.size())), std::string::npos) << err[0];
    EXPECT_NE(err[0].find(c.expect), std::string::npos) << c.name << ": " << err[0];
    EXPECT_TRUE(send.out().empty()) << c.name << ": nothing sent: " << send.out();
  }
  ChildProcess& missing = start("missing", {TN_TOOL, "mission", "send", (dir_ / "nope.yaml").string()});
  EXPECT_EQ(missing.wait(20).value_or(-1), 2);
  EXPECT_NE(missing.err().find("nope.yaml"), std::string::npos) << missing.err();
}

TEST_F(MissionSend, NoSubscriberIsExitOneNamingTheTopic) {
  const std::string file = write("ok.yaml", "waypoints:\n  - {p: [1, 2, 3]}\n");
  ChildProcess& send = start("send", {TN_TOOL, "mission", "send", file, "--wait-s", "1"});
  EXPECT_EQ(send.wait(20).value_or(-1), 1);
  const auto err = lines_of(send.err());
  ASSERT_EQ(err.size(), 1u) << send.err();
  EXPECT_NE(err[0].find("no subscriber of tn/mission within 1 s"), std::string::npos) << err[0];
}

}  // namespace
}  // namespace tn::ops
