// tn-planner: receding-horizon MR-search over DDS (the logic is tn::planner::RecedingPlanner).
//
//   tn-planner --config config/planner_node.yaml [--planner config/planner.yaml]
//              [--vehicle config/vehicle.yaml] [--mission config/missions/maze3.yaml]
//
// Reads tn/map (snapshots → planning DualMap, kept up to date incrementally on a map thread so the
// planning thread never waits for it), tn/odometry, tn/mission (replaces the file's
// mission), tn/clock (SITL time when `clock: sim`). Publishes tn/trajectory (verified plans only,
// plan id, start time on the tn clock), tn/planner/status (one per attempt: stage times, R3/SE(3)
// per segment, reason) and tn/heartbeat. One planning thread does the work; it takes SCHED_FIFO
// (realtime.priority, default 60, off by default) after the participant exists, and the Planner's
// search threads, created from it, inherit that policy. Exit: 0 on SIGINT/SIGTERM, 1 runtime, 2 input.
//
// Live mission-file changes: the mission file (planner_node.yaml `mission:` or --mission) is watched
// with inotify (tn::FileWatch: its directory, so write-and-rename editors, cp and mv work; 0.1 s
// debounce). An edited file is loaded and checked (tn::planner::load_checked_mission: YAML, unknown
// keys, limits, waypoints inside a known obstacle of the current map or outside `mission_bounds`)
// and then replaces the running mission in this process; a bad edit is rejected with ONE log line
// naming the file, line and field, and the running mission goes on untouched. Optional node keys
// (not in the shipped planner_node.yaml; defaults in brackets): mission_watch [true],
// mission_bounds {min: [x, y, z], max: [x, y, z]} [none].
// After a restart (no committed plan) the first plan waits until the vehicle is at rest (odometry
// speed below receding.stop_speed): it starts at rest where the vehicle is, and the tracker brings
// the vehicle to rest on its own (it follows the last plan to its stop, or brakes).
//
// The systemd watchdog (WATCHDOG=1) is fed by the MAIN thread, not by the planning thread: it is fed
// while the planning thread is healthy, i.e. iterating (its last iteration less than 1 s ago) or
// inside a planning step that started less than its deadline ago — the planner's `timeout` plus
// `plan_deadline_margin` (planner_node.yaml, optional, default 2 s, (0, 600]). So a plan may take as
// long as its timeout allows (the shipped 60 s, far beyond WatchdogSec=2s) without the service being
// killed. A step past its deadline is ABANDONED, not waited for: its result is never published (its
// statuses go out as failed, "abandoned"), and the watchdog starves, so systemd restarts the daemon
// (the only way to stop a computation that ignores its deadline); the tracker meanwhile flies the
// committed plan to its stop. On SIGTERM the daemon waits at most 1 s for a running step, then exits
// without it. Debug hooks: SIGUSR2 stalls the main loop (the watchdog stops, as before);
// $TN_DEBUG_PLAN_DELAY_S = D makes every planning step that is due take D s longer (the planning
// thread sleeps inside the step, after its start time was fixed), so a test gets a slow plan.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "args.hpp"
#include "tn/core/file_watch.hpp"
#include "tn/core/log.hpp"
#include "tn/core/log_journal.hpp"
#include "tn/core/realtime.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/node/daemon.hpp"
#include "tn/planner/mission_check.hpp"
#include "tn/planner/planner_node.hpp"
#include "tn/planner/receding.hpp"
#include "tn/transport/map_msgs.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn/transport/trajectory_msg.hpp"
#include "tn/transport/validate.hpp"

namespace tt = tn::transport;

