#include "tn/core/log.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>

#include "tn/core/clock.hpp"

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

void write(Level l, const std::string& message) {
  static const char kTag[] = {'D', 'I', 'W', 'E', 'O'};
  const double t = ns_to_s(SteadyClock().now() - kStart);
  std::lock_guard<std::mutex> lock(mu());
  std::fprintf(stderr, "[%s] %c %8.3f %s\n", name().c_str(), kTag[static_cast<int>(l)], t, message.c_str());
  std::fflush(stderr);
}

}  // namespace tn::log
