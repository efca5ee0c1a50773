#pragma once
// A NOTIFY_SOCKET the test owns (an AF_UNIX datagram socket; no systemd runs here): records every
// sd_notify line ("READY=1", "WATCHDOG=1", ...) a child sends, with its arrival time.
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace tn::ops {

using Clock = std::chrono::steady_clock;

/// Receives sd_notify datagrams on a socket file; records each "KEY=VALUE" line with its arrival time.
class NotifySocket {
 public:
  explicit NotifySocket(const std::string& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
    ::unlink(path.c_str());
    ok_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
    if (ok_) thread_ = std::thread([this] { loop(); });
  }
  ~NotifySocket() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
    ::unlink(path_.c_str());
  }
  bool ok() const { return ok_; }
  struct Message {
    Clock::time_point at;
    std::string line;
  };
  std::vector<Message> messages() const {
    std::lock_guard<std::mutex> lock(mu_);
    return messages_;
  }
  /// Arrival times of `line` (e.g. "WATCHDOG=1") after `since`.
  std::vector<Clock::time_point> times(const std::string& line, Clock::time_point since = {}) const {
    std::vector<Clock::time_point> out;
    for (const auto& m : messages())
      if (m.line == line && m.at >= since) out.push_back(m.at);
    return out;
  }
  bool wait_for(const std::string& line, double timeout_s, Clock::time_point since = {}) const {
    const auto deadline =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
    while (Clock::now() < deadline) {
      if (!times(line, since).empty()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

 private:
  void loop() {
    char buf[4096];
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
      if (n <= 0) continue;
      const auto now = Clock::now();
      std::istringstream in(std::string(buf, static_cast<std::size_t>(n)));
      std::lock_guard<std::mutex> lock(mu_);
      for (std::string l; std::getline(in, l);)
        if (!l.empty()) messages_.push_back({now, l});
    }
  }
  std::string path_;
  int fd_ = -1;
  bool ok_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mu_;
  std::vector<Message> messages_;
};

inline double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

}  // namespace tn::ops
