#include "tn/control/tracker_node.hpp"

#include <algorithm>
#include <cstdio>
#include <utility>

#include "tn/core/log.hpp"

namespace tn::control {

void LoopTimes::add(double us) {
  v_[n_ % v_.size()] = static_cast<float>(us);
  ++n_;
  max_ = std::max(max_, us);
}

double LoopTimes::quantile(double p) const {
  const std::size_t n = std::min(n_, v_.size());
  if (n == 0) return 0;
  std::vector<float> s(v_.begin(), v_.begin() + static_cast<std::ptrdiff_t>(n));
  const std::size_t k = std::min(n - 1, static_cast<std::size_t>(p * static_cast<double>(n)));
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(k), s.end());
  return s[k];
}

/// Everything the callbacks hand to the control loop.
struct TrackerNode::Inbox {
  std::mutex mu;
  std::condition_variable cv;
  ClockSample clock;
  std::uint64_t clock_seq = 0;
  bool clock_restarted = false;
  OdometryInput odom;
  std::uint64_t odom_seq = 0;
  TimeNs imu_stamp = 0;
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  ///< specific force, body [m/s²]
  std::uint64_t imu_seq = 0;
  std::optional<PlannedTrajectory> trajectory;
  std::uint64_t traj_received = 0;
  std::uint64_t planner_heartbeats = 0;
};

/// One iteration's copy of the inbox (what is new since the previous one).
struct TrackerNode::Taken {
  ClockSample clock;
  bool new_clock = false, restarted = false;
  std::optional<PlannedTrajectory> traj;
  std::uint64_t planner_hb = 0;
  OdometryInput odom;
  bool new_odom = false, new_imu = false;
  TimeNs imu_stamp = 0;
  Eigen::Vector3d gyro, accel;
};

Expected<std::unique_ptr<TrackerNode>> TrackerNode::create(const VehicleConfig& vehicle,
                                                           const TrackerOptions& options) {
  auto core = TrackerCore::create(vehicle, options);
  if (!core) return core.status();
  return std::unique_ptr<TrackerNode>(new TrackerNode(std::move(*core), options));
}

TrackerNode::TrackerNode(TrackerCore core, const TrackerOptions& o)
    : core_(std::move(core)),
      planner_node_(o.planner_node),
      in_(std::make_unique<Inbox>()),
      delay_(o.delay),
      heartbeat_(o.heartbeat_period_s),
      started_(std::chrono::steady_clock::now()) {
  detail_.reserve(512);
}

TrackerNode::~TrackerNode() = default;

TrackerNode::Clock TrackerNode::push_clock(const ClockSample& m) {
  Clock r = Clock::kTaken;
  {
    std::lock_guard<std::mutex> lock(in_->mu);
    if (m.stamp_ns + kNsPerSec / 10 < in_->clock.stamp_ns) {
      in_->clock_restarted = true;  // a new simulation (driver restarted)
      r = Clock::kRestarted;
    } else if (m.stamp_ns < in_->clock.stamp_ns) {
      return Clock::kOld;  // time never goes back
    }
    in_->clock = m;
    ++in_->clock_seq;
  }
  clock_.set(m.stamp_ns);
  in_->cv.notify_one();
  return r;
}

void TrackerNode::push_odometry(const OdometryInput& odom) {
  std::lock_guard<std::mutex> lock(in_->mu);
  in_->odom = odom;
  ++in_->odom_seq;
}

void TrackerNode::push_imu(TimeNs stamp, const Eigen::Vector3d& gyro, const Eigen::Vector3d& specific_force) {
  std::lock_guard<std::mutex> lock(in_->mu);
  in_->imu_stamp = stamp;
  in_->gyro = gyro;
  in_->accel = specific_force;
  ++in_->imu_seq;
}

void TrackerNode::push_trajectory(PlannedTrajectory trajectory) {
  std::lock_guard<std::mutex> lock(in_->mu);
  in_->trajectory = std::move(trajectory);
  ++in_->traj_received;
}

void TrackerNode::push_planner_heartbeat() {
  std::lock_guard<std::mutex> lock(in_->mu);
  ++in_->planner_heartbeats;
}

