#pragma once
// Watching one file for changes with inotify, polled from the owner's own loop (never blocks).
//
//   auto w = tn::FileWatch::create("config/missions/maze3.yaml");   // debounce 0.1 s
//   if (!w) return w.status();
//   while (running) { if (w->poll()) reload(); ... }
//
// The watch is on the file's DIRECTORY and matches the file name, so every way of changing the
// file is seen: writing it in place (IN_CLOSE_WRITE / IN_MODIFY), an editor that writes a copy and
// renames it over the file (IN_MOVED_TO), `cp` / `mv` onto it, deleting and re-creating it. Events
// for other files in the directory are ignored. poll() returns true once after a burst of events
// has been quiet for `debounce_s` (an editor's truncate + write + rename is one change). A deleted
// file counts as a change too (the reload then reports that it is missing).
// Not thread-safe: one owner thread. Linux only.

#include <chrono>
#include <cstdint>
#include <string>

#include "tn/core/status.hpp"

namespace tn {

class FileWatch {
 public:
  /// Fails (naming the path) when the directory cannot be watched; the file itself need not exist.
  static Expected<FileWatch> create(const std::string& path, double debounce_s = 0.1);
  FileWatch(FileWatch&& other) noexcept;
  FileWatch& operator=(FileWatch&& other) noexcept;
  FileWatch(const FileWatch&) = delete;
  FileWatch& operator=(const FileWatch&) = delete;
  ~FileWatch();

  /// Reads the pending events without blocking; true once per debounced change of the file.
  bool poll();
  /// Same with an explicit "now" (steady clock), for tests.
  bool poll(std::chrono::steady_clock::time_point now);

  const std::string& path() const { return path_; }
  /// Matching events seen so far (before debouncing).
  std::uint64_t events() const { return events_; }
  /// Debounced changes reported by poll() so far.
  std::uint64_t changes() const { return changes_; }
  /// The watched directory itself went away (deleted or moved): no further change is seen.
  bool lost() const { return lost_; }

 private:
  FileWatch(int fd, int wd, std::string path, std::string name, double debounce_s);
  int fd_ = -1;
  int wd_ = -1;
  std::string path_, name_;
  std::chrono::steady_clock::duration debounce_{};
  bool pending_ = false;
  bool lost_ = false;
  std::chrono::steady_clock::time_point last_event_{};
  std::uint64_t events_ = 0, changes_ = 0;
};

}  // namespace tn
