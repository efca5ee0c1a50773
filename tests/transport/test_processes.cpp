// Two real processes: `tn dds recv-trajectory` and `tn dds send-trajectory` (the demo's code path)
// over shared memory on a test-specific domain. What arrived is compared field by field with what
// was sent (both write canonical dumps). Also: receiver timeout, SIGTERM teardown (no
// /dev/shm/fastrtps_port* of the test domain left behind), bad profile files on the command line.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../common/temp_files.hpp"
#include "child_process.hpp"
#include "test_support.hpp"
#include "tn/transport/participant.hpp"

namespace tn::transport {
namespace {

using Clock = std::chrono::steady_clock;

using Child = tn::itest::ChildProcess;  // tests/integration/child_process.hpp

class Processes : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tn::test::test_case_dir("tn_transport_proc_");
    domain_ = std::to_string(testing::test_domain(50));
    profile_ = testing::repo_path(kShmProfileFile);
    ASSERT_TRUE(std::filesystem::exists(TN_TOOL)) << TN_TOOL;
  }
  void TearDown() override {
    std::error_code ec;
    if (!HasFailure()) std::filesystem::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::unique_ptr<Child> tn(const std::string& name, std::vector<std::string> args) {
    args.insert(args.begin(), {TN_TOOL, "dds"});
    return std::make_unique<Child>(args, path(name + ".out"), path(name + ".err"));
  }
  /// /dev/shm port files of this test's domain.
  std::vector<std::string> domain_shm_files() const { return testing::domain_shm_files(std::stoi(domain_)); }

  std::filesystem::path dir_;
  std::string domain_;
  std::string profile_;
};

/// Parses canonical dumps: "sample i" starts a sample, then "key value" lines.
std::vector<std::map<std::string, std::string>> parse_dump(const std::string& text) {
  std::vector<std::map<std::string, std::string>> samples;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("sample ", 0) == 0) {
      samples.emplace_back();
      continue;
    }
    const auto sp = line.find(' ');
    if (samples.empty() || sp == std::string::npos) continue;
    samples.back()[line.substr(0, sp)] = line.substr(sp + 1);
  }
  return samples;
}

TEST_F(Processes, TrajectoriesArriveFieldByFieldAsSent) {
  constexpr int kCount = 5;
  auto recv = tn("recv", {"recv-trajectory", "--count", std::to_string(kCount), "--timeout-s", "30", "--profile",
                          profile_, "--domain", domain_, "--dump", path("recv.dump")});
  ASSERT_TRUE(recv->started());
  auto send =
      tn("send", {"send-trajectory", "--count", std::to_string(kCount), "--interval-ms", "30", "--plan-id", "100",
                  "--wait-s", "20", "--profile", profile_, "--domain", domain_, "--dump", path("send.dump")});
  ASSERT_TRUE(send->started());

  const auto send_rc = send->wait(40);
  const auto recv_rc = recv->wait(40);
  ASSERT_TRUE(send_rc.has_value()) << "sender hung";
  ASSERT_TRUE(recv_rc.has_value()) << "receiver hung";
  EXPECT_EQ(*send_rc, 0) << send->err();
  EXPECT_EQ(*recv_rc, 0) << recv->err() << recv->out();

  const auto sent = parse_dump(Child::slurp(path("send.dump")));
  const auto got = parse_dump(Child::slurp(path("recv.dump")));
  ASSERT_EQ(sent.size(), static_cast<std::size_t>(kCount));
  ASSERT_EQ(got.size(), sent.size());
  for (int i = 0; i < kCount; ++i) {
    SCOPED_TRACE("sample " + std::to_string(i));
    // 10 header fields + 3 pieces × (duration, kind, 24 coefficients).
    EXPECT_EQ(sent[i].size(), 10u + 3u * 26u);
    EXPECT_EQ(sent[i].at("plan_id"), std::to_string(100 + i));
    EXPECT_EQ(sent[i].at("pieces.size"), "3");
    EXPECT_EQ(sent[i].at("pieces[1].kind"), "SE3");
    for (const auto& [key, value] : sent[i]) {
      auto it = got[i].find(key);
      ASSERT_NE(it, got[i].end()) << "missing field " << key;
      EXPECT_EQ(it->second, value) << "field " << key;
    }
    EXPECT_EQ(got[i].size(), sent[i].size());
  }
  // One latency line per sample and the summary.
  const std::string out = recv->out();
  std::size_t lines = 0;
  for (std::size_t p = out.find(", latency "); p != std::string::npos; p = out.find(", latency ", p + 1)) ++lines;
  EXPECT_EQ(lines, static_cast<std::size_t>(kCount)) << out;
  EXPECT_NE(out.find("latency us: min"), std::string::npos) << out;
  EXPECT_NE(out.find("received 5 of 5"), std::string::npos) << out;
  EXPECT_TRUE(domain_shm_files().empty()) << "shared-memory files left behind";
}

TEST_F(Processes, ReceiverTimesOutWithExitCode1) {
  auto recv =
      tn("recv", {"recv-trajectory", "--count", "1", "--timeout-s", "1", "--profile", profile_, "--domain", domain_});
  const auto rc = recv->wait(20);
  ASSERT_TRUE(rc.has_value()) << "receiver ignored its timeout";
  EXPECT_EQ(*rc, 1);
  EXPECT_NE(recv->err().find("timeout"), std::string::npos) << recv->err();
}

TEST_F(Processes, SigtermTearsDownAndReleasesSharedMemory) {
  auto recv =
      tn("recv", {"recv-trajectory", "--count", "1", "--timeout-s", "60", "--profile", profile_, "--domain", domain_});
  // Wait until its participant exists (its port files appear), then stop it.
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (domain_shm_files().empty() && Clock::now() < deadline && !recv->wait(0.0))
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_FALSE(domain_shm_files().empty()) << "receiver never created its participant: " << recv->err();
  recv->signal(SIGTERM);
  const auto rc = recv->wait(20);
  ASSERT_TRUE(rc.has_value()) << "SIGTERM did not stop the receiver";
  EXPECT_EQ(*rc, 1) << "interrupted before its samples arrived: the work failed";
  EXPECT_NE(recv->err().find("interrupted"), std::string::npos) << recv->err();
  EXPECT_TRUE(domain_shm_files().empty()) << "shared-memory files left behind";
}

TEST_F(Processes, BadProfileFilesAreClearErrors) {
  auto missing =
      tn("missing", {"recv-trajectory", "--timeout-s", "1", "--profile", path("nope.xml"), "--domain", domain_});
  ASSERT_TRUE(missing->wait(20).has_value());
  EXPECT_EQ(*missing->wait(0), 1);
  EXPECT_NE(missing->err().find(path("nope.xml")), std::string::npos) << missing->err();

  const std::string broken = path("broken.xml");
  std::ofstream(broken) << "<?xml version=\"1.0\"?>\n<dds><profiles><participant profile_name=\"x\">\n";
  auto bad = tn("broken", {"send-trajectory", "--wait-s", "0", "--profile", broken, "--domain", domain_});
  ASSERT_TRUE(bad->wait(20).has_value());
  EXPECT_EQ(*bad->wait(0), 1);
  EXPECT_NE(bad->err().find(broken), std::string::npos) << bad->err();
  EXPECT_NE(bad->err().find("malformed"), std::string::npos) << bad->err();

  auto usage = tn("usage", {"send-trajectory", "--count", "0"});
  ASSERT_TRUE(usage->wait(20).has_value());
  EXPECT_EQ(*usage->wait(0), 2);
}

}  // namespace
}  // namespace tn::transport
