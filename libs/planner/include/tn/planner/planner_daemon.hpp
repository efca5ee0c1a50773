#pragma once
// Everything tn-planner does around PlannerNode but DDS (apps/tn-planner wires the topics):
//   * PlannerNodeConfig — config/planner_node.yaml but its `dds` section;
//   * MapExchange — the map thread's planning maps handed to the planning thread (newest wins;
//     replaced maps come back as storage, so that in the steady state nothing is allocated);
//   * MissionFile — the mission file, loaded and checked, watched for live edits (inotify,
//     tn::FileWatch: a bad edit is rejected with ONE log line naming file, line and field);
//   * StepWatch — what the main thread knows about the planning thread: it feeds the watchdog while
//     the planning loop iterates (last iteration < 1 s ago) or runs a step within its deadline
//     (planner timeout + plan_deadline_margin), abandons a step past it, and sends the heartbeats
//     while a long step runs;
//   * PlannerDaemon — one iteration of the planning thread: missions, the newest map, the step
//     (abandoned steps publish nothing but failed statuses), the heartbeat.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "tn/core/file_watch.hpp"
#include "tn/core/health.hpp"
#include "tn/core/realtime.hpp"
#include "tn/planner/mission_check.hpp"
#include "tn/planner/planner_node.hpp"

namespace tn::planner {

struct PlannerNodeConfig {
  std::string planner_config = "config/planner.yaml";
  std::string mission;  ///< "" → wait for tn/mission.
  std::string clock = "sim";
  double loop_rate_hz = 100;
  double heartbeat_period_s = 0.5;
  bool mission_watch = true;
  double plan_deadline_margin_s = 2.0;  ///< A planning step's deadline: planner timeout + this.
  std::optional<map::Aabb> mission_bounds;
  RecedingOptions receding;
  RealtimeOptions realtime;  ///< Priority 60 by default.
  PlannerNodeConfig() { realtime.priority = 60; }
  /// The one list of the keys of config/planner_node.yaml (tn/core/fields.hpp): load() and `tn
  /// config show planner_node`; mission_bounds and receding (RecedingOptions) are read by load()
  /// itself, `dds` by the daemon.
  template <typename Fields>
  void fields(Fields& f) {
    f("planner_config", planner_config, {}, "the planner's config file (--planner overrides it)");
    f("mission", mission, {}, "mission file, watched for edits (--mission overrides it); \"\": wait for tn/mission");
    f("clock", clock, {"sim", "system"}, "sim: the tn clock is tn/clock (SITL); system: the system clock");
    f("loop_rate", loop_rate_hz, Range::Closed(1, 1000), "Hz", "polling of map / odometry and the replan decision");
    f("heartbeat_period", heartbeat_period_s, Range::OpenClosed(0, 10), "s", "heartbeat period (tn clock)");
    f("mission_watch", mission_watch, "apply edits of the mission file in the running process");
    f("plan_deadline_margin", plan_deadline_margin_s, Range::OpenClosed(0, 600), "s",
      "a planning step's deadline is the planner's timeout + this; past it the step is abandoned");
    f.note({"mission_bounds.min, mission_bounds.max", "[x, y, z]", "m", "unset", "each in [-1e6, 1e6], max >= min",
            "waypoints (file and tn/mission) must lie in this box"});
    f.note({"receding.*", "", "", "", "", "the receding-horizon layer (tn::planner::RecedingOptions, receding.hpp)"});
    f.note({"realtime.*", "", "", "", "RealtimeOptions::load (tn/core/realtime.hpp)",
            "SCHED_FIFO for the planning thread, inherited by the search threads (priority 60 by default)"});
    f.note({"dds.*", "", "", "", "ParticipantOptions::load (tn/transport/participant.hpp)", "the DDS participant"});
  }
  /// Every key but `dds` (the daemon reads that one with tn::transport).
  Status load(const ConfigNode& root);
};

/// `path` when absolute or empty, else the repository's file at that relative path when found.
std::string resolve_repo_path(const std::string& path);
/// $TN_DEBUG_PLAN_DELAY_S: seconds added to every planning step (0: unset); bad values are an error.
Expected<double> debug_plan_delay_s();
/// Published plan ids are this process's start time in microseconds (Unix) plus the planner's
/// attempt counter: they keep increasing across restarts (the tracker takes only newer ids), and
/// stay below 2^53 (exact as doubles) for centuries.
std::uint64_t plan_id_base();

class MapExchange {
 public:
  static Expected<std::unique_ptr<MapExchange>> create(const PlannerOptions& planner, const RecedingOptions& receding);
  // --- the map thread
  /// The snapshot to decode the next tn/map sample into.
  map::OccupancySnapshot& next_snapshot();
  /// After decoding into next_snapshot() (`decoded`: its status): ingests it and offers the map.
  void offer(const Status& decoded);
  // --- the planning thread
  std::optional<map::DualMap> take(std::string& last_error, std::uint64_t& bad);
  void give_back(std::optional<map::DualMap> storage);
  /// The newest valid snapshot (mission checks).
  std::shared_ptr<const map::OccupancySnapshot> snapshot() const;

