#include "test_support.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace tn::transport::testing {

std::vector<std::string> domain_shm_files(int domain) {
  std::vector<std::string> out;
  const int base = 7400 + 250 * domain;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) {
    const std::string n = e.path().filename().string();
    const auto pos = n.find("fastrtps_port");
    if (pos == std::string::npos) continue;
    const int port = std::atoi(n.c_str() + pos + 13);
    if (port >= base && port < base + 250) out.push_back(n);
  }
  return out;
}

int test_domain(int offset) {
  // Start from the pid so parallel test processes spread out, then skip domains in use.
  constexpr int kFirst = 100, kCount = 130;  // 100..229 (UDP port mapping ends at 232)
  const int start = static_cast<int>((static_cast<long>(::getpid()) * 7 + offset) % kCount);
  for (int i = 0; i < kCount; ++i) {
    const int d = kFirst + (start + i) % kCount;
    if (domain_shm_files(d).empty()) return d;
  }
  return kFirst + start;
}

std::string repo_path(const std::string& relative) { return std::string(TN_SOURCE_DIR) + "/" + relative; }

std::string write_temp_file(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / ("tn_transport_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

QosSummary expected_qos(QosClass qos) {
  QosSummary s;
  switch (qos) {
    case QosClass::kState:
      s = {true, true, false, 1};
      break;
    case QosClass::kSensor:
      s = {false, false, false, 8};
      break;
    case QosClass::kCommand:
      s = {false, false, false, 1};
      break;
    case QosClass::kEvent:
      s = {true, false, false, 32};
      break;
  }
  return s;
}

void expect_profiles_as_configured() {
  for (QosClass c : kQosClasses) {
    SCOPED_TRACE(to_string(c));
    const QosSummary want = expected_qos(c);
    for (bool writer : {true, false}) {
      SCOPED_TRACE(writer ? "writer" : "reader");
      auto got = writer ? writer_profile_qos(c) : reader_profile_qos(c);
      ASSERT_TRUE(got.ok()) << got.status().to_string();
      EXPECT_EQ(got->reliable, want.reliable);
      EXPECT_EQ(got->transient_local, want.transient_local);
      EXPECT_EQ(got->keep_all, want.keep_all);
      EXPECT_EQ(got->history_depth, want.history_depth);
      if (writer && want.reliable) {
        EXPECT_DOUBLE_EQ(got->heartbeat_period_s, 0.1);
      }
    }
  }
}

}  // namespace tn::transport::testing
