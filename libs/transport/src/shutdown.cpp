#include "tn/transport/shutdown.hpp"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>

namespace tn::transport {

namespace {

std::atomic<int> g_signal{0};
std::atomic<bool> g_installed{false};
int g_pipe[2] = {-1, -1};  // the handler writes one byte; wait_for polls the read end
struct sigaction g_old_int;
struct sigaction g_old_term;

void notify() {
  if (g_pipe[1] >= 0) {
    const char byte = 1;
    [[maybe_unused]] ssize_t n = ::write(g_pipe[1], &byte, 1);  // async-signal-safe; full pipe is fine
  }
}

extern "C" void tn_shutdown_handler(int sig) {
  int expected = 0;
  if (!g_signal.compare_exchange_strong(expected, sig)) {
    // Second signal: the orderly shutdown is stuck; take the default action now.
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  notify();
}

}  // namespace

Expected<std::unique_ptr<ShutdownFlag>> ShutdownFlag::install() {
  bool expected = false;
  if (!g_installed.compare_exchange_strong(expected, true))
    return Error(ErrorCode::kInternal, "ShutdownFlag::install: a ShutdownFlag is already installed in this process");
  if (::pipe2(g_pipe, O_CLOEXEC | O_NONBLOCK) != 0) {
    g_installed = false;
    return Error(ErrorCode::kIo, "ShutdownFlag::install: pipe2: ", std::strerror(errno));
  }
  g_signal = 0;
  struct sigaction sa;
  std::memset(&sa, 0, sizeof(sa));
  sa.sa_handler = tn_shutdown_handler;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  if (::sigaction(SIGINT, &sa, &g_old_int) != 0 || ::sigaction(SIGTERM, &sa, &g_old_term) != 0) {
    const int err = errno;
    ::close(g_pipe[0]);
    ::close(g_pipe[1]);
    g_pipe[0] = g_pipe[1] = -1;
    g_installed = false;
    return Error(ErrorCode::kInternal, "ShutdownFlag::install: sigaction: ", std::strerror(err));
  }
  return std::unique_ptr<ShutdownFlag>(new ShutdownFlag());
}

ShutdownFlag::~ShutdownFlag() {
  ::sigaction(SIGINT, &g_old_int, nullptr);
  ::sigaction(SIGTERM, &g_old_term, nullptr);
  ::close(g_pipe[0]);
  ::close(g_pipe[1]);
  g_pipe[0] = g_pipe[1] = -1;
  g_installed = false;
}

bool ShutdownFlag::requested() const { return g_signal.load() != 0; }
int ShutdownFlag::signal() const { return g_signal.load(); }

bool ShutdownFlag::wait_for(double timeout_s) const {
  if (requested()) return true;
  struct pollfd pfd;
  pfd.fd = g_pipe[0];
  pfd.events = POLLIN;
  pfd.revents = 0;
  const int ms = timeout_s <= 0 ? 0 : static_cast<int>(std::ceil(timeout_s * 1e3));
  // The byte stays in the pipe, so every later wait returns at once, too.
  while (::poll(&pfd, 1, ms) < 0 && errno == EINTR) {
    if (requested()) return true;
  }
  return requested();
}

void ShutdownFlag::request() {
  int expected = 0;
  if (g_signal.compare_exchange_strong(expected, -1)) notify();
}

}  // namespace tn::transport
