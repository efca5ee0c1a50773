#include "tn/core/file_watch.hpp"

#include <sys/inotify.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <utility>

namespace tn {

Expected<FileWatch> FileWatch::create(const std::string& path, double debounce_s) {
  if (path.empty()) return InvalidArgument("file watch: empty path");
  if (!(std::isfinite(debounce_s) && debounce_s >= 0 && debounce_s <= 60))
    return InvalidArgument("file watch '", path, "': debounce = ", debounce_s, " s is outside [0, 60] s");
  const std::filesystem::path p(path);
  const std::string name = p.filename().string();
  if (name.empty() || name == "." || name == "..") return InvalidArgument("file watch '", path, "': not a file name");
  std::string dir = p.parent_path().string();
  if (dir.empty()) dir = ".";
  const int fd = ::inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
  if (fd < 0) return Error(ErrorCode::kIo, "file watch '", path, "': inotify_init1: ", std::strerror(errno));
  const int wd = ::inotify_add_watch(fd, dir.c_str(),
                                     IN_CLOSE_WRITE | IN_MODIFY | IN_MOVED_TO | IN_MOVED_FROM | IN_CREATE | IN_DELETE |
                                         IN_ATTRIB | IN_DELETE_SELF | IN_MOVE_SELF);
  if (wd < 0) {
    const int e = errno;
    ::close(fd);
    return Error(e == ENOENT ? ErrorCode::kNotFound : ErrorCode::kIo, "file watch '", path, "': cannot watch '", dir,
                 "': ", std::strerror(e));
  }
  return FileWatch(fd, wd, path, name, debounce_s);
}

FileWatch::FileWatch(int fd, int wd, std::string path, std::string name, double debounce_s)
    : fd_(fd),
      wd_(wd),
      path_(std::move(path)),
      name_(std::move(name)),
      debounce_(
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(debounce_s))) {}

FileWatch::FileWatch(FileWatch&& o) noexcept { *this = std::move(o); }

FileWatch& FileWatch::operator=(FileWatch&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(o.fd_, -1);
    wd_ = std::exchange(o.wd_, -1);
    path_ = std::move(o.path_);
    name_ = std::move(o.name_);
    debounce_ = o.debounce_;
    pending_ = o.pending_;
    lost_ = o.lost_;
    last_event_ = o.last_event_;
    events_ = o.events_;
    changes_ = o.changes_;
  }
  return *this;
}

FileWatch::~FileWatch() {
  if (fd_ >= 0) ::close(fd_);
}

bool FileWatch::poll() { return poll(std::chrono::steady_clock::now()); }

bool FileWatch::poll(std::chrono::steady_clock::time_point now) {
  if (fd_ < 0) return false;
  alignas(struct inotify_event) char buf[16 * 1024];
  for (;;) {
    const ssize_t n = ::read(fd_, buf, sizeof(buf));
    if (n <= 0) break;  // EAGAIN: nothing more pending
    for (ssize_t off = 0; off + static_cast<ssize_t>(sizeof(struct inotify_event)) <= n;) {
      const auto* ev = reinterpret_cast<const struct inotify_event*>(buf + off);
      off += static_cast<ssize_t>(sizeof(struct inotify_event) + ev->len);
      if (ev->mask & (IN_DELETE_SELF | IN_MOVE_SELF | IN_IGNORED)) {
        lost_ = true;
        continue;
      }
      if (ev->len == 0 || name_ != ev->name) continue;
      ++events_;
      pending_ = true;
      last_event_ = now;
    }
  }
  if (pending_ && now - last_event_ >= debounce_) {
    pending_ = false;
    ++changes_;
    return true;
  }
  return false;
}

}  // namespace tn
