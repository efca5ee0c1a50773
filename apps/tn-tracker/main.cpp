// tn-tracker: the trajectory tracker. tn::control::TrackerCore (Supervisor + on-manifold MPC) at
// `rate` Hz of the tn clock — in SITL the simulator's clock (tn/clock → a tn::ManualClock).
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
// Time: each cycle's "now" is the newest tn/clock sample extrapolated by the time since it was
// sent, and its command is computed for when it is expected to take effect (now + the smoothed
// compute and transport times + delay.command_latency; tn::control::DelayEstimator, delay.hpp):
// the MPC predicts the odometry forward to then, so a late cycle does not act on stale state.
// The control loop runs on the main thread (SCHED_FIFO 80 when realtime.enabled, set after the DDS
// participant and endpoints exist, so DDS threads are not raised) and does not allocate: the DDS
// callbacks copy into fixed slots, the loop reuses one command message.
// While the sim clock is paused (rate_factor 0) the last command is re-sent at every clock sample,
// so a best-effort command lost before the driver matched cannot stall the start.
// A sim clock that goes back by more than 0.1 s is a new simulation: the tracker resets itself.
// At exit it prints one line on stdout:
//   TRACKER {"cycles": …, "commands": …, "traj_received": …, "traj_invalid": …, "traj_accepted": …,
//            "late_cycles": …, "prediction_max_ms": …, "joins": …, "guard_trips": …, …,
//            "loop_p50_us": …, "loop_p99_us": …, "loop_max_us": …, "max_tracking_error_m": …}
// Exit 0 ok, 1 failure, 2 bad input.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "args.hpp"
#include "tn/control/tracker_core.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/log.hpp"
#include "tn/core/log_journal.hpp"
#include "tn/core/realtime.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/node/daemon.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn/transport/topics.hpp"
#include "tn/transport/trajectory_msg.hpp"
#include "tn/transport/validate.hpp"

namespace {

namespace tt = tn::transport;
namespace tc = tn::control;
constexpr const char* kNode = "tn-tracker";

int fail(int code, const tn::Status& s) { return tn::node::fail("tn-tracker", code, s); }

void usage(FILE* out) {
  std::fprintf(out,
               "usage: tn-tracker --config config/tracker.yaml [options]\n"
               "  --vehicle FILE.yaml   vehicle (default $TN_VEHICLE or config/vehicle.yaml)\n"
               "  --profile FILE.xml    DDS profiles (default $TN_DDS_PROFILE or config/dds/threadneedle.xml)\n"
               "  --domain N            DDS domain (default $TN_DDS_DOMAIN, else the profile's <domainId>, else 73)\n"
               "  --log-level L         debug|info|warn|error (info)\n"
               "  --check-config        read and check the config and vehicle files, then exit (0: valid)\n");
}

using tn::node::resolve_path;

/// Everything the DDS callbacks hand to the control loop (fixed-size slots; the trajectory slot
/// is the only one that allocates, on its DDS thread).
struct Inbox {
  std::mutex mu;
  std::condition_variable cv;
  // clock
  tn::TimeNs clock_ns = 0;
  double rate_factor = 0;
  std::uint64_t clock_seq = 0;
  tn::TimeNs clock_sent_ns = 0,
             clock_received_ns = 0;  ///< The newest sample's DDS source / receive times (system clock).
  bool clock_restarted = false;      ///< The clock went back by more than 0.1 s: a new simulation.
  // state
  tc::OdometryInput odom;
  std::uint64_t odom_seq = 0;
  tn::TimeNs imu_stamp = 0;
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  ///< specific force, body [m/s²]
  std::uint64_t imu_seq = 0;
  // planner
  std::optional<tc::PlannedTrajectory> trajectory;
  std::uint64_t traj_received = 0;
  std::uint64_t planner_heartbeats = 0;
};

/// Fixed-capacity store of loop durations for the exit summary (no allocation in the loop).
class LoopTimes {
 public:
  explicit LoopTimes(std::size_t capacity) : v_(capacity) {}
  void add(double us) {
    v_[n_ % v_.size()] = static_cast<float>(us);
    ++n_;
    max_ = std::max(max_, us);
  }
  /// p-quantile over the stored window (call off the loop: copies and sorts).
  double quantile(double p) const {
    const std::size_t n = std::min(n_, v_.size());
    if (n == 0) return 0;
    std::vector<float> s(v_.begin(), v_.begin() + static_cast<std::ptrdiff_t>(n));
    const std::size_t k = std::min(n - 1, static_cast<std::size_t>(p * static_cast<double>(n)));
    std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(k), s.end());
    return s[k];
  }
  double max() const { return max_; }
  std::size_t count() const { return n_; }

