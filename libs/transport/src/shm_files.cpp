#include "tn/transport/shm_files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace tn::transport {

namespace fs = std::filesystem;

namespace {

constexpr const char* kShmDir = "/dev/shm";
constexpr const char* kPrefix = "/dev/shm/fastrtps_";

bool has_lock_suffix(const std::string& path) {
  if (path.size() < 4) return false;
  const std::string tail = path.substr(path.size() - 3);
  return tail == "_el" || tail == "_sl";
}

/// The segment a path names: itself, or the lock file's name without its suffix.
std::string segment_of(const std::string& path) {
  return has_lock_suffix(path) ? path.substr(0, path.size() - 3) : path;
}

/// /dev/shm/fastrtps_* paths in one /proc/PID/maps file (" (deleted)" mappings are skipped:
/// their name may already belong to a new file).
void add_mapped(const fs::path& maps, std::set<std::string>& out) {
  std::ifstream in(maps);
  std::string line;
  while (std::getline(in, line)) {
    const auto k = line.find(kPrefix);
    if (k == std::string::npos) continue;
    if (line.find(" (deleted)", k) != std::string::npos) continue;
    out.insert(line.substr(k));
  }
}

/// Every /dev/shm/fastrtps_* path any readable process has mapped.
std::set<std::string> mapped_by_anyone() {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename().string();
    if (name.empty() || !std::isdigit(static_cast<unsigned char>(name[0]))) continue;
    add_mapped(e.path() / "maps", out);
  }
  return out;
}

}  // namespace

std::set<std::string> shm_files_locked_by(int pid) {
  std::set<std::string> inodes;  // /proc/locks writes "major:minor:inode"
  {
    std::ifstream in("/proc/locks");
    const std::string spid = std::to_string(pid);
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      std::vector<std::string> f;
      for (std::string w; ls >> w;) f.push_back(w);
      // "1: FLOCK  ADVISORY  WRITE 1234 00:1a:5678 0 EOF"; a waiter line has "->" after the index.
      std::size_t k = 1;
      if (f.size() > k && f[k] == "->") ++k;
      if (f.size() < k + 5 || f[k + 3] != spid) continue;
      const std::string& dev_ino = f[k + 4];
      const auto c = dev_ino.rfind(':');
      if (c != std::string::npos) inodes.insert(dev_ino.substr(c + 1));
    }
  }
  std::set<std::string> out;
  if (inodes.empty()) return out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(kShmDir, ec)) {
    const std::string path = e.path().string();
    if (path.rfind(kPrefix, 0) != 0) continue;
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0 || !inodes.count(std::to_string(st.st_ino))) continue;
    out.insert(path);
    if (has_lock_suffix(path) && fs::exists(segment_of(path), ec)) out.insert(segment_of(path));
  }
  return out;
}

std::set<std::string> shm_files_used_by(int pid) {
  std::set<std::string> out = shm_files_locked_by(pid);
  add_mapped(fs::path("/proc") / std::to_string(pid) / "maps", out);
  return out;
}

int remove_unused_shm_files(const std::set<std::string>& files) {
  std::set<std::string> segments;
  for (const std::string& f : files)
    if (f.rfind(kPrefix, 0) == 0) segments.insert(segment_of(f));
  if (segments.empty()) return 0;
  const std::set<std::string> mapped = mapped_by_anyone();
  int removed = 0;
  for (const std::string& seg : segments) {
    if (mapped.count(seg)) continue;  // some process still uses it
    std::vector<int> fds;
    std::vector<std::string> locks;
    bool in_use = false;
    for (const char* suffix : {"_el", "_sl"}) {
      const std::string lock = seg + suffix;
      const int fd = ::open(lock.c_str(), O_RDWR | O_CLOEXEC);
      if (fd < 0) continue;  // no such lock file (or not ours to open)
      fds.push_back(fd);
      locks.push_back(lock);
      // Succeeds only if no open file description anywhere holds a lock on it.
      if (::flock(fd, LOCK_EX | LOCK_NB) != 0) in_use = true;
    }
    std::error_code ec;
    if (!in_use && (fs::exists(seg, ec) || !locks.empty())) {
      if (::unlink(seg.c_str()) == 0) {
        ++removed;
        const std::string name = fs::path(seg).filename().string();
        if (name.rfind("fastrtps_port", 0) == 0) ::unlink((std::string(kShmDir) + "/sem." + name + "_mutex").c_str());
      }
      for (const std::string& lock : locks)
        if (::unlink(lock.c_str()) == 0) ++removed;
    }
    for (int fd : fds) ::close(fd);  // releases the locks taken above
  }
  return removed;
}

}  // namespace tn::transport
