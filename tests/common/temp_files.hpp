#pragma once
// Scratch files for tests that write and read back real files: a directory per test binary and
// process (ctest runs binaries side by side) or per running test, and whole-file byte reads and
// writes. Needs gtest.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace tn::test {

/// temp_directory_path()/<prefix><pid>, created on first use.
inline std::string temp_dir(const std::string& prefix) {
  const auto dir = std::filesystem::temp_directory_path() / (prefix + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir.string();
}

/// temp_directory_path()/<prefix><pid>_<name of the running test>, created: one test's own files.
inline std::filesystem::path test_case_dir(const std::string& prefix) {
  const auto dir =
      std::filesystem::temp_directory_path() /
      (prefix + std::to_string(::getpid()) + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::create_directories(dir);
  return dir;
}

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// `bytes` cut at a random length with up to `flips` random bytes overwritten: a damaged file for
/// "a reader never crashes" tests.
template <class Rng>
std::string damaged(std::string bytes, Rng& rng, int flips) {
  bytes.resize(rng() % (bytes.size() + 1));
  for (int k = 0; k < flips && !bytes.empty(); ++k) bytes[rng() % bytes.size()] = static_cast<char>(rng());
  return bytes;
}

}  // namespace tn::test
