#pragma once
// The fault schedule of `tn fly --fault`: parsing ACTION:DAEMON@T[+D][xN/P] entries and injecting
// them into a running flight (SIGKILL / SIGTERM and restart, or the SIGUSR2 stall hook), recording
// what happened to each injection.
#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "tn/core/status.hpp"
#include "tn/sitl/process.hpp"

namespace tn::sitl {

enum class FaultAction {
  kKill,   ///< SIGKILL, restart the same command line `restart_delay_s` wall s later.
  kTerm,   ///< SIGTERM, restart `restart_delay_s` wall s after it exited.
  kStall,  ///< SIGUSR2: the daemon's main loop blocks once for $TN_DEBUG_STALL_S s.
};
/// "kill", "term", "stall".
std::string_view to_string(FaultAction action);

/// One entry of the schedule.
struct FaultSpec {
  FaultAction action = FaultAction::kKill;
  std::string daemon;            ///< tn-driver (stall only), tn-mapper, tn-planner or tn-tracker.
  double t_s = 0;                ///< First injection, sim s after the flight started (the tracker's first command).
  double restart_delay_s = 0.2;  ///< Wall s before the restart (kill, term), <= 60.
  int count = 1;                 ///< Injections, [1, 1000].
  double period_s = 2.0;         ///< Sim s from the daemon being back to the next injection.
};

/// Parses "SPEC[,SPEC...]" (`tn fly --help`); an error names the entry and the field that is wrong.
Expected<std::vector<FaultSpec>> parse_fault_schedule(std::string_view text);

/// What happened to one injection.
struct FaultEvent {
  FaultAction action = FaultAction::kKill;
  std::string daemon;
  int index = 0;                        ///< Repetition 1..N.
  double t_s = -1;                      ///< Sim time of the injection (since the flight started).
  double speed_mps = 0;                 ///< Vehicle speed then.
  double exited_wall_s = -1;            ///< The daemon was seen gone (kill/term), wall s.
  double restarted_s = -1;              ///< Sim time it was started again.
  double back_s = -1;                   ///< Sim time it was back (heartbeat; a killed planner: its first plan).
  std::set<std::string> tracker_modes;  ///< Tracker modes seen between the injection and back.
  std::size_t plans_while_down = 0;
  int exit_code = -1;
  int retries = 0;  ///< Restarted instances that stayed silent (no heartbeat in 5 s wall): killed, started again.
};

/// The flight as the injector sees it at one step.
struct FaultView {
  double t_s = -1;                                  ///< Sim s since the flight started; < 0: not started yet.
  double speed_mps = 0;                             ///< The vehicle's ground-truth speed.
  std::size_t plans = 0;                            ///< Plans published so far.
  std::string tracker_mode;                         ///< From the tracker's heartbeat ("" unknown).
  std::map<std::string, std::uint64_t> heartbeats;  ///< Heartbeats received per daemon.
};

/// Runs a schedule against the daemons, one step per supervision cycle.
class FaultInjector {
 public:
  using DaemonLookup = std::function<Process*(const std::string& name)>;
  /// `wall_s`: the flight's wall clock [s]; `quiet`: no progress lines on stdout.
  FaultInjector(std::vector<FaultSpec> schedule, std::function<double()> wall_s, bool quiet);

  bool empty() const { return runs_.empty(); }
  /// Injects what is due and follows each injection until its daemon is back; an error when a
  /// daemon could not be restarted (the flight then stops).
  Status step(const FaultView& view, const DaemonLookup& daemon_of);
  /// Whether `daemon` is down on purpose now (killed or stopped, not restarted yet).
  bool expected_down(const std::string& daemon) const;
  const std::vector<FaultEvent>& events() const { return events_; }
  /// /dev/shm files owned by instances SIGKILLed here (left behind: expected).
  const std::set<std::string>& shm_files_killed() const { return shm_files_killed_; }

 private:
  enum class Phase { kIdle, kAwaitExit, kAwaitRestart, kAwaitBack };
  struct Run {
    FaultSpec spec;
    int done = 0;
    double last_back = -1e18;
    Phase phase = Phase::kIdle;
    double exit_wall = 0, restart_wall = 0;
    std::uint64_t hb_at_restart = 0;
    std::size_t plans_at_fire = 0, plans_at_restart = 0;
    std::size_t event = 0;
  };
  void fire(Run& r, Process& d, const FaultView& v);
  Status restart(Run& r, Process& d, const FaultView& v);
  Status await_back(Run& r, Process& d, const FaultView& v);
  /// Restarted daemons get DDS participant ids 30, 31, ... (fresh ports).
  int next_participant_id() { return 30 + (restarts_total_++ % 60); }

  std::vector<Run> runs_;
  std::vector<FaultEvent> events_;
  std::set<std::string> shm_files_killed_;
  int restarts_total_ = 0;
  std::function<double()> wall_s_;
  bool quiet_ = false;
};

}  // namespace tn::sitl
