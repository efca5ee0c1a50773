#include "tn/sim/driver_loop.hpp"

#include <algorithm>
#include <cstdio>

#include "tn/core/log.hpp"

namespace tn::sim {

namespace {
std::chrono::steady_clock::duration wall(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}
unsigned long long ull(std::uint64_t v) { return static_cast<unsigned long long>(v); }
}  // namespace

Status apply_overrides(const cli::Args& args, const std::string& config_path, DriverOptions& opt) {
  if (args.has("world")) opt.world_file = args.get("world");
  if (args.has("start")) {
    auto p = args.vec3("start");
    if (!p) return p.status();
    opt.start_position = *p;
  }
  if (args.has("rate-factor")) {
    auto r = args.number("rate-factor", opt.rate_factor);
    if (!r) return r.status();
    if (!(*r > 0 && *r <= 10)) return InvalidArgument("--rate-factor = ", *r, " is outside (0, 10]");
    opt.rate_factor = *r;
  }
  if (!opt.record_file.empty())
    return InvalidArgument(config_path, ": record: the driver no longer writes recordings (its TNREC01 ",
                           "format is gone): run `tn record FILE.mcap` beside it, or `tn fly --record ",
                           "FILE.mcap`; replay those with backend: replay");
  if (args.has("replay")) {
    opt.backend = "replay";
    opt.replay_file = args.get("replay");
  }
  return Status();
}

DriverLoop::DriverLoop(DriverCore& core)
    : core_(core), heartbeat_(core.options().heartbeat_period_s), last_cs_(core.command_state()) {}

void DriverLoop::push_command(const DriverCommand& cmd, TimeNs stamp) {
  std::lock_guard<std::mutex> lock(mu_);
  cmd_ = cmd;
  cmd_stamp_ = stamp;
  ++cmd_seq_;
}

bool DriverLoop::take_command() {
  std::lock_guard<std::mutex> lock(mu_);
  if (cmd_seq_ == seen_seq_) return false;
  seen_seq_ = cmd_seq_;
  core_.command(cmd_);
  // Sim time from the tracker's cycle to the command taking effect here (both run on the sim clock).
  const double latency_s = ns_to_s(core_.now() - cmd_stamp_);
  if (latency_s >= 0 && latency_s < 10) {
    latency_sum_s_ += latency_s;
    latency_max_s_ = std::max(latency_max_s_, latency_s);
    ++latency_n_;
  }
  return true;
}

void DriverLoop::start_pacing() {
  restart_pacing();
  wall_begin_ = wall0_;
  t_begin_ = sim0_;
  last_cs_ = core_.command_state();
}

void DriverLoop::restart_pacing() {
  wall0_ = std::chrono::steady_clock::now();
  sim0_ = core_.now();
}

std::optional<DriverLoop::SteadyTime> DriverLoop::advance(DriverSink& sink) {
  const double rate = core_.options().rate_factor;
  const TimeNs h = core_.step_ns();
  const SteadyTime wall_now = std::chrono::steady_clock::now();
  const TimeNs target = sim0_ + s_to_ns(std::chrono::duration<double>(wall_now - wall0_).count() * rate);
  if (ns_to_s(target - core_.now()) > core_.options().max_lag_s * rate) {
    // Too far behind (a loaded machine): slow the sim down instead of bursting to catch up.
    wall0_ = wall_now;
    sim0_ = core_.now();
    if (lag_resets_++ % 20 == 0) log::warn("simulation behind schedule (", lag_resets_, " times so far): slowing down");
    return std::nullopt;
  }
  while (core_.now() + h <= target) {
    take_command();
    core_.step(sink);
  }
  if (core_.command_state() != last_cs_) {
    log::info("command ", to_string(last_cs_), " -> ", to_string(core_.command_state()),
              " at t = ", ns_to_s(core_.now()), " s");
    last_cs_ = core_.command_state();
  }
  const SteadyTime next_step = wall0_ + wall(ns_to_s(core_.now() + h - sim0_) / rate);
  return std::min(next_step, wall_now + std::chrono::milliseconds(20));
}

Health DriverLoop::health() const {
  if (!core_.has_command() && core_.options().wait_for_first_command) return Health::kStarting;
  return core_.command_state() != CommandState::kLive ? Health::kDegraded : Health::kRunning;
}

std::string DriverLoop::heartbeat_detail(std::uint64_t contacts) const {
  char detail[256];
  std::snprintf(detail, sizeof(detail), "sim_t=%.3f contacts=%llu cmd=%s commands=%llu", ns_to_s(core_.now()),
                ull(contacts), to_string(core_.command_state()), ull(core_.stats().commands));
  return detail;
}

void DriverLoop::log_summary(int signal, std::uint64_t invalid_commands) const {
  const double sim_s = ns_to_s(core_.now() - t_begin_);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin_).count();
  const auto& st = core_.stats();
  const auto& contacts = core_.simulator().contacts();
  log::info("stopping (signal ", signal, "): ", sim_s, " s simulated in ", wall_s, " s wall (rate ",
            wall_s > 0 ? sim_s / wall_s : 0.0, " of ", core_.options().rate_factor, " requested, ", lag_resets_,
            " slow-downs), ", st.steps, " steps, ", st.commands, " commands (", invalid_commands, " invalid), ",
            st.stale_episodes, " stale episodes");
  log::info("contacts: ", contacts.size());
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const auto& c = contacts[i];
    log::info("  contact ", i + 1, ": t = ", ns_to_s(c.begin_ns), " .. ",
              c.end_ns < 0 ? std::string("(ongoing)") : std::to_string(ns_to_s(c.end_ns)), " s, ", c.steps,
              " steps, max penetration ", c.max_penetration_m, " m, at (", c.position.x(), ", ", c.position.y(), ", ",
              c.position.z(), ")");
  }
}

std::string DriverLoop::summary_json(std::uint64_t invalid_commands, const std::string& published) const {
  const double sim_s = ns_to_s(core_.now() - t_begin_);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin_).count();
  const auto& st = core_.stats();
  char line[1024];
  std::snprintf(line, sizeof(line),
                "{\"sim_time_s\": %.3f, \"wall_time_s\": %.3f, \"contacts\": %zu, \"commands\": %llu, "
                "\"invalid_commands\": %llu, \"stale_episodes\": %llu, \"slowdowns\": %llu, \"imu\": %llu, "
                "\"odometry\": %llu, \"lidar\": %llu, \"ground_truth\": %llu, \"command_latency_mean_ms\": %.2f, "
                "\"command_latency_max_ms\": %.2f, \"published\": ",
                sim_s, wall_s, core_.simulator().contacts().size(), ull(st.commands), ull(invalid_commands),
                ull(st.stale_episodes), ull(lag_resets_), ull(st.imu), ull(st.odometry), ull(st.lidar),
                ull(st.ground_truth), latency_n_ ? 1e3 * latency_sum_s_ / static_cast<double>(latency_n_) : 0.0,
                1e3 * latency_max_s_);
  return std::string(line) + published + "}";
}

}  // namespace tn::sim