TrackerNode::Taken TrackerNode::take() {
  Taken t;
  std::unique_lock<std::mutex> lock(in_->mu);
  in_->cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return in_->clock_seq != seen_clock_; });
  t.new_clock = in_->clock_seq != seen_clock_;
  seen_clock_ = in_->clock_seq;
  t.clock = in_->clock;
  t.restarted = in_->clock_restarted;
  in_->clock_restarted = false;
  if (t.restarted) {  // drop what belongs to the old simulation
    in_->trajectory.reset();
    seen_odom_ = in_->odom_seq;
    seen_imu_ = in_->imu_seq;
  }
  if (in_->trajectory) {
    t.traj = std::move(in_->trajectory);
    in_->trajectory.reset();
  }
  traj_received_ = in_->traj_received;
  t.planner_hb = in_->planner_heartbeats - seen_hb_;
  seen_hb_ = in_->planner_heartbeats;
  if (in_->odom_seq != seen_odom_) {
    t.odom = in_->odom;
    seen_odom_ = in_->odom_seq;
    t.new_odom = true;
  }
  if (in_->imu_seq != seen_imu_) {
    t.imu_stamp = in_->imu_stamp;
    t.gyro = in_->gyro;
    t.accel = in_->accel;
    seen_imu_ = in_->imu_seq;
    t.new_imu = true;
  }
  return t;
}

void TrackerNode::feed(Taken& in, TimeNs now) {
  if (in.restarted) {
    log::warn("sim clock went back to t = ", ns_to_s(now), " s: a new simulation, tracker reset");
    core_.reset();
    first_tick_ = true;
    have_command_ = false;
  }
  if (in.planner_hb > 0) core_.planner_heartbeat(now);
  if (in.traj) {
    const std::uint64_t id = in.traj->plan_id;
    const SubmitResult r = core_.submit(std::move(*in.traj), now);
    if (r == SubmitResult::kAccepted)
      log::info("trajectory plan ", id, " accepted at t = ", ns_to_s(now), " s");
    else
      log::warn("trajectory plan ", id, " rejected: ", to_string(r));
  }
  if (in.new_odom) core_.set_odometry(in.odom);
  if (in.new_imu) core_.set_imu(in.imu_stamp, in.gyro, in.accel);
}

TrackerNode::Action TrackerNode::iterate(bool planner_matched) {
  Taken in = take();
  if (in.restarted) delay_.reset();
  if (in.new_clock)
    delay_.clock_sample(in.clock.stamp_ns, in.clock.sent_ns, in.clock.received_ns, in.clock.rate_factor);
  const TimeNs tick_now = clock_.now();             // the newest sample: the cycle grid
  const TimeNs now = delay_.now(sys_clock_.now());  // extrapolated: the cycle's time
  feed(in, now);
  return control(in, tick_now, now, planner_matched);
}

TrackerNode::Action TrackerNode::control(const Taken& in, TimeNs tick_now, TimeNs now, bool planner_matched) {
  // The first command starts a paused SITL clock: hold it (at most 5 s wall) until a planner's
  // tn/trajectory writer has matched, so its first plan is not late (over UDP discovery takes
  // ~1 s; a plan received 0.4 s sim after its start made the MPC dive into the floor). A running
  // clock (a restart mid-flight) is commanded at once: braking beats the driver's hover drift.
  const bool hold_start = !have_command_ && in.clock.rate_factor == 0.0 && !planner_matched &&
                          std::chrono::steady_clock::now() - started_ < std::chrono::seconds(5);
  if (!in.new_clock || !core_.has_odometry() || hold_start) return Action::kNone;
  const TimeNs period = core_.period_ns();
  if (first_tick_) {
    next_tick_ = (tick_now + period - 1) / period * period;  // on the grid of the period
    if (next_tick_ < tick_now) next_tick_ += period;
    first_tick_ = false;
  }
  if (tick_now >= next_tick_) {
    cycle(now);
    next_tick_ += period * ((tick_now - next_tick_) / period + 1);
    return core_.output().valid ? Action::kCommand : Action::kNone;
  }
  // Paused sim: keep offering the last command.
  return in.clock.rate_factor == 0.0 && have_command_ ? Action::kResend : Action::kNone;
}

void TrackerNode::cycle(TimeNs now) {
  Stopwatch sw;
  const std::uint64_t joins_before = core_.stats().joins;
  const TrackerOutput& out = core_.step(now, delay_.apply_at(now));
  if (out.valid) {
    command_time_ = now;
    have_command_ = true;
  }
  const double elapsed_s = sw.elapsed_s();
  delay_.cycle_done(elapsed_s);
  times_.add(elapsed_s * 1e6);
  if (out.guard_tripped) log::warn("divergence guard: ", core_.guard_reason(), ": braking to a hover");
  const TrackerStats& st = core_.stats();
  if (st.joins != joins_before)
    log::info("plan ", out.plan_id, " joined from the vehicle ", st.last_join_position_m, " m / ",
              st.last_join_velocity_mps, " m/s off it, over ", st.last_join_time_s, " s");
  if (!logged_mode_ || out.mode != last_mode_) {
    log::info("mode ", to_string(out.mode), " (", to_string(out.reason), ") at t = ", ns_to_s(now), " s, plan ",
              out.plan_id);
    last_mode_ = out.mode;
    logged_mode_ = true;
  }
}