namespace {

int fail(int code, const tn::Status& s) { return tn::node::fail("tn-planner", code, s); }

struct NodeConfig {
  std::string planner_config = "config/planner.yaml";
  std::string mission;  // "" → wait for tn/mission
  std::string clock = "sim";
  double loop_rate_hz = 100;
  double heartbeat_period_s = 0.5;
  bool mission_watch = true;
  double plan_deadline_margin_s = 2.0;  // a planning step's deadline: planner timeout + this
  std::optional<tn::map::Aabb> mission_bounds;
  tn::planner::RecedingOptions receding;
  tn::RealtimeOptions realtime;
  tt::ParticipantOptions dds;
};

tn::Expected<NodeConfig> load_config(const std::string& path) {
  auto root = tn::ConfigNode::load_file(path);
  if (!root) return root.status();
  NodeConfig c;
  c.realtime.priority = 60;
  c.dds.name = "tn-planner";
  TN_RETURN_IF_ERROR(root->get("planner_config", c.planner_config));
  TN_RETURN_IF_ERROR(root->get("mission", c.mission));
  TN_RETURN_IF_ERROR(root->get("clock", c.clock, {"sim", "system"}));
  TN_RETURN_IF_ERROR(root->get("loop_rate", c.loop_rate_hz, tn::Range::Closed(1, 1000), "Hz"));
  TN_RETURN_IF_ERROR(root->get("heartbeat_period", c.heartbeat_period_s, tn::Range::OpenClosed(0, 10), "s"));
  TN_RETURN_IF_ERROR(root->get("mission_watch", c.mission_watch));
  TN_RETURN_IF_ERROR(root->get("plan_deadline_margin", c.plan_deadline_margin_s, tn::Range::OpenClosed(0, 600), "s"));
  if (root->has("mission_bounds")) {
    auto b = root->child("mission_bounds");
    if (!b) return b.status();
    tn::map::Aabb box;
    if (!b->has("min") || !b->has("max"))
      return tn::InvalidArgument(b->where(), ": mission_bounds needs min: [x, y, z] and max: [x, y, z] (m)");
    TN_RETURN_IF_ERROR(b->get("min", box.min, tn::Range::Closed(-1e6, 1e6), "m"));
    TN_RETURN_IF_ERROR(b->get("max", box.max, tn::Range::Closed(-1e6, 1e6), "m"));
    if (!box.valid()) return tn::InvalidArgument(b->where("max"), ": mission_bounds.max must be >= min on every axis");
    c.mission_bounds = box;
  }
  auto r = root->child("receding");
  if (!r) return r.status();
  TN_RETURN_IF_ERROR(c.receding.load(*r));
  auto rt = root->child("realtime");
  if (!rt) return rt.status();
  TN_RETURN_IF_ERROR(c.realtime.load(*rt));
  auto dds = root->child("dds");
  if (!dds) return dds.status();
  TN_RETURN_IF_ERROR(c.dds.load(*dds));
  TN_RETURN_IF_ERROR(root->finish());
  return c;
}

std::string resolve(const std::string& p) {
  if (p.empty() || p[0] == '/') return p;
  const std::string found = tn::find_repo_file(p);
  return found.empty() ? p : found;
}

tn::planner::Mission mission_from_msg(const tn_msgs::Mission& m) {
  tn::planner::Mission out;
  out.name = tn::str("tn/mission #", m.mission_id());
  out.id = m.mission_id();
  for (const auto& w : m.waypoints()) out.waypoints.emplace_back(w.x(), w.y(), w.z());
  out.speed_limit_mps = m.has_speed_limit() ? m.speed_limit_mps() : 0.0;
  return out;
}

/// $TN_DEBUG_PLAN_DELAY_S: seconds added to every planning step (0: unset); bad values are an error.
tn::Expected<double> debug_plan_delay_s() {
  const char* e = std::getenv("TN_DEBUG_PLAN_DELAY_S");
  if (e == nullptr || *e == '\0') return 0.0;
  char* end = nullptr;
  const double v = std::strtod(e, &end);
  if (end == e || *end != '\0' || !(v >= 0 && v <= 600))
    return tn::InvalidArgument("$TN_DEBUG_PLAN_DELAY_S = '", e, "' is not a delay in [0, 600] s");
  return v;
}

std::int64_t steady_ns() { return tn::SteadyClock().now(); }

/// What the main thread knows about the planning thread (it feeds the watchdog from this).
struct PlanningProgress {
  std::mutex mu;
  std::int64_t loop_ns = steady_ns();  ///< Steady time of the planning loop's last iteration.
  std::int64_t step_start_ns = 0;      ///< Steady start of the running step (0: none running).
  std::uint64_t step = 0;              ///< Number of the running (or last) step.
  std::uint64_t abandoned = 0;         ///< The step the main thread abandoned (0: none).
};

/// Published plan ids are this process's start time in microseconds (Unix) plus the planner's
/// attempt counter: they keep increasing across restarts (the tracker takes only newer ids), and
/// stay below 2^53 (exact as doubles) for centuries.
std::uint64_t plan_id_base() {
  static const std::uint64_t base = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count());
  return base;
}

