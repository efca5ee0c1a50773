// tn-tracker: the trajectory tracker. tn::control::TrackerNode (TrackerCore: Supervisor + on-manifold
// MPC, at `rate` Hz of the tn clock — in SITL the simulator's clock, tn/clock) inside a tn::node::App.
//
//   tn-tracker --config config/tracker.yaml [--vehicle config/vehicle.yaml] [--profile FILE.xml]
//              [--domain N] [--log-level L]
//
// Reads tn/trajectory (validated with tn::transport::validate_trajectory; invalid ones are counted
// and dropped; the planner publishes only verified trajectories, so a valid one is taken as
// verified), tn/odometry (the state), tn/imu (freshness and measured rates), tn/clock (time) and
// tn/heartbeat (the planner's liveness, node `planner_node`). Publishes tn/control (collective
// thrust + body rates, mode RATES) at every cycle with fresh odometry, and its own heartbeat
// (node "tn-tracker", detail "mode=… plan=… traj_ok=… traj_invalid=… … late=… late_max_ms=…
// pred_ms=… joins=… guard_trips=… far=…", and "guard: <why>" once the divergence guard tripped).
// Time, restarts and the paused clock: tracker_node.hpp. The control loop runs on the main thread
// (SCHED_FIFO 80 when realtime.enabled, set after the DDS participant and endpoints exist, so DDS
// threads are not raised) and does not allocate: the callbacks copy into fixed slots, the loop
// reuses one command message. At exit it prints one line on stdout:
//   TRACKER {"cycles": …, "commands": …, "traj_received": …, "traj_invalid": …, "traj_accepted": …,
//            "late_cycles": …, "prediction_max_ms": …, "joins": …, "guard_trips": …, …,
//            "loop_p50_us": …, "loop_p99_us": …, "loop_max_us": …, "max_tracking_error_m": …}
// Exit 0 ok, 1 failure, 2 bad input.
#include <cstdio>

#include "tn/control/tracker_node.hpp"
#include "tn/core/log.hpp"
#include "tn/node/app.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/trajectory_msg.hpp"
#include "tn/transport/validate.hpp"

namespace tt = tn::transport;
namespace tc = tn::control;

constexpr const char* kUsage =
    "usage: tn-tracker --config config/tracker.yaml [options]\n"
    "  --vehicle FILE.yaml   vehicle (default $TN_VEHICLE or config/vehicle.yaml)\n"
    "  --profile FILE.xml    DDS profiles (default $TN_DDS_PROFILE or config/dds/threadneedle.xml)\n"
    "  --domain N            DDS domain (default $TN_DDS_DOMAIN, else the profile's <domainId>, else 73)\n"
    "  --log-level L         debug|info|warn|error (info)\n"
    "  --check-config        read and check the config and vehicle files, then exit (0: valid)\n";

