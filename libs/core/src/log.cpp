#include "tn/core/log.hpp"

#include <sys/stat.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>

#include "tn/core/clock.hpp"
#include "tn/core/log_journal.hpp"

namespace tn::log {
namespace {
std::mutex& mu() {
  static std::mutex m;
  return m;
}
std::string& name() {
  static std::string n = "tn";
  return n;
}
Level initial_level() {
  if (const char* env = std::getenv("TN_LOG_LEVEL")) {
    auto l = parse_level(env);
    if (l) return *l;
  }
  return Level::kInfo;
}
std::atomic<int>& lvl() {
  static std::atomic<int> l{static_cast<int>(initial_level())};
  return l;
}
const TimeNs kStart = SteadyClock().now();

/// $JOURNAL_STREAM ("<dev>:<ino>", decimal) names stderr's file (systemd.exec(5)).
bool stderr_is_journal() {
  const char* env = std::getenv("JOURNAL_STREAM");
  if (env == nullptr || *env == '\0') return false;
  unsigned long long dev = 0, ino = 0;
  char tail = 0;
  if (std::sscanf(env, "%llu:%llu%c", &dev, &ino, &tail) != 2) return false;
  struct stat st {};
  if (::fstat(2, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == dev && static_cast<unsigned long long>(st.st_ino) == ino;
}
std::atomic<int>& journal_state() {  // -1 unknown, 0 no, 1 yes
  static std::atomic<int> s{-1};
  return s;
}

/// Writes `body` (one or more lines) under the lock, each line with `head` in front.
void emit(Level l, const std::string& head, const std::string& body) {
  const bool journal = journal_stream();
  char prio[8] = "";
  if (journal) std::snprintf(prio, sizeof prio, "<%d>", syslog_priority(l));
  std::lock_guard<std::mutex> lock(mu());
  std::size_t from = 0;
  do {
    std::size_t nl = body.find('\n', from);
    if (nl == std::string::npos) nl = body.size();
    if (journal || from == 0)
      std::fprintf(stderr, "%s%s%.*s\n", prio, from == 0 ? head.c_str() : "", static_cast<int>(nl - from),
                   body.c_str() + from);
    else  // not for the journal: continuation lines as they are
      std::fprintf(stderr, "%.*s\n", static_cast<int>(nl - from), body.c_str() + from);
    from = nl + 1;
  } while (from < body.size());
  std::fflush(stderr);
}
}  // namespace

void set_name(const std::string& n) {
  std::lock_guard<std::mutex> lock(mu());
  name() = n;
}
void set_level(Level l) { lvl().store(static_cast<int>(l)); }
Level level() { return static_cast<Level>(lvl().load()); }

Expected<Level> parse_level(const std::string& t) {
  if (t == "debug") return Level::kDebug;
  if (t == "info") return Level::kInfo;
  if (t == "warn") return Level::kWarn;
  if (t == "error") return Level::kError;
  if (t == "off") return Level::kOff;
  return InvalidArgument("log level '", t, "' is not one of debug, info, warn, error, off");
}

int syslog_priority(Level l) {
  switch (l) {
    case Level::kDebug:
      return 7;  // LOG_DEBUG
    case Level::kInfo:
      return 6;  // LOG_INFO
    case Level::kWarn:
      return 4;  // LOG_WARNING
    case Level::kError:
    case Level::kOff:
      return 3;  // LOG_ERR
  }
  return 3;
}

bool journal_stream() {
  int s = journal_state().load();
  if (s < 0) {
    s = stderr_is_journal() ? 1 : 0;
    journal_state().store(s);
  }
  return s == 1;
}

void redetect_journal_stream() { journal_state().store(stderr_is_journal() ? 1 : 0); }

void write(Level l, const std::string& message) {
  static const char kTag[] = {'D', 'I', 'W', 'E', 'O'};
  const double t = ns_to_s(SteadyClock().now() - kStart);
  char stamp[32];
  std::snprintf(stamp, sizeof stamp, "%c %8.3f ", kTag[static_cast<int>(l)], t);
  std::string head;
  {
    std::lock_guard<std::mutex> lock(mu());
    head = "[" + name() + "] " + stamp;
  }
  emit(l, head, message);
}

void write_plain(Level l, const std::string& line) { emit(l, "", line); }

}  // namespace tn::log