void fill_status(const tn::planner::NodeStatus& n, tn_msgs::PlannerStatus& s) {
  using State = tn::planner::NodeStatus::State;
  s.header().stamp_ns(n.stamp_ns);
  s.header().frame_id("world");
  s.plan_id(n.plan_id);
  s.mission_id(n.mission_id);
  s.state(n.state == State::kSucceeded ? tn_msgs::PLANNER_STATE_SUCCEEDED
          : n.state == State::kFailed  ? tn_msgs::PLANNER_STATE_FAILED
                                       : tn_msgs::PLANNER_STATE_GOAL_REACHED);
  auto t = [&](const char* k) {
    const auto it = n.timing_s.find(k);
    return it == n.timing_s.end() ? 0.0 : it->second;
  };
  s.time_lqmt_s(t("lqmt"));
  s.time_search_s(t("search"));
  s.time_corridor_s(t("corridor"));
  s.time_se3_s(t("se3"));
  s.time_r3_s(t("r3"));
  s.time_verify_s(t("verify"));
  s.time_refine_s(t("refine"));
  s.time_total_s(n.total_s);
  s.segment_decisions().clear();
  for (bool se3 : n.segment_se3)
    s.segment_decisions().push_back(se3 ? tn_msgs::SEGMENT_DECISION_SE3 : tn_msgs::SEGMENT_DECISION_R3);
  s.reason(n.reason);
  s.recovery(n.recovery);
}

}  // namespace

