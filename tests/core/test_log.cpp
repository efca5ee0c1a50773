// tn::log under journald: syslog priority prefixes exactly when $JOURNAL_STREAM names stderr.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tn/core/log.hpp"
#include "tn/core/log_journal.hpp"

namespace tn::log {
namespace {

/// Runs `body` with stderr redirected into a fresh file and $JOURNAL_STREAM set by `journal_env`
/// (given the file's "<dev>:<ino>"); returns the file's lines.
template <typename Env, typename Body>
std::vector<std::string> capture(Env journal_env, Body body) {
  const auto path = std::filesystem::temp_directory_path() / ("tn_log_test_" + std::to_string(::getpid()));
  std::FILE* f = std::fopen(path.c_str(), "w");
  EXPECT_NE(f, nullptr);
  struct stat st {};
  EXPECT_EQ(::fstat(::fileno(f), &st), 0);
  std::fflush(stderr);
  const int saved = ::dup(2);
  ::dup2(::fileno(f), 2);
  const std::string env = journal_env(std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino));
  if (env.empty())
    ::unsetenv("JOURNAL_STREAM");
  else
    ::setenv("JOURNAL_STREAM", env.c_str(), 1);
  redetect_journal_stream();
  body();
  std::fflush(stderr);
  ::dup2(saved, 2);
  ::close(saved);
  std::fclose(f);
  ::unsetenv("JOURNAL_STREAM");
  redetect_journal_stream();
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  std::filesystem::remove(path);
  return lines;
}

void log_every_level() {
  set_name("tn-test");
  const Level before = level();
  set_level(Level::kDebug);
  debug("a debug line");
  info("an info line");
  warn("a warning");
  error("an error\nits second line");
  write_plain(Level::kError, "tn-test: config.yaml:3: bad");
  set_level(before);
}

TEST(LogJournal, PrioritiesAreSyslogs) {
  EXPECT_EQ(syslog_priority(Level::kDebug), 7);
  EXPECT_EQ(syslog_priority(Level::kInfo), 6);
  EXPECT_EQ(syslog_priority(Level::kWarn), 4);
  EXPECT_EQ(syslog_priority(Level::kError), 3);
}

TEST(LogJournal, PrefixesWhenJournalStreamIsStderr) {
  const auto lines = capture([](const std::string& devino) { return devino; }, log_every_level);
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines[0].rfind("<7>[tn-test] D ", 0), 0u) << lines[0];
  EXPECT_NE(lines[0].find("a debug line"), std::string::npos);
  EXPECT_EQ(lines[1].rfind("<6>[tn-test] I ", 0), 0u) << lines[1];
  EXPECT_EQ(lines[2].rfind("<4>[tn-test] W ", 0), 0u) << lines[2];
  EXPECT_EQ(lines[3].rfind("<3>[tn-test] E ", 0), 0u) << lines[3];
  EXPECT_EQ(lines[4], "<3>its second line") << "every line of a message carries its priority";
  EXPECT_EQ(lines[5], "<3>tn-test: config.yaml:3: bad");
}

TEST(LogJournal, NoPrefixWithoutJournalStream) {
  const auto lines = capture([](const std::string&) { return std::string(); }, log_every_level);
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines[1].rfind("[tn-test] I ", 0), 0u) << lines[1];
  EXPECT_EQ(lines[4], "its second line");
  EXPECT_EQ(lines[5], "tn-test: config.yaml:3: bad");
  for (const auto& l : lines) EXPECT_NE(l[0], '<') << l;
}

TEST(LogJournal, NoPrefixWhenStderrIsNotTheJournalStream) {
  // Inherited from a parent whose stderr was the journal, but ours was redirected (other inode),
  // or a malformed value.
  for (auto env :
       {+[](const std::string& d) { return d + "1"; }, +[](const std::string&) { return std::string("1:2"); },
        +[](const std::string& d) { return d + "x"; }, +[](const std::string&) { return std::string("junk"); }}) {
    const auto lines = capture(env, log_every_level);
    ASSERT_EQ(lines.size(), 6u);
    for (const auto& l : lines) EXPECT_NE(l[0], '<') << l;
  }
}

}  // namespace
}  // namespace tn::log
