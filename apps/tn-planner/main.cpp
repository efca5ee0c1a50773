// tn-planner: receding-horizon MR-search over DDS. The logic: tn::planner::PlannerNode and
// tn/planner/planner_daemon.hpp (map thread exchange, live mission file, step watch and watchdog
// policy, debug hooks); the process: tn::node::App; the conversions: planner_msgs.hpp.
//
//   tn-planner --config config/planner_node.yaml [--planner config/planner.yaml]
//              [--vehicle config/vehicle.yaml] [--mission config/missions/maze3.yaml]
//
// Reads tn/map (→ planning DualMap on a map thread), tn/odometry, tn/mission (replaces the file's
// mission), tn/clock (when `clock: sim`). Publishes tn/trajectory (verified plans only),
// tn/planner/status (one per attempt) and tn/heartbeat. The planning thread plans; the MAIN thread
// feeds the watchdog while it is healthy. Exit: 0 on SIGINT/SIGTERM, 1 runtime, 2 input.
#include <atomic>
#include <chrono>
#include <thread>

#include "planner_msgs.hpp"
#include "tn/core/log.hpp"
#include "tn/node/app.hpp"
#include "tn/planner/planner_daemon.hpp"
#include "tn/transport/map_msgs.hpp"
#include "tn/transport/trajectory_msg.hpp"
#include "tn/transport/validate.hpp"

namespace tt = tn::transport;
namespace tp = tn::planner;