Health TrackerNode::health() const {
  if (core_.stats().steps == 0) return Health::kStarting;
  return !core_.output().valid || !core_.output().imu_fresh ? Health::kDegraded : Health::kRunning;
}

namespace {
unsigned long long ull(std::uint64_t v) { return static_cast<unsigned long long>(v); }
double ratio_ms(double sum_s, std::uint64_t n) { return n ? 1e3 * sum_s / static_cast<double>(n) : 0.0; }
}  // namespace

const std::string& TrackerNode::heartbeat_detail(const TrackerDropped& dropped) {
  const auto& st = core_.stats();
  char detail[512];
  const int n =
      std::snprintf(detail, sizeof(detail),
                    "mode=%s plan=%llu traj_ok=%llu traj_invalid=%llu traj_rejected=%llu cycles=%llu odom_invalid=%llu "
                    "late=%llu late_max_ms=%.1f pred_ms=%.2f joins=%llu guard_trips=%llu far=%llu",
                    to_string(core_.output().mode), ull(core_.output().plan_id), ull(st.trajectories_accepted),
                    ull(dropped.trajectories), ull(st.trajectories_rejected), ull(st.steps), ull(dropped.odometry),
                    ull(st.late_cycles), 1e3 * st.prediction_max_s, ratio_ms(st.prediction_sum_s, st.commands),
                    ull(st.joins), ull(st.guard_trips), ull(st.far_rejections));
  if (st.guard_trips > 0 && n > 0 && static_cast<std::size_t>(n) < sizeof(detail))
    std::snprintf(detail + n, sizeof(detail) - static_cast<std::size_t>(n), " guard: %s", core_.guard_reason());
  detail_.assign(detail);
  return detail_;
}

void TrackerNode::log_summary(int signal, const TrackerDropped& dropped) const {
  const auto& st = core_.stats();
  log::info("stopping (signal ", signal, "): ", st.steps, " cycles, ", st.commands, " commands, ", st.no_odometry,
            " without odometry, ", st.imu_stale, " with a stale IMU; trajectories ", traj_received_, " received, ",
            dropped.trajectories, " invalid, ", st.trajectories_accepted, " accepted, ", st.trajectories_rejected,
            " rejected; planner heartbeats ", st.planner_heartbeats, "; cycle time p50 ", times_.quantile(0.5),
            " us, p99 ", times_.quantile(0.99), " us, max ", times_.max(), " us; QP not solved ", st.qp_not_solved,
            "; max tracking error ", st.max_position_error_m, " m; late cycles ", st.late_cycles, " (prediction max ",
            1e3 * st.prediction_max_s, " ms), joins ", st.joins, ", guard trips ", st.guard_trips,
            st.guard_trips ? str(" (last: ", core_.guard_reason(), ")") : std::string());
}

std::string TrackerNode::summary_json(const TrackerDropped& dropped) const {
  const auto& st = core_.stats();
  char line[2048];
  std::snprintf(
      line, sizeof(line),
      "{\"cycles\": %llu, \"commands\": %llu, \"no_odometry\": %llu, \"traj_received\": %llu, "
      "\"traj_invalid\": %llu, \"traj_accepted\": %llu, \"traj_rejected\": %llu, \"planner_heartbeats\": %llu, "
      "\"mode_changes\": %llu, \"qp_not_solved\": %llu, \"loop_p50_us\": %.1f, \"loop_p99_us\": %.1f, "
      "\"loop_max_us\": %.1f, \"max_tracking_error_m\": %.4f, \"odometry_age_mean_ms\": %.2f, "
      "\"odometry_age_max_ms\": %.2f, \"late_cycles\": %llu, \"late_mean_ms\": %.2f, \"prediction_mean_ms\": %.2f, "
      "\"prediction_max_ms\": %.2f, \"joins\": %llu, \"joins_after_gap\": %llu, \"guard_trips\": %llu, "
      "\"far_rejections\": %llu}",
      ull(st.steps), ull(st.commands), ull(st.no_odometry), ull(traj_received_), ull(dropped.trajectories),
      ull(st.trajectories_accepted), ull(st.trajectories_rejected), ull(st.planner_heartbeats), ull(st.mode_changes),
      ull(st.qp_not_solved), times_.quantile(0.5), times_.quantile(0.99), times_.max(), st.max_position_error_m,
      ratio_ms(st.odometry_age_sum_s, st.commands), 1e3 * st.max_odometry_age_s, ull(st.late_cycles),
      ratio_ms(st.late_sum_s, st.late_cycles), ratio_ms(st.prediction_sum_s, st.commands), 1e3 * st.prediction_max_s,
      ull(st.joins), ull(st.joins_after_gap), ull(st.guard_trips), ull(st.far_rejections));
  return line;
}

}  // namespace tn::control