int main(int argc, char** argv) {
  tn::log::set_name("tn-planner");
  auto args = tn::cli::Args::parse(argc, argv, {"config", "planner", "vehicle", "mission"}, {"help", "check-config"});
  if (!args) return fail(2, args.status());
  if (args->has("help")) {
    std::printf(
        "usage: tn-planner --config config/planner_node.yaml [--planner config/planner.yaml] [--vehicle FILE] "
        "[--mission config/missions/X.yaml] [--check-config]\n");
    return 0;
  }
  auto cfg = load_config(args->get("config", tn::find_repo_file("config/planner_node.yaml")));
  if (!cfg) return fail(2, cfg.status());
  auto vehicle = tn::load_vehicle_config(args->get("vehicle", tn::default_vehicle_config_path()));
  if (!vehicle) return fail(2, vehicle.status());
  auto popt = tn::planner::load_planner_options(resolve(args->get("planner", cfg->planner_config)));
  if (!popt) return fail(2, popt.status());
  auto plan_delay = debug_plan_delay_s();
  if (!plan_delay) return fail(2, plan_delay.status());
  const std::int64_t step_deadline_ns = tn::s_to_ns(popt->timeout_s + cfg->plan_deadline_margin_s);
  std::optional<tn::planner::Mission> file_mission;
  const std::string mission_path = resolve(args->get("mission", cfg->mission));
  tn::planner::MissionCheckOptions check_opt;
  check_opt.body_radius_m = vehicle->radius_m;
  check_opt.bounds = cfg->mission_bounds;
  if (!mission_path.empty()) {
    auto m = tn::planner::load_checked_mission(mission_path, nullptr, check_opt);
    if (!m) return fail(2, m.status());
    file_mission = *m;
  }
  std::optional<tn::FileWatch> mission_watch;
  if (!mission_path.empty() && cfg->mission_watch) {
    auto w = tn::FileWatch::create(mission_path, 0.1);
    if (!w) return fail(2, w.status());
    mission_watch.emplace(std::move(*w));
  }
  // Check the options before any DDS entity exists.
  {
    auto probe = tn::planner::RecedingPlanner::create(*vehicle, *popt, cfg->receding);
    if (!probe) return fail(2, probe.status());
  }
  if (args->has("check-config")) return 0;  // `tn config check`: every file read and checked

  auto stop = tt::ShutdownFlag::install();
  if (!stop) return fail(1, stop.status());
  tn::node::install_stall_hook();
  tn::log::info(
      "tn-planner: debug stall hook: SIGUSR2 blocks the main loop, which feeds the watchdog, for "
      "$TN_DEBUG_STALL_S s (default 3)");
  auto dp = tt::Participant::create(cfg->dds);
  if (!dp) return fail(2, dp.status());

  const bool sim_clock = cfg->clock == "sim";
  tn::ManualClock manual_clock;
  tn::SystemClock system_clock;
  const tn::Clock& clock = sim_clock ? static_cast<const tn::Clock&>(manual_clock) : system_clock;
  std::atomic<bool> have_clock{!sim_clock};

  tt::SubscriberOptions<tn_msgs::SimClock> oc;
  oc.validator = [](const tn_msgs::SimClock& m) { return tt::validate(m); };
  oc.on_sample = [&](const tn_msgs::SimClock& m, const tt::ReceiveInfo&) {
    manual_clock.set(m.stamp_ns());
    have_clock = true;
  };
  tt::SubscriberOptions<tn_msgs::OccupancyMap> om;
  om.validator = [](const tn_msgs::OccupancyMap& m) { return tt::validate(m); };
  tt::SubscriberOptions<tn_msgs::Odometry> oo;
  tt::OdometryGate odom_gate;  // NaN / jumps / old stamps: dropped and counted (odom_invalid)
  oo.validator = [&odom_gate](const tn_msgs::Odometry& m) { return odom_gate.check(m); };
  tt::SubscriberOptions<tn_msgs::Mission> ms;
  ms.validator = [](const tn_msgs::Mission& m) { return tt::validate(m); };
  auto sub_clock = tt::Subscriber<tn_msgs::SimClock>::create(*dp, tt::topics::kClock, oc);
  auto sub_map = tt::Subscriber<tn_msgs::OccupancyMap>::create(*dp, tt::topics::kMap, om);
  auto sub_odom = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry, oo);
  auto sub_mission = tt::Subscriber<tn_msgs::Mission>::create(*dp, tt::topics::kMission, ms);
  auto pub_traj = tt::Publisher<tn_msgs::Trajectory>::create(*dp, tt::topics::kTrajectory);
  auto pub_status = tt::Publisher<tn_msgs::PlannerStatus>::create(*dp, tt::topics::kPlannerStatus);
  auto pub_hb = tt::Publisher<tn_msgs::Heartbeat>::create(*dp, tt::topics::kHeartbeat);
  for (const tn::Status& s : {sub_clock.status(), sub_map.status(), sub_odom.status(), sub_mission.status(),
                              pub_traj.status(), pub_status.status(), pub_hb.status()})
    if (!s.ok()) return fail(1, s);

  // Map thread: tn/map -> planning DualMap off the planning thread, updated incrementally from what
  // changed since the previous map (tn::planner::PlanningMapIngest). The planning thread takes the
  // newest finished map (an older unfetched one is replaced) and hands the maps it replaces back
  // (slot.spare), so that in the steady state maps and snapshots reuse their storage.
  struct MapSlot {
    std::mutex mu;
    std::optional<tn::map::DualMap> map;
    std::optional<tn::map::DualMap> spare;                       // storage for the next map
    std::shared_ptr<const tn::map::OccupancySnapshot> snapshot;  // newest valid one (mission checks)
    std::uint64_t built = 0, bad = 0, replaced = 0;
    std::string last_error;
  } slot;
  auto ingest = tn::planner::PlanningMapIngest::create(*popt, cfg->receding);
  if (!ingest) return fail(2, ingest.status());
  std::thread mapper_thread([&] {
    // Two snapshots alternate: one published in the slot, one converted into (recycled once no
    // one else holds it any more).
    std::shared_ptr<tn::map::OccupancySnapshot> next, published;
    tn::map::DualMap built;
    while (!(*stop)->wait_for(0.002)) {
      auto m = sub_map->take_latest();
      if (!m) continue;
      if (!next || next.use_count() > 1) next = std::make_shared<tn::map::OccupancySnapshot>();
      {
        std::lock_guard<std::mutex> lock(slot.mu);
        if (slot.spare) {
          built = std::move(*slot.spare);
          slot.spare.reset();
        }
      }
      tn::Status st = tt::from_msg(*m, *next);
      if (st.ok()) st = ingest->ingest(*next, built);
      std::lock_guard<std::mutex> lock(slot.mu);
      if (st.ok()) {
        slot.snapshot = next;
        if (slot.map) {
          ++slot.replaced;
          slot.spare = std::move(slot.map);
        }
        slot.map = std::move(built);
        built = tn::map::DualMap{};
        ++slot.built;
        std::swap(next, published);
      } else {
        ++slot.bad;
        slot.last_error = st.message();
        tn::log::warn("tn-planner: map dropped: ", slot.last_error);
      }
    }
  });

  std::atomic<int> exit_code{0};
  PlanningProgress progress;
  std::atomic<bool> worker_done{false};
  std::atomic<std::uint64_t> hb_seq{0};  // heartbeats of this process (planning and main thread)
  std::thread worker([&] {
    struct Done {  // set on every way out of the planning thread
      std::atomic<bool>& flag;
      ~Done() { flag = true; }
    } done{worker_done};
    // Real-time priority for the planning thread; the Planner's search threads are created below,
    // from this thread, and inherit its policy (pthread's default PTHREAD_INHERIT_SCHED).
    if (cfg->realtime.enabled) {
      const tn::RealtimeResult rt = tn::apply_realtime(cfg->realtime, "tn-planner planning");
      if (rt.fifo)
        tn::log::info("tn-planner: realtime: SCHED_FIFO ", cfg->realtime.priority,
                      " for the planning thread (the search threads inherit it)");
    }
    auto node_or = tn::planner::PlannerNode::create(*vehicle, *popt, cfg->receding, clock, plan_id_base());
    if (!node_or) {
      tn::log::error("tn-planner: ", node_or.status().message());
      exit_code = 1;
      (*stop)->request();
      return;
    }
    tn::planner::PlannerNode& node = **node_or;
    // The debug hook: a step that plans takes *plan_delay s longer (its start time is fixed from the
    // step's `now`, as for any slow plan).
    if (*plan_delay > 0) node.set_before_step([&](tn::TimeNs) { (void)(*stop)->wait_for(*plan_delay); });
    tn::log::info("tn-planner: published plan ids are ", plan_id_base(), " + the attempt number");
    std::optional<tn::planner::Mission> pending_mission = file_mission;
    tn_msgs::PlannerStatus status;
    tn_msgs::Heartbeat hb;
    std::uint64_t bad_maps = 0;
    tn::TimeNs last_hb = 0;
    bool hb_once = false;
    std::uint64_t file_changes = 0, file_rejected = 0;
    if (mission_watch)
      tn::log::info("tn-planner: pid ", ::getpid(), ", watching the mission file ", mission_path, " for changes");
    else
      tn::log::info("tn-planner: pid ", ::getpid());
    const double period = 1.0 / cfg->loop_rate_hz;
    if (*plan_delay > 0)
      tn::log::warn("tn-planner: debug plan delay hook: $TN_DEBUG_PLAN_DELAY_S = ", *plan_delay,
                    " s added to every planning step");
    tn::log::info("tn-planner: a planning step's deadline is ", tn::ns_to_s(step_deadline_ns),
                  " s (planner timeout + plan_deadline_margin); the main thread feeds the watchdog");
    tn::node::notify("READY=1");
    while (!(*stop)->wait_for(period)) {
      {
        std::lock_guard<std::mutex> lock(progress.mu);
        progress.loop_ns = steady_ns();
      }
      if (!have_clock) continue;
      tn::TimeNs now = clock.now();
      tn::planner::PlannerNodeInputs in;
      in.mission = std::move(pending_mission);
      pending_mission.reset();
      if (auto m = sub_mission->take_latest()) {
        in.mission = mission_from_msg(*m);
        tn::log::info("tn-planner: new mission ", in.mission->id, " from ", tt::topics::kMission);
      }
      if (mission_watch && mission_watch->poll()) {
        // The mission file changed: load, check against the newest map, apply, or reject with one line.
        ++file_changes;
        std::shared_ptr<const tn::map::OccupancySnapshot> snap;
        {
          std::lock_guard<std::mutex> lock(slot.mu);
          snap = slot.snapshot;
        }
        auto m = tn::planner::load_checked_mission(mission_path, snap.get(), check_opt);
        if (m) {
          const Eigen::Vector3d& g = m->waypoints.back();
          tn::log::info("tn-planner: mission file ", mission_path, " changed: applied mission '", m->name, "' (id ",
                        m->id, ", ", m->waypoints.size(), " waypoints, goal (", g.x(), ", ", g.y(), ", ", g.z(),
                        ")) in the running process");
          in.mission = std::move(*m);
        } else {
          ++file_rejected;
          node.note_error(m.status().message());
          tn::log::warn("tn-planner: mission file change rejected, the running mission '",
                        node.receding().mission().name, "' goes on: ", m.status().message());
        }
      }
      if (auto o = sub_odom->take_latest()) {
        in.odometry = tt::to_state(*o);
        in.odometry_stamp_ns = o->header().stamp_ns();
      }
      {
        std::lock_guard<std::mutex> lock(slot.mu);
        in.map.swap(slot.map);
        bad_maps = slot.bad;
        if (!slot.last_error.empty()) node.note_error(slot.last_error);
      }
      std::uint64_t step = 0;
      {
        std::lock_guard<std::mutex> lock(progress.mu);
        progress.step_start_ns = steady_ns();
        step = ++progress.step;
      }
      tn::planner::PlannerNodeOutputs out = node.tick(std::move(in), now);
      bool abandoned = false;
      {
        std::lock_guard<std::mutex> lock(progress.mu);
        abandoned = progress.abandoned == step;
        progress.step_start_ns = 0;
        progress.loop_ns = steady_ns();
      }
      if (abandoned) {
        // Past its deadline the main thread gave it up: nothing of it is published as a success.
        tn::log::error("tn-planner: step ", step, " returned after it was abandoned",
                       out.plan ? ": its plan is dropped, not published" : "");
        out.plan.reset();
        for (auto& st : out.status) {
          st.state = tn::planner::NodeStatus::State::kFailed;
          st.reason = tn::str("[abandoned] the step ran past its deadline (", tn::ns_to_s(step_deadline_ns), " s)",
                              st.reason.empty() ? "" : "; ", st.reason);
        }
      }
      if (out.replaced_map) {
        std::lock_guard<std::mutex> lock(slot.mu);
        slot.spare = std::move(out.replaced_map);
      }
      if (out.plan) {
        tt::TrajectoryMeta meta;
        meta.stamp_ns = out.plan->stamp_ns;
        meta.plan_id = out.plan->plan_id;
        meta.start_time_ns = out.plan->start_time_ns;
        meta.body_radius_m = vehicle->radius_m;
        meta.body_half_height_m = vehicle->half_height_m;
        meta.v_max_mps = out.plan->v_max_mps;
        meta.a_max_mps2 = vehicle->a_max_mps2;
        meta.j_max_mps3 = vehicle->j_max_mps3;
        auto msg = tt::to_msg(out.plan->traj, meta);
        tn::Status s = msg ? pub_traj->publish(*msg) : msg.status();
        if (!s.ok()) tn::log::error("tn-planner: ", s.message());
      }
      for (const auto& st : out.status) {
        fill_status(st, status);
        (void)pub_status->publish(status);
      }
      now = clock.now();
      if (!hb_once || now - last_hb >= tn::s_to_ns(cfg->heartbeat_period_s) || now < last_hb) {
        last_hb = now;
        hb_once = true;
        node.set_extra_detail(tn::str("bad_maps ", bad_maps, " mission_file ", file_changes - file_rejected, "/",
                                      file_changes, " odom_invalid ", sub_odom->stats().invalid, " map_invalid ",
                                      sub_map->stats().invalid, " mission_invalid ", sub_mission->stats().invalid));
        const auto state = node.starting()   ? tn_msgs::NODE_STATE_STARTING
                           : node.degraded() ? tn_msgs::NODE_STATE_DEGRADED
                                             : tn_msgs::NODE_STATE_RUNNING;
        tt::fill_node_heartbeat(now, "tn-planner", state, ++hb_seq, node.heartbeat_detail(), hb);
        (void)pub_hb->publish(hb);
      }
    }
    tn::node::notify("STOPPING=1");
    tt::fill_node_heartbeat(clock.now(), "tn-planner", tn_msgs::NODE_STATE_STOPPING, ++hb_seq, "shutdown", hb);
    (void)pub_hb->publish(hb);
    (void)pub_hb->wait_for_acknowledgments(0.5);
    tn::log::info("tn-planner: stopping after ", node.published(), " plans (", node.failures(), " failures)");
  });

  // The main loop: feeds the watchdog while the planning thread is healthy (see the top comment).
  // While a step runs longer than the heartbeat period, the main loop sends the heartbeats (the
  // tracker takes a silent planner for a dead one): RUNNING within the deadline, DEGRADED past it.
  tn::node::Watchdog watchdog;
  constexpr std::int64_t kLoopStallNs = 1'000'000'000;  // the planning loop outside a step
  const std::int64_t hb_period_ns = tn::s_to_ns(cfg->heartbeat_period_s);
  std::int64_t last_main_hb = 0;
  tn_msgs::Heartbeat main_hb;
  bool starving = false;
  while (!(*stop)->wait_for(0.05)) {
    tn::node::maybe_stall("tn-planner");
    bool healthy = true;
    std::string why, hb_detail;
    {
      std::lock_guard<std::mutex> lock(progress.mu);
      const std::int64_t now = steady_ns();
      if (progress.step_start_ns != 0) {
        const std::int64_t ran = now - progress.step_start_ns;
        if (ran >= hb_period_ns && now - last_main_hb >= hb_period_ns) {
          last_main_hb = now;
          hb_detail = tn::str("planning step ", progress.step, " running for ", tn::ns_to_s(ran), " s (deadline ",
                              tn::ns_to_s(step_deadline_ns), " s)");
        }
        healthy = ran <= step_deadline_ns;
        if (!healthy && progress.abandoned != progress.step) {
          progress.abandoned = progress.step;
          tn::log::error("tn-planner: planning step ", progress.step, " abandoned: running for ", tn::ns_to_s(ran),
                         " s, past its deadline of ", tn::ns_to_s(step_deadline_ns),
                         " s (planner timeout + plan_deadline_margin); its result will not be published and the "
                         "watchdog is no longer fed");
        }
        if (!healthy) why = tn::str("step ", progress.step, " past its deadline");
      } else if (now - progress.loop_ns > kLoopStallNs) {
        healthy = false;
        why = tn::str("the planning loop has not iterated for ", tn::ns_to_s(now - progress.loop_ns), " s");
      }
    }
    if (!hb_detail.empty() && have_clock) {
      tt::fill_node_heartbeat(clock.now(), "tn-planner",
                              healthy ? tn_msgs::NODE_STATE_RUNNING : tn_msgs::NODE_STATE_DEGRADED, ++hb_seq,
                              healthy ? hb_detail : hb_detail + ", abandoned past its deadline", main_hb);
      (void)pub_hb->publish(main_hb);
    }
    if (healthy) {
      if (starving) tn::log::info("tn-planner: the planning thread is healthy again: feeding the watchdog");
      starving = false;
      watchdog.feed();
    } else if (!starving) {
      starving = true;
      tn::log::error("tn-planner: not feeding the watchdog: ", why);
    }
  }
  // Shutdown: a running step is not waited for beyond 1 s (systemd's stop timeout is 10 s).
  for (int i = 0; i < 100 && !worker_done; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (!worker_done) {
    tn::log::warn("tn-planner: a planning step is still running at shutdown: exiting without it");
    tn::node::notify("STOPPING=1");
    std::fflush(nullptr);
    std::_Exit(exit_code.load());
  }
  worker.join();
  mapper_thread.join();
  return exit_code.load();
}
