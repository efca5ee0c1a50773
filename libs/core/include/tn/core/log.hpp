#pragma once
// A small thread-safe logger to stderr: `[tn-planner] W 12.345 message`.
// The time printed is the steady clock since process start (log lines are for people).

#include <string>

#include "tn/core/status.hpp"

namespace tn::log {

enum class Level { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3, kOff = 4 };

void set_name(const std::string& name);  ///< The process name in brackets.
void set_level(Level level);
Level level();
/// Parses "debug|info|warn|error|off".
Expected<Level> parse_level(const std::string& text);
void write(Level level, const std::string& message);

template <typename... A>
void debug(const A&... a) {
  if (level() <= Level::kDebug) write(Level::kDebug, str(a...));
}
template <typename... A>
void info(const A&... a) {
  if (level() <= Level::kInfo) write(Level::kInfo, str(a...));
}
template <typename... A>
void warn(const A&... a) {
  if (level() <= Level::kWarn) write(Level::kWarn, str(a...));
}
template <typename... A>
void error(const A&... a) {
  if (level() <= Level::kError) write(Level::kError, str(a...));
}

}  // namespace tn::log