 private:
  explicit MapExchange(PlanningMapIngest ingest) : ingest_(std::move(ingest)) {}
  PlanningMapIngest ingest_;
  std::shared_ptr<map::OccupancySnapshot> next_, published_;  // alternate (recycled once unshared)
  map::DualMap built_;
  mutable std::mutex mu_;
  std::optional<map::DualMap> map_, spare_;
  std::shared_ptr<const map::OccupancySnapshot> snapshot_;
  std::uint64_t built_count_ = 0, bad_ = 0, replaced_ = 0;
  std::string last_error_;
};

class MissionFile {
 public:
  /// Loads and checks `path` ("" = none); watches it when `watch`.
  static Expected<MissionFile> open(const std::string& path, bool watch, const MissionCheckOptions& check);
  std::optional<Mission> initial() const { return initial_; }
  /// A changed file, loaded and checked against `map` (nullptr: none yet); a rejected edit is
  /// noted on `node` and logged, and nothing is returned.
  std::optional<Mission> poll(const map::OccupancySnapshot* map, PlannerNode& node);
  bool watching() const { return watch_.has_value(); }
  const std::string& path() const { return path_; }
  std::uint64_t changes() const { return changes_; }
  std::uint64_t rejected() const { return rejected_; }

 private:
  std::string path_;
  MissionCheckOptions check_;
  std::optional<Mission> initial_;
  std::optional<FileWatch> watch_;
  std::uint64_t changes_ = 0, rejected_ = 0;
};

class StepWatch {
 public:
  StepWatch(TimeNs deadline_ns, TimeNs heartbeat_period_ns);
  TimeNs deadline_ns() const { return deadline_ns_; }
  // --- the planning thread
  void loop_iterated();
  std::uint64_t begin_step();
  /// True when the main thread abandoned this step meanwhile.
  bool end_step(std::uint64_t step);
  // --- the main thread
  struct Check {
    bool healthy = true;
    std::string why;        ///< Why not healthy.
    std::string heartbeat;  ///< Non-empty: a heartbeat detail to send now (a long step runs).
  };
  /// Logs an abandoned step once.
  Check check();
  /// Feeds `feed` (the watchdog) when healthy; logs when that starts or stops.
  bool supervise(const Check& c, const std::function<void()>& feed);

 private:
  TimeNs deadline_ns_, hb_period_ns_;
  std::mutex mu_;
  std::int64_t loop_ns_;            // steady time of the planning loop's last iteration
  std::int64_t step_start_ns_ = 0;  // steady start of the running step (0: none running)
  std::uint64_t step_ = 0;          // number of the running (or last) step
  std::uint64_t abandoned_ = 0;     // the step the main thread abandoned (0: none)
  std::int64_t last_main_hb_ = 0;   // main thread only
  bool starving_ = false;           // main thread only
};

/// Invalid samples the subscribers dropped (for the heartbeat).
struct PlannerDropped {
  std::uint64_t odometry = 0, map = 0, mission = 0;
};

class PlannerDaemon {
 public:
  /// On the planning thread: its real-time policy (the search threads, created from it, inherit
  /// it), the PlannerNode on the tn `clock`, the debug delay hook (`wait(s)`: a wait that ends at
  /// shutdown), then the start lines (plan ids, pid, mission file, hooks, deadline).
  static Expected<std::unique_ptr<PlannerDaemon>> create(const VehicleConfig& vehicle, const PlannerOptions& planner,
                                                         const PlannerNodeConfig& config, const Clock& clock,
                                                         MapExchange& maps, MissionFile& missions, StepWatch& watch,
                                                         double plan_delay_s, std::function<void(double)> wait);
  /// One planning-thread iteration at tn time `now`; `in` carries tn/mission and tn/odometry.
  PlannerNodeOutputs step(PlannerNodeInputs in, TimeNs now);
  bool heartbeat_due(TimeNs now) { return heartbeat_.due(now); }
  Health health() const;
  std::string heartbeat_detail(const PlannerDropped& dropped);
  PlannerNode& node() { return *node_; }

 private:
  PlannerDaemon(std::unique_ptr<PlannerNode> node, const PlannerNodeConfig& config, MapExchange& maps,
                MissionFile& missions, StepWatch& watch);
  void announce(double plan_delay_s) const;
  std::unique_ptr<PlannerNode> node_;
  MapExchange& maps_;
  MissionFile& missions_;
  StepWatch& watch_;
  std::optional<Mission> pending_;
  std::uint64_t bad_maps_ = 0;
  PeriodGate heartbeat_;
};

}  // namespace tn::planner