// main is one function of more than 80 lines on purpose: it is the daemon's wiring list (its topics
// and its three threads, whose lambdas share the endpoints); every decision is in tn::planner.
int main(int argc, char** argv) {
  tn::node::App app({"tn-planner",
                     "usage: tn-planner --config config/planner_node.yaml [--planner config/planner.yaml] "
                     "[--vehicle FILE] [--mission config/missions/X.yaml] [--check-config]\n",
                     "config/planner_node.yaml",
                     {"planner", "mission"},
                     {}});
  if (auto rc = app.parse(argc, argv)) return *rc;
  tp::PlannerNodeConfig cfg;
  tt::ParticipantOptions dds;  // its name: the daemon's unless `dds.name` says otherwise
  if (auto s = app.load_config([&](const tn::ConfigNode& root) { return cfg.load(root); }, dds); !s.ok())
    return app.fail(2, s);
  if (auto rc = app.load_vehicle()) return *rc;
  const tn::VehicleConfig& vehicle = app.vehicle();
  auto popt = tp::load_planner_options(tp::resolve_repo_path(app.args().get("planner", cfg.planner_config)));
  if (!popt) return app.fail(2, popt.status());
  auto plan_delay = tp::debug_plan_delay_s();
  if (!plan_delay) return app.fail(2, plan_delay.status());
  auto missions = tp::MissionFile::open(tp::resolve_repo_path(app.args().get("mission", cfg.mission)),
                                        cfg.mission_watch, {vehicle.radius_m, cfg.mission_bounds});
  if (!missions) return app.fail(2, missions.status());
  auto maps = tp::MapExchange::create(*popt, cfg.receding);
  if (!maps) return app.fail(2, maps.status());
  // Check the options before any DDS entity exists.
  if (auto probe = tp::RecedingPlanner::create(vehicle, *popt, cfg.receding); !probe)
    return app.fail(2, probe.status());
  if (app.check_only()) return 0;  // `tn config check`: every file read and checked

  if (auto rc = app.start(dds)) return *rc;
  if (auto rc = app.use_clock(cfg.clock == "sim")) return *rc;
  const tn::Clock& clock = app.clock();
  tt::SubscriberOptions<tn_msgs::OccupancyMap> om;
  om.validator = [](const tn_msgs::OccupancyMap& m) { return tt::validate(m); };
  tt::SubscriberOptions<tn_msgs::Odometry> oo;
  tt::OdometryGate odom_gate;  // NaN / jumps / old stamps: dropped and counted (odom_invalid)
  oo.validator = [&odom_gate](const tn_msgs::Odometry& m) { return odom_gate.check(m); };
  tt::SubscriberOptions<tn_msgs::Mission> ms;
  ms.validator = [](const tn_msgs::Mission& m) { return tt::validate(m); };
  const auto& dp = app.participant();
  auto sub_map = tt::Subscriber<tn_msgs::OccupancyMap>::create(dp, tt::topics::kMap, om);
  auto sub_odom = tt::Subscriber<tn_msgs::Odometry>::create(dp, tt::topics::kOdometry, oo);
  auto sub_mission = tt::Subscriber<tn_msgs::Mission>::create(dp, tt::topics::kMission, ms);
  auto pub_traj = tt::Publisher<tn_msgs::Trajectory>::create(dp, tt::topics::kTrajectory);
  auto pub_status = tt::Publisher<tn_msgs::PlannerStatus>::create(dp, tt::topics::kPlannerStatus);
  if (auto rc = app.check(
          {&sub_map.status(), &sub_odom.status(), &sub_mission.status(), &pub_traj.status(), &pub_status.status()}))
    return *rc;

  std::thread map_thread([&] {  // tn/map -> planning DualMap, off the planning thread
    while (!app.wait_for(0.002))
      if (auto m = sub_map->take_latest()) (*maps)->offer(tt::from_msg(*m, (*maps)->next_snapshot()));
  });
  std::atomic<int> exit_code{0};
  std::atomic<bool> worker_done{false};
  tp::StepWatch watch(tn::s_to_ns(popt->timeout_s + cfg.plan_deadline_margin_s), tn::s_to_ns(cfg.heartbeat_period_s));
  std::thread worker([&] {
    struct Done {  // set on every way out of the planning thread
      std::atomic<bool>& flag;
      ~Done() { flag = true; }
    } done{worker_done};
    auto daemon_or = tp::PlannerDaemon::create(vehicle, *popt, cfg, clock, **maps, *missions, watch, *plan_delay,
                                               [&](double s) { (void)app.wait_for(s); });
    if (!daemon_or) {
      tn::log::error("tn-planner: ", daemon_or.status().message());
      exit_code = 1;
      app.shutdown().request();
      return;
    }
    tp::PlannerDaemon& daemon = **daemon_or;
    app.ready();  // READY=1 once the planner exists; SIGUSR2 then blocks the main loop (the watchdog)
    tn_msgs::PlannerStatus status;
    while (!app.wait_for(1.0 / cfg.loop_rate_hz)) {
      watch.loop_iterated();
      if (!app.have_clock()) continue;
      tp::PlannerNodeInputs in;
      if (auto m = sub_mission->take_latest()) {
        in.mission = tp::mission_from_msg(*m);
        tn::log::info("tn-planner: new mission ", in.mission->id, " from ", tt::topics::kMission);
      }
      if (auto o = sub_odom->take_latest()) {
        in.odometry = tt::to_state(*o);
        in.odometry_stamp_ns = o->header().stamp_ns();
      }
      tp::PlannerNodeOutputs out = daemon.step(std::move(in), clock.now());
      if (out.plan) {
        auto msg = tt::to_msg(out.plan->traj, tp::plan_meta(*out.plan, vehicle));
        tn::Status s = msg ? pub_traj->publish(*msg) : msg.status();
        if (!s.ok()) tn::log::error("tn-planner: ", s.message());
      }
      for (const auto& st : out.status) (void)pub_status->publish(tp::fill_status(st, status));
      const tn::TimeNs now = clock.now();
      if (daemon.heartbeat_due(now))
        app.heartbeat(now, daemon.health(),
                      daemon.heartbeat_detail(
                          {sub_odom->stats().invalid, sub_map->stats().invalid, sub_mission->stats().invalid}));
    }
    app.stop(clock.now());
    tn::log::info("tn-planner: stopping after ", daemon.node().published(), " plans (", daemon.node().failures(),
                  " failures)");
  });

  // The main loop feeds the watchdog while the planning thread is healthy; while a step runs longer
  // than the heartbeat period it sends the heartbeats (the tracker takes a silent planner for a dead
  // one): RUNNING within the deadline, DEGRADED past it.
  tn::node::Watchdog watchdog;
  while (!app.wait_for(0.05)) {
    tn::node::maybe_stall("tn-planner");
    const tp::StepWatch::Check c = watch.check();
    if (!c.heartbeat.empty() && app.have_clock())
      app.heartbeat(clock.now(), c.healthy ? tn::Health::kRunning : tn::Health::kDegraded, c.heartbeat);
    watch.supervise(c, [&] { watchdog.feed(); });
  }
  // Shutdown: a running step is not waited for beyond 1 s (systemd's stop timeout is 10 s).
  for (int i = 0; i < 100 && !worker_done; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (!worker_done) {
    tn::log::warn("tn-planner: a planning step is still running at shutdown: exiting without it");
    app.exit_now(exit_code.load());
  }
  worker.join();
  map_thread.join();
  return exit_code.load();
}
