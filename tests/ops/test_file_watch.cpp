// tn::FileWatch (libs/core): the ways a mission file gets changed are each seen once after the
// debounce; other files in the directory are not.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "tn/core/file_watch.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

fs::path fresh_dir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("tn-file-watch-" + tag + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// Polls for up to `timeout_s`; the number of changes reported.
int changes_within(tn::FileWatch& w, double timeout_s) {
  int n = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end) {
    n += w.poll() ? 1 : 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return n;
}

TEST(FileWatch, WriteInPlaceIsOneChangeAfterTheDebounce) {
  const fs::path d = fresh_dir("write");
  const fs::path f = d / "mission.yaml";
  std::ofstream(f) << "a: 1\n";
  auto w = tn::FileWatch::create(f.string(), 0.1);
  ASSERT_TRUE(w.ok()) << w.status().message();
  EXPECT_EQ(changes_within(*w, 0.2), 0);
  const auto t0 = Clock::now();
  {
    std::ofstream out(f);  // truncate + several writes: one change
    out << "a: 2\n";
    out.flush();
    out << "b: 3\n";
  }
  // Not before the debounce has passed since the last event.
  EXPECT_FALSE(w->poll(t0 + std::chrono::milliseconds(20)));
  EXPECT_EQ(changes_within(*w, 0.5), 1);
  EXPECT_GE(w->events(), 2u);
  EXPECT_EQ(w->changes(), 1u);
  fs::remove_all(d);
}

TEST(FileWatch, RenameOverCopyAndMoveAreSeenOtherFilesAreNot) {
  const fs::path d = fresh_dir("rename");
  const fs::path f = d / "mission.yaml";
  std::ofstream(f) << "a: 1\n";
  auto w = tn::FileWatch::create(f.string(), 0.05);
  ASSERT_TRUE(w.ok()) << w.status().message();
  // Another file in the same directory: nothing.
  std::ofstream(d / "other.yaml") << "x: 1\n";
  std::ofstream(d / "mission.yaml.bak") << "x: 1\n";
  EXPECT_EQ(changes_within(*w, 0.3), 0);
  // An editor's write-a-copy-and-rename.
  std::ofstream(d / ".mission.yaml.swp") << "a: 2\n";
  ASSERT_EQ(std::rename((d / ".mission.yaml.swp").c_str(), f.c_str()), 0);
  EXPECT_EQ(changes_within(*w, 0.4), 1);
  // cp onto it.
  fs::copy_file(d / "other.yaml", f, fs::copy_options::overwrite_existing);
  EXPECT_EQ(changes_within(*w, 0.4), 1);
  // mv onto it.
  fs::rename(d / "other.yaml", f);
  EXPECT_EQ(changes_within(*w, 0.4), 1);
  // Deleted and created again: seen (the reload reports the missing file, then the new one).
  fs::remove(f);
  EXPECT_EQ(changes_within(*w, 0.4), 1);
  std::ofstream(f) << "a: 3\n";
  EXPECT_EQ(changes_within(*w, 0.4), 1);
  EXPECT_FALSE(w->lost());
  fs::remove_all(d);
}

TEST(FileWatch, AFileThatDoesNotExistYetIsWatchedAMissingDirectoryIsAnError) {
  const fs::path d = fresh_dir("missing");
  auto w = tn::FileWatch::create((d / "later.yaml").string());
  ASSERT_TRUE(w.ok()) << w.status().message();
  std::ofstream(d / "later.yaml") << "a: 1\n";
  EXPECT_EQ(changes_within(*w, 0.5), 1);
  auto bad = tn::FileWatch::create((d / "no-such-dir" / "m.yaml").string());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("no-such-dir"), std::string::npos) << bad.status().message();
  auto bad2 = tn::FileWatch::create((d / "m.yaml").string(), -1);
  EXPECT_FALSE(bad2.ok());
  fs::remove_all(d);
}

TEST(FileWatch, MovedWatchIsStillValid) {
  const fs::path d = fresh_dir("move");
  auto w = tn::FileWatch::create((d / "m.yaml").string(), 0.02);
  ASSERT_TRUE(w.ok());
  tn::FileWatch moved = std::move(*w);
  std::ofstream(d / "m.yaml") << "a: 1\n";
  EXPECT_EQ(changes_within(moved, 0.3), 1);
  fs::remove_all(d);
}

}  // namespace