 private:
  std::vector<float> v_;
  std::size_t n_ = 0;
  double max_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  tn::log::set_name(kNode);
  auto args = tn::cli::Args::parse(argc, argv, {"config", "vehicle", "profile", "domain", "log-level"},
                                   {"help", "check-config"});
  if (!args) return fail(2, args.status());
  if (args->has("help")) {
    usage(stdout);
    return 0;
  }
  if (!args->positional().empty())
    return fail(2, tn::InvalidArgument("unexpected argument '", args->positional()[0], "'"));
  if (args->has("log-level")) {
    auto lvl = tn::log::parse_level(args->get("log-level"));
    if (!lvl) return fail(2, lvl.status());
    tn::log::set_level(*lvl);
  }

  // --- configuration
  const std::string vehicle_path = args->has("vehicle") ? args->get("vehicle") : tn::default_vehicle_config_path();
  auto vehicle = tn::load_vehicle_config(vehicle_path);
  if (!vehicle) return fail(2, vehicle.status());
  tc::TrackerOptions opt;
  {
    auto root = tn::ConfigNode::load_file(resolve_path(args->get("config", "config/tracker.yaml")));
    if (!root) return fail(2, root.status());
    if (auto s = opt.load(*root); !s.ok()) return fail(2, s);
    if (auto s = root->finish(); !s.ok()) return fail(2, s);
  }
  auto core = tc::TrackerCore::create(*vehicle, opt);
  if (!core) return fail(2, core.status());
  if (args->has("check-config")) return 0;  // `tn config check`: the config read and checked
  tn::log::info("MPC N = ", opt.mpc.horizon, " x ", opt.mpc.dt_s, " s at ", opt.rate_hz, " Hz; planner heartbeat '",
                opt.planner_node, "' timeout ", opt.supervisor.heartbeat_timeout_s, " s");

  // --- DDS
  auto stop = tt::ShutdownFlag::install();
  if (!stop) return fail(1, stop.status());
  tt::ParticipantOptions popt;
  popt.profile_file = args->get("profile");
  auto domain = args->integer("domain", -1);
  if (!domain) return fail(2, domain.status());
  popt.domain_id = *domain;
  popt.name = kNode;
  auto dp = tt::Participant::create(popt);
  if (!dp) return fail(2, dp.status());
  auto control_pub = tt::Publisher<tn_msgs::ControlCommand>::create(*dp, tt::topics::kControl);
  if (!control_pub) return fail(1, control_pub.status());
  auto hb_pub = tt::Publisher<tn_msgs::Heartbeat>::create(*dp, tt::topics::kHeartbeat);
  if (!hb_pub) return fail(1, hb_pub.status());

  Inbox in;
  tt::OdometryGate odom_gate;  // NaN / jumps / old stamps on tn/odometry: dropped and counted (odom_invalid)
  tn::ManualClock clock;       // the tn clock of this process: the sim clock in SITL