// main (a little over 80 lines) is the daemon's wiring list: one subscriber per topic into the node.
int main(int argc, char** argv) {
  tn::node::App app({"tn-tracker", kUsage, "config/tracker.yaml", {"profile", "domain", "log-level"}, {}});
  if (auto rc = app.parse(argc, argv)) return *rc;
  if (auto rc = app.load_vehicle()) return *rc;
  tc::TrackerOptions opt;
  if (auto s = app.load_config([&](const tn::ConfigNode& root) { return opt.load(root); }); !s.ok())
    return app.fail(2, s);
  auto node_or = tc::TrackerNode::create(app.vehicle(), opt);
  if (!node_or) return app.fail(2, node_or.status());
  tc::TrackerNode& node = **node_or;
  if (app.check_only()) return 0;  // `tn config check`: the config read and checked
  tn::log::info("MPC N = ", opt.mpc.horizon, " x ", opt.mpc.dt_s, " s at ", opt.rate_hz, " Hz; planner heartbeat '",
                opt.planner_node, "' timeout ", opt.supervisor.heartbeat_timeout_s, " s");

  if (auto rc = app.start()) return *rc;
  auto control_pub = tt::Publisher<tn_msgs::ControlCommand>::create(app.participant(), tt::topics::kControl);
  if (auto rc = app.check({&control_pub.status()})) return *rc;

  tt::OdometryGate odom_gate;  // NaN / jumps / old stamps on tn/odometry: dropped and counted (odom_invalid)
  tt::SubscriberOptions<tn_msgs::SimClock> clock_opt;
  clock_opt.validator = [](const tn_msgs::SimClock& m) { return tt::validate(m); };
  clock_opt.on_sample = [&](const tn_msgs::SimClock& m, const tt::ReceiveInfo& ri) {
    if (node.push_clock({m.stamp_ns(), m.rate_factor(), ri.source_stamp_ns, ri.receive_ns}) ==
        tc::TrackerNode::Clock::kRestarted)
      odom_gate.reset();  // a new simulation: its odometry starts over too
  };
  tt::SubscriberOptions<tn_msgs::Odometry> odom_opt;
  odom_opt.validator = [&odom_gate](const tn_msgs::Odometry& m) { return odom_gate.check(m, tt::topics::kOdometry); };
  odom_opt.on_sample = [&](const tn_msgs::Odometry& m, const tt::ReceiveInfo&) {
    node.push_odometry({m.header().stamp_ns(), tt::from_msg(m.position()), tt::from_msg(m.linear_velocity()),
                        tt::from_msg(m.orientation()).normalized(), tt::from_msg(m.angular_velocity())});
  };
  tt::SubscriberOptions<tn_msgs::Imu> imu_opt;
  imu_opt.validator = [](const tn_msgs::Imu& m) { return tt::validate(m); };
  imu_opt.on_sample = [&](const tn_msgs::Imu& m, const tt::ReceiveInfo&) {
    node.push_imu(m.header().stamp_ns(), tt::from_msg(m.angular_velocity()), tt::from_msg(m.linear_acceleration()));
  };
  tt::SubscriberOptions<tn_msgs::Trajectory> traj_opt;
  traj_opt.validator = [](const tn_msgs::Trajectory& m) { return tt::validate_trajectory(m); };
  traj_opt.on_sample = [&](const tn_msgs::Trajectory& m, const tt::ReceiveInfo&) {
    tt::TrajectoryMeta meta;
    auto t = tt::from_msg(m, &meta);
    if (!t) return;  // validated above; cannot happen
    // Only verified trajectories are published on tn/trajectory.
    node.push_trajectory({meta.plan_id, meta.start_time_ns, true, std::move(*t)});
  };
  tt::SubscriberOptions<tn_msgs::Heartbeat> hb_opt;
  hb_opt.on_sample = [&](const tn_msgs::Heartbeat& m, const tt::ReceiveInfo&) {
    if (m.node_name() == opt.planner_node) node.push_planner_heartbeat();
  };
  const auto& dp = app.participant();
  auto clock_sub = tt::Subscriber<tn_msgs::SimClock>::create(dp, tt::topics::kClock, clock_opt);
  auto odom_sub = tt::Subscriber<tn_msgs::Odometry>::create(dp, tt::topics::kOdometry, odom_opt);
  auto imu_sub = tt::Subscriber<tn_msgs::Imu>::create(dp, tt::topics::kImu, imu_opt);
  auto traj_sub = tt::Subscriber<tn_msgs::Trajectory>::create(dp, tt::topics::kTrajectory, traj_opt);
  auto hb_sub = tt::Subscriber<tn_msgs::Heartbeat>::create(dp, tt::topics::kHeartbeat, hb_opt);
  if (auto rc =
          app.check({&clock_sub.status(), &odom_sub.status(), &imu_sub.status(), &traj_sub.status(), &hb_sub.status()}))
    return *rc;

  // Real-time priority for the control loop only, after every DDS entity (and its threads) exists.
  const tn::RealtimeResult rt = tn::apply_realtime(opt.realtime, "tn-tracker control loop");
  if (opt.realtime.enabled)
    tn::log::info("realtime: SCHED_FIFO ", rt.fifo ? "on" : "refused", ", priority ", opt.realtime.priority);

  app.ready();
  tn_msgs::ControlCommand cmd_msg;
  auto dropped = [&] { return tc::TrackerDropped{traj_sub->stats().invalid, odom_sub->stats().invalid}; };
  while (!app.stopping()) {
    app.tick();
    const auto action = node.iterate(traj_sub->matched_publishers() > 0);
    if (action == tc::TrackerNode::Action::kCommand) {
      const tc::TrackerOutput& out = node.output();
      tt::fill_control(node.command_time(), out.thrust_mps2, out.body_rate_radps, tn_msgs::CONTROL_MODE_RATES,
                       out.plan_id, cmd_msg);
    }
    if (action != tc::TrackerNode::Action::kNone) (void)control_pub->publish(cmd_msg);
    if (node.heartbeat_due()) app.heartbeat(node.now(), node.health(), node.heartbeat_detail(dropped()));
  }
  app.stop(node.now(), node.heartbeat_detail(dropped()));
  node.log_summary(app.shutdown().signal(), dropped());
  std::printf("TRACKER %s\n", node.summary_json(dropped()).c_str());
  std::fflush(stdout);
  return 0;
}
