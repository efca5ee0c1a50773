#pragma once
// tn-driver's backend `sim` around DriverCore, without transport: the command slot the subscriber
// fills (any thread), the phase paused until the first command, the simulation paced against the
// steady clock at rate_factor (too far behind on a loaded machine: slow down instead of bursting),
// the heartbeat's health and detail, the exit summary (log lines and the DRIVER {...} JSON).
//
//   sim::DriverLoop loop(core, options);
//   callback:  loop.push_command(cmd, stamp);
//   paused:    while (!stop && !loop.take_command()) { publish the start state; sleep 20 ms; }
//   running:   loop.start_pacing(); while (!stop) { auto until = loop.advance(sink); ...; sleep_until(*until); }
#include <chrono>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

#include "tn/core/args.hpp"
#include "tn/core/health.hpp"
#include "tn/sim/driver_core.hpp"

namespace tn::sim {

/// tn-driver's command-line overrides of `options` (loaded from `config_path`): --world, --start,
/// --rate-factor (0, 10], --replay (backend replay of that file). A `record:` key is an error (the
/// driver no longer writes recordings).
Status apply_overrides(const cli::Args& args, const std::string& config_path, DriverOptions& options);

class DriverLoop {
 public:
  using SteadyTime = std::chrono::steady_clock::time_point;
  /// `core` must outlive the loop.
  explicit DriverLoop(DriverCore& core);

  /// A command received (any thread); `stamp` is its header stamp (the tracker's tn clock).
  void push_command(const DriverCommand& cmd, TimeNs stamp);
  /// Hands a new command to the core; false if none arrived since the last call.
  bool take_command();

  /// Starts the pacing clock (after the paused phase).
  void start_pacing();
  /// Restarts it after the main loop was blocked (the debug stall): the sim slows down.
  void restart_pacing();
  /// Steps the core up to the wall-clock target, emitting to `sink`; returns when to come back, or
  /// nothing when the sim fell too far behind and was slowed down (come back at once).
  std::optional<SteadyTime> advance(DriverSink& sink);

  /// Wall-clock heartbeat period passed.
  bool heartbeat_due() { return heartbeat_.due(); }
  Health health() const;
  /// "sim_t=… contacts=… cmd=… commands=…"; `contacts` as published.
  std::string heartbeat_detail(std::uint64_t contacts) const;

  /// The exit log lines and the DRIVER {...} JSON (without the prefix); `invalid_commands` as the
  /// subscriber counted, `published` the per-topic counts as JSON.
  void log_summary(int signal, std::uint64_t invalid_commands) const;
  std::string summary_json(std::uint64_t invalid_commands, const std::string& published) const;

 private:
  DriverCore& core_;
  std::mutex mu_;  // the command slot
  DriverCommand cmd_;
  TimeNs cmd_stamp_ = 0;
  std::uint64_t cmd_seq_ = 0, seen_seq_ = 0;
  double latency_sum_s_ = 0, latency_max_s_ = 0;
  std::uint64_t latency_n_ = 0;
  WallGate heartbeat_;
  SteadyTime wall0_, wall_begin_;
  TimeNs sim0_ = 0, t_begin_ = 0;
  std::uint64_t lag_resets_ = 0;
  CommandState last_cs_ = CommandState::kNone;
};

}  // namespace tn::sim
