#include "tn/node/daemon.hpp"

#include <signal.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <thread>

#if TN_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

#include "tn/core/log.hpp"
#include "tn/core/log_journal.hpp"
#include "tn/core/vehicle.hpp"  // find_repo_file

namespace tn::node {

void notify(const char* state) {
#if TN_HAVE_SYSTEMD
  sd_notify(0, state);
#else
  (void)state;
#endif
}

bool has_systemd() { return TN_HAVE_SYSTEMD != 0; }

namespace {
std::atomic<bool> g_stall_requested{false};
}  // namespace

void install_stall_hook() {
  struct sigaction sa {};
  sa.sa_handler = [](int) { g_stall_requested.store(true); };
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  ::sigaction(SIGUSR2, &sa, nullptr);
}

bool maybe_stall(const char* who) {
  if (!g_stall_requested.exchange(false)) return false;
  double s = 3.0;
  if (const char* e = std::getenv("TN_DEBUG_STALL_S"); e && *e) {
    char* end = nullptr;
    const double v = std::strtod(e, &end);
    if (end && *end == '\0' && v >= 0 && v <= 600) s = v;
  }
  log::warn(who, ": SIGUSR2: stalling the main loop for ", s, " s (debug hook)");
  std::this_thread::sleep_for(std::chrono::duration<double>(s));
  return true;
}

int fail(const char* daemon, int code, const Status& s) {
  log::write_plain(log::Level::kError, str(daemon, ": ", s.message()));  // <3> under journald
  return code;
}

std::string resolve_path(const std::string& path) {
  if (path.empty() || std::filesystem::exists(path)) return path;
  const std::string found = find_repo_file(path);
  return found.empty() ? path : found;
}

}  // namespace tn::node