  tt::SubscriberOptions<tn_msgs::SimClock> clock_opt;
  clock_opt.validator = [](const tn_msgs::SimClock& m) { return tt::validate(m); };
  clock_opt.on_sample = [&](const tn_msgs::SimClock& m, const tt::ReceiveInfo& ri) {
    {
      std::lock_guard<std::mutex> lock(in.mu);
      if (m.stamp_ns() + tn::kNsPerSec / 10 < in.clock_ns) {
        in.clock_restarted = true;  // a new simulation (driver restarted)
        odom_gate.reset();          // its odometry starts over too
      } else if (m.stamp_ns() < in.clock_ns) {
        return;  // best effort may reorder: time never goes back
      }
      in.clock_ns = m.stamp_ns();
      in.rate_factor = m.rate_factor();
      in.clock_sent_ns = ri.source_stamp_ns;
      in.clock_received_ns = ri.receive_ns;
      ++in.clock_seq;
    }
    clock.set(m.stamp_ns());
    in.cv.notify_one();
  };
  tt::SubscriberOptions<tn_msgs::Odometry> odom_opt;
  odom_opt.validator = [&odom_gate](const tn_msgs::Odometry& m) { return odom_gate.check(m, tt::topics::kOdometry); };
  odom_opt.on_sample = [&](const tn_msgs::Odometry& m, const tt::ReceiveInfo&) {
    std::lock_guard<std::mutex> lock(in.mu);
    in.odom.stamp = m.header().stamp_ns();
    in.odom.p = tt::from_msg(m.position());
    in.odom.v = tt::from_msg(m.linear_velocity());
    in.odom.q = tt::from_msg(m.orientation()).normalized();
    in.odom.w = tt::from_msg(m.angular_velocity());
    ++in.odom_seq;
  };
  tt::SubscriberOptions<tn_msgs::Imu> imu_opt;
  imu_opt.validator = [](const tn_msgs::Imu& m) { return tt::validate(m); };
  imu_opt.on_sample = [&](const tn_msgs::Imu& m, const tt::ReceiveInfo&) {
    std::lock_guard<std::mutex> lock(in.mu);
    in.imu_stamp = m.header().stamp_ns();
    in.gyro = tt::from_msg(m.angular_velocity());
    in.accel = tt::from_msg(m.linear_acceleration());
    ++in.imu_seq;
  };
  tt::SubscriberOptions<tn_msgs::Trajectory> traj_opt;
  traj_opt.validator = [](const tn_msgs::Trajectory& m) { return tt::validate_trajectory(m); };
  traj_opt.on_sample = [&](const tn_msgs::Trajectory& m, const tt::ReceiveInfo&) {
    tt::TrajectoryMeta meta;
    auto t = tt::from_msg(m, &meta);
    if (!t) return;  // validated above; cannot happen
    tc::PlannedTrajectory p;
    p.plan_id = meta.plan_id;
    p.start_time = meta.start_time_ns;
    p.verified = true;  // only verified trajectories are published on tn/trajectory
    p.traj = std::move(*t);
    std::lock_guard<std::mutex> lock(in.mu);
    in.trajectory = std::move(p);
    ++in.traj_received;
  };
  tt::SubscriberOptions<tn_msgs::Heartbeat> hb_opt;
  hb_opt.on_sample = [&](const tn_msgs::Heartbeat& m, const tt::ReceiveInfo&) {
    if (m.node_name() != opt.planner_node) return;
    std::lock_guard<std::mutex> lock(in.mu);
    ++in.planner_heartbeats;
  };
  auto clock_sub = tt::Subscriber<tn_msgs::SimClock>::create(*dp, tt::topics::kClock, clock_opt);
  auto odom_sub = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry, odom_opt);
  auto imu_sub = tt::Subscriber<tn_msgs::Imu>::create(*dp, tt::topics::kImu, imu_opt);
  auto traj_sub = tt::Subscriber<tn_msgs::Trajectory>::create(*dp, tt::topics::kTrajectory, traj_opt);
  auto hb_sub = tt::Subscriber<tn_msgs::Heartbeat>::create(*dp, tt::topics::kHeartbeat, hb_opt);
  for (const tn::Status* s :
       {&clock_sub.status(), &odom_sub.status(), &imu_sub.status(), &traj_sub.status(), &hb_sub.status()})
    if (!s->ok()) return fail(1, *s);

  // Real-time priority for the control loop only, after every DDS entity (and its threads) exists.
  const tn::RealtimeResult rt = tn::apply_realtime(opt.realtime, "tn-tracker control loop");
  if (opt.realtime.enabled)
    tn::log::info("realtime: SCHED_FIFO ", rt.fifo ? "on" : "refused", ", priority ", opt.realtime.priority);

  tn::node::notify("READY=1");

  // --- control loop
  tn_msgs::ControlCommand cmd_msg;
  tn_msgs::Heartbeat hb;
  std::uint64_t hb_seq = 0;
  char detail[512];
  LoopTimes times(1 << 16);
  std::uint64_t seen_clock = 0, seen_odom = 0, seen_imu = 0, seen_hb = 0;
  std::uint64_t traj_received = 0;
  bool have_command = false, first_tick = true;
  tn::TimeNs next_tick = 0;
  tc::Mode last_mode = tc::Mode::kBrakeHover;
  bool logged_mode = false;
  const auto hb_period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(opt.heartbeat_period_s));
  auto next_hb = std::chrono::steady_clock::now();
  const tn::TimeNs period = core->period_ns();
  tc::DelayEstimator delay(opt.delay);
  tn::SystemClock sys_clock;

  auto send_heartbeat = [&](tn_msgs::NodeState state) {
    const auto& st = core->stats();
    const int n = std::snprintf(
        detail, sizeof(detail),
        "mode=%s plan=%llu traj_ok=%llu traj_invalid=%llu traj_rejected=%llu cycles=%llu odom_invalid=%llu "
        "late=%llu late_max_ms=%.1f pred_ms=%.2f joins=%llu guard_trips=%llu far=%llu",
        tc::to_string(core->output().mode), static_cast<unsigned long long>(core->output().plan_id),
        static_cast<unsigned long long>(st.trajectories_accepted),
        static_cast<unsigned long long>(traj_sub->stats().invalid),
        static_cast<unsigned long long>(st.trajectories_rejected), static_cast<unsigned long long>(st.steps),
        static_cast<unsigned long long>(odom_sub->stats().invalid), static_cast<unsigned long long>(st.late_cycles),
        1e3 * st.prediction_max_s, st.commands ? 1e3 * st.prediction_sum_s / static_cast<double>(st.commands) : 0.0,
        static_cast<unsigned long long>(st.joins), static_cast<unsigned long long>(st.guard_trips),
        static_cast<unsigned long long>(st.far_rejections));
    if (st.guard_trips > 0 && n > 0 && static_cast<std::size_t>(n) < sizeof(detail))
      std::snprintf(detail + n, sizeof(detail) - static_cast<std::size_t>(n), " guard: %s", core->guard_reason());
    tt::fill_heartbeat(clock.now(), kNode, state, hb_seq++, detail, hb);
    (void)hb_pub->publish(hb);
    tn::node::notify("WATCHDOG=1");
  };

  tn::node::install_stall_hook();
  const auto started = std::chrono::steady_clock::now();
  while (!(*stop)->requested()) {
    tn::node::maybe_stall("tn-tracker");
    std::optional<tc::PlannedTrajectory> traj;
    std::uint64_t planner_hb = 0;
    tc::OdometryInput odom;
    bool new_odom = false, new_imu = false;
    tn::TimeNs imu_stamp = 0;
    Eigen::Vector3d gyro, accel;
    double rate_factor = 0;
    bool new_clock = false, restarted = false;
    tn::TimeNs clock_ns = 0, clock_sent = 0, clock_received = 0;
    {
      std::unique_lock<std::mutex> lock(in.mu);
      in.cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return in.clock_seq != seen_clock; });
      new_clock = in.clock_seq != seen_clock;
      seen_clock = in.clock_seq;
      rate_factor = in.rate_factor;
      clock_ns = in.clock_ns;
      clock_sent = in.clock_sent_ns;
      clock_received = in.clock_received_ns;
      restarted = in.clock_restarted;
      in.clock_restarted = false;
      if (restarted) {  // drop what belongs to the old simulation
        in.trajectory.reset();
        seen_odom = in.odom_seq;
        seen_imu = in.imu_seq;
      }
      if (in.trajectory) {
        traj = std::move(in.trajectory);
        in.trajectory.reset();
      }
      traj_received = in.traj_received;
      planner_hb = in.planner_heartbeats - seen_hb;
      seen_hb = in.planner_heartbeats;
      if (in.odom_seq != seen_odom) {
        odom = in.odom;
        seen_odom = in.odom_seq;
        new_odom = true;
      }
      if (in.imu_seq != seen_imu) {
        imu_stamp = in.imu_stamp;
        gyro = in.gyro;
        accel = in.accel;
        seen_imu = in.imu_seq;
        new_imu = true;
      }
    }
    if (restarted) delay.reset();
    if (new_clock) delay.clock_sample(clock_ns, clock_sent, clock_received, rate_factor);
    const tn::TimeNs tick_now = clock.now();            // the newest sample: the cycle grid
    const tn::TimeNs now = delay.now(sys_clock.now());  // extrapolated: the cycle's time
    if (restarted) {
      tn::log::warn("sim clock went back to t = ", tn::ns_to_s(now), " s: a new simulation, tracker reset");
      core->reset();
      first_tick = true;
      have_command = false;
    }
    if (planner_hb > 0) core->planner_heartbeat(now);
    if (traj) {
      const std::uint64_t id = traj->plan_id;
      const tc::SubmitResult r = core->submit(std::move(*traj), now);
      if (r == tc::SubmitResult::kAccepted)
        tn::log::info("trajectory plan ", id, " accepted at t = ", tn::ns_to_s(now), " s");
      else
        tn::log::warn("trajectory plan ", id, " rejected: ", tc::to_string(r));
    }
    if (new_odom) core->set_odometry(odom);
    if (new_imu) core->set_imu(imu_stamp, gyro, accel);

    // The first command starts a paused SITL clock: hold it (at most 5 s wall) until a planner's
    // tn/trajectory writer has matched, so its first plan is not late (over UDP discovery takes
    // ~1 s; a plan received 0.4 s sim after its start made the MPC dive into the floor). A running
    // clock (a restart mid-flight) is commanded at once: braking beats the driver's hover drift.
    const bool hold_start = !have_command && rate_factor == 0.0 && traj_sub->matched_publishers() == 0 &&
                            std::chrono::steady_clock::now() - started < std::chrono::seconds(5);
    if (new_clock && core->has_odometry() && !hold_start) {
      if (first_tick) {
        next_tick = (tick_now + period - 1) / period * period;  // on the grid of the period
        if (next_tick < tick_now) next_tick += period;
        first_tick = false;
      }
      if (tick_now >= next_tick) {
        tn::Stopwatch sw;
        const std::uint64_t joins_before = core->stats().joins;
        const tc::TrackerOutput& out = core->step(now, delay.apply_at(now));
        if (out.valid) {
          tt::fill_control(now, out.thrust_mps2, out.body_rate_radps, tn_msgs::CONTROL_MODE_RATES, out.plan_id,
                           cmd_msg);
          (void)control_pub->publish(cmd_msg);
          have_command = true;
        }
        const double elapsed_s = sw.elapsed_s();
        delay.cycle_done(elapsed_s);
        times.add(elapsed_s * 1e6);
        if (out.guard_tripped) tn::log::warn("divergence guard: ", core->guard_reason(), ": braking to a hover");
        if (core->stats().joins != joins_before)
          tn::log::info("plan ", out.plan_id, " joined from the vehicle ", core->stats().last_join_position_m, " m / ",
                        core->stats().last_join_velocity_mps, " m/s off it, over ", core->stats().last_join_time_s,
                        " s");
        next_tick += period * ((tick_now - next_tick) / period + 1);
        if (!logged_mode || out.mode != last_mode) {
          tn::log::info("mode ", tc::to_string(out.mode), " (", tc::to_string(out.reason),
                        ") at t = ", tn::ns_to_s(now), " s, plan ", out.plan_id);
          last_mode = out.mode;
          logged_mode = true;
        }
      } else if (rate_factor == 0.0 && have_command) {
        (void)control_pub->publish(cmd_msg);  // paused sim: keep offering the last command
      }
    }
    const auto wall = std::chrono::steady_clock::now();
    if (wall >= next_hb) {
      const bool degraded = !core->output().valid || !core->output().imu_fresh;
      send_heartbeat(core->stats().steps == 0 ? tn_msgs::NODE_STATE_STARTING
                     : degraded               ? tn_msgs::NODE_STATE_DEGRADED
                                              : tn_msgs::NODE_STATE_RUNNING);
      next_hb = std::max(next_hb + hb_period, wall);
    }
  }
  tn::node::notify("STOPPING=1");
  send_heartbeat(tn_msgs::NODE_STATE_STOPPING);

  const auto& st = core->stats();
  const double p50 = times.quantile(0.5), p99 = times.quantile(0.99);
  tn::log::info("stopping (signal ", (*stop)->signal(), "): ", st.steps, " cycles, ", st.commands, " commands, ",
                st.no_odometry, " without odometry, ", st.imu_stale, " with a stale IMU; trajectories ", traj_received,
                " received, ", traj_sub->stats().invalid, " invalid, ", st.trajectories_accepted, " accepted, ",
                st.trajectories_rejected, " rejected; planner heartbeats ", st.planner_heartbeats, "; cycle time p50 ",
                p50, " us, p99 ", p99, " us, max ", times.max(), " us; QP not solved ", st.qp_not_solved,
                "; max tracking error ", st.max_position_error_m, " m; late cycles ", st.late_cycles,
                " (prediction max ", 1e3 * st.prediction_max_s, " ms), joins ", st.joins, ", guard trips ",
                st.guard_trips, st.guard_trips ? tn::str(" (last: ", core->guard_reason(), ")") : std::string());
  std::printf(
      "TRACKER {\"cycles\": %llu, \"commands\": %llu, \"no_odometry\": %llu, \"traj_received\": %llu, "
      "\"traj_invalid\": %llu, \"traj_accepted\": %llu, \"traj_rejected\": %llu, \"planner_heartbeats\": %llu, "
      "\"mode_changes\": %llu, \"qp_not_solved\": %llu, \"loop_p50_us\": %.1f, \"loop_p99_us\": %.1f, "
      "\"loop_max_us\": %.1f, \"max_tracking_error_m\": %.4f, \"odometry_age_mean_ms\": %.2f, "
      "\"odometry_age_max_ms\": %.2f, \"late_cycles\": %llu, \"late_mean_ms\": %.2f, \"prediction_mean_ms\": %.2f, "
      "\"prediction_max_ms\": %.2f, \"joins\": %llu, \"joins_after_gap\": %llu, \"guard_trips\": %llu, "
      "\"far_rejections\": %llu}\n",
      static_cast<unsigned long long>(st.steps), static_cast<unsigned long long>(st.commands),
      static_cast<unsigned long long>(st.no_odometry), static_cast<unsigned long long>(traj_received),
      static_cast<unsigned long long>(traj_sub->stats().invalid),
      static_cast<unsigned long long>(st.trajectories_accepted),
      static_cast<unsigned long long>(st.trajectories_rejected), static_cast<unsigned long long>(st.planner_heartbeats),
      static_cast<unsigned long long>(st.mode_changes), static_cast<unsigned long long>(st.qp_not_solved), p50, p99,
      times.max(), st.max_position_error_m,
      st.commands ? 1e3 * st.odometry_age_sum_s / static_cast<double>(st.commands) : 0.0, 1e3 * st.max_odometry_age_s,
      static_cast<unsigned long long>(st.late_cycles),
      st.late_cycles ? 1e3 * st.late_sum_s / static_cast<double>(st.late_cycles) : 0.0,
      st.commands ? 1e3 * st.prediction_sum_s / static_cast<double>(st.commands) : 0.0, 1e3 * st.prediction_max_s,
      static_cast<unsigned long long>(st.joins), static_cast<unsigned long long>(st.joins_after_gap),
      static_cast<unsigned long long>(st.guard_trips), static_cast<unsigned long long>(st.far_rejections));
  std::fflush(stdout);
  return 0;
}
