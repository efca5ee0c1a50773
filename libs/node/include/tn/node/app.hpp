#pragma once
// tn::node::App — one daemon process around its library core: the arguments and --help, the
// vehicle and config files, the log level, SIGINT/SIGTERM, the DDS participant, sd_notify
// READY / WATCHDOG / STOPPING, the daemon's heartbeat and the last heartbeat at shutdown. The
// daemon's `main` keeps only its topics and the calls into its core (cf. a PX4 module's Run()
// over a library, a Fast DDS example app's run()/stop()).
//
//   tn::node::App app({"tn-x", kUsage, "config/x.yaml", {"profile", "domain", "log-level"}, {}});
//   if (auto rc = app.parse(argc, argv)) return *rc;            // --help: 0, bad argument: 2
//   if (auto rc = app.load_vehicle()) return *rc;               // --vehicle / $TN_VEHICLE: 2 if bad
//   tn::x::Options opt;
//   if (auto s = app.load_config([&](const tn::ConfigNode& n) { return opt.load(n); }); !s.ok())
//     return app.fail(2, s);                                    // unknown keys rejected after load
//   if (app.check_only()) return 0;                             // --check-config (`tn config check`)
//   if (auto rc = app.start()) return *rc;                      // signals, participant, heartbeat writer
//   ... publishers and subscribers on app.participant() ...
//   app.ready();                                                // READY=1, the SIGUSR2 stall hook
//   while (!app.wait_for(0.01)) { app.tick(); ...; app.heartbeat(now, state, detail); }
//   app.stop(now);                                              // STOPPING=1, the STOPPING heartbeat
//
// Every error goes out as the daemon's one fatal line (tn::node::fail) naming file, field or flag.
#include <atomic>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <string_view>

#include "tn/core/args.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/health.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/node/daemon.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/shutdown.hpp"

namespace tn::node {

struct AppSpec {
  std::string name;                   ///< "tn-mapper": log name, participant name, heartbeat node, error prefix.
  std::string usage;                  ///< The --help text (stdout).
  std::string default_config;         ///< --config when not given, found with resolve_path ("config/mapper.yaml").
  std::set<std::string> value_flags;  ///< Beyond --config and --vehicle; "log-level", "profile",
                                      ///< "domain" are handled here when listed.
  std::set<std::string> bool_flags;   ///< Beyond --help and --check-config.
};

class App {
 public:
  explicit App(AppSpec spec);
  ~App();
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  /// Sets the log name, parses argv (no positional arguments), prints --help, applies --log-level.
  /// Returns the exit code when main should return now (0 after --help, 2 for a bad argument).
  std::optional<int> parse(int argc, char** argv);
  const cli::Args& args() const { return args_; }
  const std::string& name() const { return spec_.name; }
  bool check_only() const { return args_.has("check-config"); }

  /// --vehicle FILE, else $TN_VEHICLE / config/vehicle.yaml; exit 2 when it does not load.
  std::optional<int> load_vehicle();
  const VehicleConfig& vehicle() const { return vehicle_; }

  /// The --config file (default_config when not given), resolved with resolve_path.
  std::string config_path() const;
  /// Opens config_path(), hands its root to `load`, then rejects keys `load` did not read.
  Status load_config(const std::function<Status(const ConfigNode&)>& load) const;
  /// The same for a file with a `dds` section (ParticipantOptions keys) beside the daemon's keys.
  Status load_config(const std::function<Status(const ConfigNode&)>& load, transport::ParticipantOptions& dds) const;

  /// The daemon's fatal line; returns `code` (for `return app.fail(2, s);`).
  int fail(int code, const Status& s) const { return node::fail(spec_.name.c_str(), code, s); }
  /// The first failed status of `all` as the fatal line with exit 1 (endpoints that did not come up).
  std::optional<int> check(std::initializer_list<const Status*> all) const;

  /// Installs the SIGINT/SIGTERM flag, creates the participant (its name defaults to the daemon's)
  /// and the tn/heartbeat writer. Exit 1 (signals, writer) or 2 (participant options) on failure.
  std::optional<int> start(transport::ParticipantOptions dds);
  /// start() with --profile and --domain (when they are flags of this daemon).
  std::optional<int> start();
  const transport::Participant& participant() const { return *participant_; }
  transport::ShutdownFlag& shutdown() { return *stop_; }
  bool stopping() const { return stop_->requested(); }
  /// Sleeps until shutdown is requested or `timeout_s` passed; true if requested.
  bool wait_for(double timeout_s) const { return stop_->wait_for(timeout_s); }

  /// READY=1 and the SIGUSR2 stall hook.
  void ready();
  /// Once per main-loop iteration: the stall hook, then WATCHDOG=1 (at most every 0.1 s). True
  /// when it stalled.
  bool tick();

  /// The tn clock: with `sim`, samples on tn/clock (a subscriber created here, after start()) set
  /// it; else the system clock. have_clock(): a time is known (at once for the system clock).
  std::optional<int> use_clock(bool sim);
  const Clock& clock() const;
  bool have_clock() const { return have_clock_; }

  /// Publishes this daemon's heartbeat (seq counts up from 1; callable from any thread).
  void heartbeat(TimeNs stamp, tn_msgs::NodeState state, std::string_view detail);
  void heartbeat(TimeNs stamp, Health health, std::string_view detail) { heartbeat(stamp, to_msg(health), detail); }
  static tn_msgs::NodeState to_msg(Health health);
  /// Exits at once with `code`, without waiting for a thread that is stuck (STOPPING=1 first).
  [[noreturn]] void exit_now(int code) const;
  /// STOPPING=1, the STOPPING heartbeat with `detail`, then waits up to 0.5 s for its readers.
  void stop(TimeNs stamp, std::string_view detail = "shutdown");

 private:
  AppSpec spec_;
  cli::Args args_;
  VehicleConfig vehicle_;
  ManualClock sim_clock_;  // before the endpoints: their callbacks use it until they are gone
  SystemClock system_clock_;
  bool sim_ = false;
  std::atomic<bool> have_clock_{false};
  std::unique_ptr<transport::ShutdownFlag> stop_;
  std::optional<transport::Participant> participant_;
  std::optional<transport::Publisher<tn_msgs::Heartbeat>> heartbeat_pub_;
  std::optional<transport::Subscriber<tn_msgs::SimClock>> clock_sub_;
  std::mutex heartbeat_mu_;
  std::uint64_t heartbeat_seq_ = 0;
  tn_msgs::Heartbeat heartbeat_msg_;  // reused: no allocation once its strings have grown
  Watchdog watchdog_;
};

}  // namespace tn::node
