#pragma once
// One supervised child process (posix_spawn): its output to files, polled, signalled, stopped
// (SIGTERM, then SIGKILL after a grace period) and restarted with the same command line. The one
// process supervisor of threadneedle: `tn fly` runs its daemons with it, the integration tests
// their children (tests/integration/child_process.hpp).
//
//   tn::sitl::Process p({"/usr/bin/sleep", "10"}, {.stdout_path = "/tmp/sleep.log"});
//   p.signal(SIGUSR2);
//   const int code = p.stop(5.0);   // 128 + signal when it was killed
#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace tn::sitl {

/// How a child is started and ended.
struct ProcessOptions {
  /// The child's $TN_DDS_PARTICIPANT_ID: kInheritParticipantId keeps the parent's environment as is,
  /// kNoParticipantId removes the variable, an id >= 0 sets it (fresh DDS ports for a restart).
  static constexpr int kInheritParticipantId = -2;
  static constexpr int kNoParticipantId = -1;

  std::string name;         ///< For messages and the restart banner; default: the executable's file name.
  std::string stdout_path;  ///< The child's stdout (created); required.
  std::string stderr_path;  ///< The child's stderr; empty (default): stderr goes to stdout_path too.
  bool append = false;      ///< Append to the output files (default: truncate them).
  /// On destruction while still running: SIGTERM, then SIGKILL after this many wall seconds;
  /// 0 (default): SIGKILL at once. Always reaped.
  double destroy_grace_s = 0.0;
  int participant_id = kInheritParticipantId;
};

class Process {
 public:
  /// Starts `args` (args[0]: the executable's path); `started()` says whether that worked.
  Process(std::vector<std::string> args, ProcessOptions options);
  /// stdout and stderr to separate files (truncated), the parent's environment, SIGKILL on destruction.
  Process(const std::vector<std::string>& args, const std::string& out_path, const std::string& err_path);
  ~Process();
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  const std::string& name() const { return options_.name; }
  bool started() const { return pid_ > 0; }
  /// The current instance's pid (-1 when it could not be started).
  pid_t pid() const { return pid_; }
  /// Every instance started so far, oldest first (restarts append).
  const std::vector<pid_t>& pids() const { return pids_; }

  /// The exit code (128 + signal when killed) once the current instance has exited; never blocks.
  std::optional<int> poll();
  /// Still running (not reaped)?
  bool running() { return !poll().has_value(); }
  /// Waits at most `timeout_s` wall seconds for the exit; the exit code, or nothing if still running.
  std::optional<int> wait(double timeout_s);
  /// Sends `sig` if the current instance still runs.
  void signal(int sig);
  /// SIGTERM, then SIGKILL after `grace_s` wall seconds; returns the exit code (-1: never started).
  int stop(double grace_s);
  /// Starts the same command line again, appending to the output files after a banner line; the
  /// previous instance must have exited (false if it runs, or the start failed). `participant_id`:
  /// as ProcessOptions::participant_id for the new instance.
  bool restart(int participant_id = ProcessOptions::kNoParticipantId);

  /// The output files' text so far.
  std::string out() const { return slurp(options_.stdout_path); }
  std::string err() const { return slurp(options_.stderr_path.empty() ? options_.stdout_path : options_.stderr_path); }
  /// A whole file as text ("" when it cannot be read).
  static std::string slurp(const std::string& path);

 private:
  void spawn();

  std::vector<std::string> args_;
  ProcessOptions options_;
  pid_t pid_ = -1;
  std::vector<pid_t> pids_;
  std::optional<int> exit_code_;
};

}  // namespace tn::sitl
