// remove_unused_shm_files(): removes a Fast DDS segment only when no process maps it and nobody
// holds its lock file; shm_files_used_by / shm_files_locked_by see what a process holds.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "tn/transport/shm_files.hpp"

namespace fs = std::filesystem;
using tn::transport::remove_unused_shm_files;
using tn::transport::shm_files_locked_by;
using tn::transport::shm_files_used_by;

namespace {

/// A fake segment /dev/shm/fastrtps_tntest<pid>_<tag> (4 KiB) and its `_el` lock file.
struct FakeSegment {
  explicit FakeSegment(const std::string& tag)
      : seg("/dev/shm/fastrtps_tntest" + std::to_string(::getpid()) + "_" + tag), lock(seg + "_el") {
    const int fd = ::open(seg.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0644);
    EXPECT_GE(fd, 0);
    EXPECT_EQ(::ftruncate(fd, 4096), 0);
    ::close(fd);
    const int lfd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0644);
    EXPECT_GE(lfd, 0);
    ::close(lfd);
  }
  ~FakeSegment() {
    ::unlink(seg.c_str());
    ::unlink(lock.c_str());
  }
  std::string seg, lock;
};

}  // namespace

TEST(ShmFiles, UnusedSegmentAndItsLockAreRemoved) {
  FakeSegment s("unused");
  EXPECT_EQ(remove_unused_shm_files({s.lock}), 2);
  EXPECT_FALSE(fs::exists(s.seg));
  EXPECT_FALSE(fs::exists(s.lock));
}

TEST(ShmFiles, SegmentWhoseLockIsHeldIsKept) {
  FakeSegment s("locked");
  const int fd = ::open(s.lock.c_str(), O_RDWR);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX), 0);
  const auto mine = shm_files_locked_by(static_cast<int>(::getpid()));
  EXPECT_TRUE(mine.count(s.lock));
  EXPECT_TRUE(mine.count(s.seg)) << "the segment of a held lock file is listed too";
  EXPECT_EQ(remove_unused_shm_files({s.seg, s.lock}), 0);
  EXPECT_TRUE(fs::exists(s.seg));
  ::close(fd);
  EXPECT_EQ(remove_unused_shm_files({s.seg}), 2) << "released: now nobody uses it";
}

TEST(ShmFiles, SegmentSharedLockedByAnotherProcessIsKept) {
  FakeSegment s("childlock");
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    const int fd = ::open(s.lock.c_str(), O_RDWR);
    ::flock(fd, LOCK_SH);
    const char c = 1;
    (void)!::write(ready[1], &c, 1);
    ::pause();
    ::_exit(0);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  EXPECT_EQ(remove_unused_shm_files({s.lock}), 0);
  EXPECT_TRUE(fs::exists(s.seg));
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  EXPECT_EQ(remove_unused_shm_files({s.lock}), 2) << "the holder died: its lock is gone";
  ::close(ready[0]);
  ::close(ready[1]);
}

TEST(ShmFiles, MappedSegmentIsKept) {
  FakeSegment s("mapped");
  const int fd = ::open(s.seg.c_str(), O_RDWR);
  ASSERT_GE(fd, 0);
  void* p = ::mmap(nullptr, 4096, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ::close(fd);
  ASSERT_NE(p, MAP_FAILED);
  EXPECT_TRUE(shm_files_used_by(static_cast<int>(::getpid())).count(s.seg));
  EXPECT_EQ(remove_unused_shm_files({s.seg}), 0);
  EXPECT_TRUE(fs::exists(s.seg));
  ::munmap(p, 4096);
  EXPECT_EQ(remove_unused_shm_files({s.seg}), 2);
}

TEST(ShmFiles, OtherFilesAreNeverTouched) {
  const std::string other = "/dev/shm/tntest_not_fastrtps_" + std::to_string(::getpid());
  const int fd = ::open(other.c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ::close(fd);
  EXPECT_EQ(remove_unused_shm_files({other, other + "_el", "/tmp/fastrtps_x_el"}), 0);
  EXPECT_TRUE(fs::exists(other));
  ::unlink(other.c_str());
}
