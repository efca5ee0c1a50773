// `tn fly`: one SITL flight of the four daemons (tn-driver, tn-mapper, tn-planner, tn-tracker) as
// real processes over DDS, observed from this process's own participant; writes what happened and
// one machine-readable summary. scripts/demo.sh and the integration test run it.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "args.hpp"
#include "busy_load.hpp"
#include "command.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/json_write.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/map/world.hpp"
#include "tn/mapio/pcd.hpp"
#include "tn/planner/planner.hpp"
#include "tn/planner/receding.hpp"
#include "tn/trajectory/path_metrics.hpp"
#include "tn/transport/map_msgs.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/shm_files.hpp"
#include "tn/transport/topics.hpp"
#include "tn/transport/trajectory_msg.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
namespace tt = tn::transport;

constexpr const char* kHelp =
    "usage: tn fly --world FILE.stl --mission FILE.yaml [options]\n"
    "\n"
    "Flies one SITL mission with the four daemons as separate processes over Fast DDS: tn-driver\n"
    "(sim backend on the exact mesh), tn-mapper, tn-planner, tn-tracker. Stops when the planner reports\n"
    "the goal reached, on --timeout-s (sim seconds), when a daemon exits, or on SIGINT/SIGTERM; then\n"
    "stops every daemon with SIGTERM (SIGKILL after 5 s). Writes to --out:\n"
    "  <daemon>.log   stdout + stderr of each daemon\n"
    "  truth.csv      t, ground truth p and v, reference p (the tracker's active plan at t)\n"
    "  plans.csv      every published plan sampled at 0.05 s: plan_id, t, x, y, z\n"
    "  status.csv     every tn/planner/status: plan_id, state, stage times [s], SE(3) segments, reason\n"
    "  summary.json   the numbers below; the last stdout line is `FLY {...}` with the same JSON\n"
    "Gap tracking error: RMS of |ground truth - reference| while within --gap-band of a gap's wall\n"
    "plane (gaps from the world's YAML written by `tn world`, if there is one).\n"
    "\n"
    "options:\n"
    "  --world FILE.stl        world mesh for the simulator (required)\n"
    "  --world-info FILE.yaml  world metadata (start, goal, gaps); default: FILE.yaml next to the mesh\n"
    "  --mission FILE.yaml     mission for tn-planner (required)\n"
    "  --start x,y,z           start position [m] (default: the world YAML's start, else the driver's)\n"
    "  --out DIR               output directory (default /tmp/tn-fly)\n"
    "  --rate-factor F         sim seconds per wall second (default: config/driver.yaml)\n"
    "  --timeout-s S           give up after S sim seconds of flight (default 120; --timeout: deprecated)\n"
    "  --gap-band M            half-width of the gap zone around a wall plane [m] (default 0.5)\n"
    "  --driver-config F, --mapper-config F, --tracker-config F, --planner-node-config F,\n"
    "  --planner-config F      daemon configs (defaults: config/*.yaml of the repository)\n"
    "  --bin DIR               where the daemons are (default: next to this tn)\n"
    "  --domain N              DDS domain (default $TN_DDS_DOMAIN, else 100 + pid % 100)\n"
    "  --fault SPEC[,SPEC...]  inject faults (below); a daemon killed by a fault is restarted\n"
    "  --load N                N busy processes (CPU-bound, at this process's nice level) beside the\n"
    "                          daemons for the whole flight: a loaded machine (default 0); \"load\" in\n"
    "                          summary.json\n"
    "  --record FILE.mcap      record the whole flight (every tn/ topic: sensors, ground truth, contacts,\n"
    "                          maps, plans, commands, status, heartbeats) with `tn record`, started before\n"
    "                          the daemons and stopped (SIGTERM: the file is finished) after them; its log\n"
    "                          is tn-record.log, its exit code \"tn-record\" in exit_codes\n"
    "  --quiet                 no progress lines\n"
    "\n"
    "faults: ACTION:DAEMON@T[+D][xN/P]  at sim time T [s] after the flight started (the tracker's\n"
    "first command), N times (default 1); a repetition comes P sim s (default 2) after the daemon\n"
    "was back from the previous one (its heartbeat; a killed planner: its first plan). ACTION:\n"
    "  kill   SIGKILL, restart the same command line D wall s later (default 0.2)\n"
    "  term   SIGTERM, restart D wall s after it exited\n"
    "  stall  SIGUSR2: the daemon's main loop blocks once for $TN_DEBUG_STALL_S s (debug hook)\n"
    "e.g. --fault kill:tn-planner@2x10/1.5,stall:tn-mapper@4. summary.json then has \"faults\"\n"
    "(per injection: sim time, vehicle speed, when the daemon was back, the tracker modes seen\n"
    "meanwhile), \"pids\", \"restarts\" and each daemon's last heartbeat detail before it stopped (its\n"
    "counters, e.g. invalid samples dropped). Every published plan\n"
    "is checked against the maps on tn/map: \"plan_samples_unseen\" counts plan samples (every 0.05 s)\n"
    "in cells no map has seen so far (over the world's bounds from its YAML; without one: none of the\n"
    "last 5 maps), \"plan_samples_occupied\" those in occupied\n"
    "cells of the newest map. Before stopping, the /dev/shm/fastrtps_* files each daemon owns (those\n"
    "it holds a lock on) are listed in \"shm_files\": a clean SIGTERM exit removes them all.\n"
    "\n"
    "exit codes: 0 goal reached without contact, 1 not reached / contact / a daemon failed, 2 bad input\n";

int bad(const std::string& msg) {
  std::fprintf(stderr, "tn fly: %s\n", msg.c_str());
  return tn::cli::kExitBadInput;
}

std::atomic<int> g_signal{0};
std::atomic<int> g_signal_pid{0};
void on_signal(int sig, siginfo_t* info, void*) {
  g_signal = sig;
  g_signal_pid = info ? info->si_pid : 0;
}

class Daemon {
 public:
  Daemon(std::string name, const std::vector<std::string>& args, const std::string& log_path)
      : name_(std::move(name)), args_(args), log_path_(log_path) {
    spawn(O_TRUNC);
  }
  ~Daemon() { stop(0.5); }
  const std::string& name() const { return name_; }
  bool started() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }
  const std::vector<pid_t>& pids() const { return pids_; }
  /// Starts the same command line again (the log is appended to); the previous one must have exited.
  /// `participant_id` (>= 0): $TN_DDS_PARTICIPANT_ID for the new instance (fresh DDS ports).
  bool restart(int participant_id = -1) {
    if (pid_ > 0 && !poll()) return false;
    {
      std::ofstream log(log_path_, std::ios::app);
      log << "=== tn fly: restarting " << name_ << " (start " << pids_.size() + 1 << ") ===\n";
    }
    code_.reset();
    participant_id_ = participant_id;
    spawn(O_APPEND);
    return started();
  }
  void signal(int sig) {
    if (pid_ > 0 && !poll()) ::kill(pid_, sig);
  }
  std::optional<int> poll() {
    if (!code_ && pid_ > 0) {
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) code_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    return code_;
  }
  /// SIGTERM, then SIGKILL after `grace_s`; returns the exit code.
  int stop(double grace_s) {
    if (pid_ <= 0) return -1;
    if (poll()) return *code_;
    ::kill(pid_, SIGTERM);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_s);
    while (!poll() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (!code_) {
      ::kill(pid_, SIGKILL);
      int st = 0;
      ::waitpid(pid_, &st, 0);
      code_ = 128 + SIGKILL;
    }
    return *code_;
  }

 private:
  void spawn(int mode) {
    std::vector<char*> argv;
    for (const auto& a : args_) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log_path_.c_str(), O_WRONLY | O_CREAT | mode, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<std::string> env_store;
    for (char** e = environ; *e; ++e)
      if (std::strncmp(*e, "TN_DDS_PARTICIPANT_ID=", 22) != 0) env_store.emplace_back(*e);
    if (participant_id_ >= 0) env_store.push_back("TN_DDS_PARTICIPANT_ID=" + std::to_string(participant_id_));
    std::vector<char*> envp;
    for (auto& e : env_store) envp.push_back(e.data());
    envp.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), envp.data()) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
    if (pid_ > 0) pids_.push_back(pid_);
  }

  std::string name_;
  std::vector<std::string> args_;
  std::string log_path_;
  pid_t pid_ = -1;
  int participant_id_ = -1;
  std::vector<pid_t> pids_;
  std::optional<int> code_;
};

/// One entry of --fault.
struct FaultSpec {
  std::string action, daemon;
  double t_s = 0, restart_delay_s = 0.2, period_s = 2.0;
  int count = 1;
};

tn::Expected<std::vector<FaultSpec>> parse_faults(const std::string& text) {
  std::vector<FaultSpec> out;
  static const std::regex re(
      R"(^(kill|term|stall):(tn-driver|tn-mapper|tn-planner|tn-tracker)@([0-9.]+)(\+([0-9.]+))?(x([0-9]+)(/([0-9.]+))?)?$)");
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::smatch m;
    if (!std::regex_match(item, m, re))
      return tn::InvalidArgument("--fault '", item,
                                 "' is not ACTION:DAEMON@T[+D][xN/P] (ACTION kill|term|stall, DAEMON tn-driver|"
                                 "tn-mapper|tn-planner|tn-tracker, e.g. kill:tn-planner@2x10/1.5)");
    FaultSpec f;
    f.action = m[1];
    f.daemon = m[2];
    f.t_s = std::stod(m[3]);
    if (m[5].matched) f.restart_delay_s = std::stod(m[5]);
    if (m[7].matched) f.count = std::stoi(m[7]);
    if (m[9].matched) f.period_s = std::stod(m[9]);
    if (f.count < 1 || f.count > 1000) return tn::InvalidArgument("--fault '", item, "': count must be in [1, 1000]");
    if (f.restart_delay_s > 60) return tn::InvalidArgument("--fault '", item, "': restart delay must be <= 60 s");
    if (f.daemon == "tn-driver" && f.action != "stall")
      return tn::InvalidArgument("--fault '", item, "': the driver is the simulation; only stall applies to it");
    out.push_back(f);
  }
  if (out.empty()) return tn::InvalidArgument("--fault is empty");
  return out;
}

/// What happened to one injection.
struct FaultEvent {
  std::string action, daemon;
  int index = 0;                        // repetition 1..N
  double t_s = -1;                      // sim time of the injection (since the flight started)
  double speed_mps = 0;                 // vehicle speed then
  double exited_wall_s = -1;            // the daemon was seen gone (kill/term)
  double restarted_s = -1;              // sim time it was started again
  double back_s = -1;                   // sim time it was back (heartbeat; planner: first plan)
  std::set<std::string> tracker_modes;  // tracker modes seen between the injection and back
  std::size_t plans_while_down = 0;
  int exit_code = -1;
  int retries = 0;  // restarted instances that stayed silent (no heartbeat in 5 s wall): killed, started again
};

struct Plan {
  std::uint64_t id = 0;
  tn::TimeNs recv_ns = 0, start_ns = 0;
  tn::traj::Trajectory traj;
};
struct TruthSample {
  tn::TimeNs t = 0;
  Eigen::Vector3d p, v;
  Eigen::Quaterniond q;
};
struct StatusRow {
  std::uint64_t plan_id = 0;
  int state = 0;
  double lqmt = 0, search = 0, corridor = 0, se3 = 0, r3 = 0, verify = 0, refine = 0, total = 0;
  int se3_segments = 0, segments = 0;
  tn::TimeNs stamp = 0;
  std::string reason, recovery;
};

/// What the observer saw.
struct Record {
  std::mutex mu;
  tn::TimeNs now = 0;
  bool running = false;
  std::vector<TruthSample> truth;
  std::vector<Plan> plans;
  std::vector<StatusRow> status;
  std::map<std::string, std::string> hb_detail;
  std::map<std::string, int> hb_state;
  bool goal_reached = false;
  tn::TimeNs goal_ns = 0;
  // First scan with returns on the first wall (maze worlds): sim time and its count of points.
  std::optional<tn::TimeNs> first_wall_scan_ns;
  std::size_t first_wall_points = 0;
  std::vector<std::pair<tn::TimeNs, std::vector<float>>> pending_clouds;
  std::map<tn::TimeNs, std::size_t> truth_by_stamp;
  std::map<std::string, std::uint64_t> hb_count;
  std::deque<std::shared_ptr<const tn::map::OccupancySnapshot>> maps;  // newest last, at most 5
  // Everything any map has seen (known cells) over the world's bounds, on the maps' lattice: a
  // restarted mapper starts empty, but space seen before stays "seen". Empty without world bounds.
  std::vector<std::uint8_t> seen;
  Eigen::Vector3i seen_dims = Eigen::Vector3i::Zero();
  Eigen::Vector3d seen_origin = Eigen::Vector3d::Zero();
  double seen_res = 0;
  std::uint64_t maps_received = 0, plan_samples = 0, plan_samples_unseen = 0, plan_samples_occupied = 0,
                plan_samples_outside = 0, plans_unseen = 0;
  tn::TimeNs last_map_ns = 0, map_gap_max_ns = 0;  // longest sim time without a map on tn/map
};

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string num(double x, int prec = 4) {
  if (!std::isfinite(x)) return "null";
  char b[64];
  std::snprintf(b, sizeof(b), "%.*f", prec, x);
  return b;
}

/// Reference position at sim time t: the newest plan received and started by t (as the tracker's
/// supervisor promotes them), held at its end point past its end.
std::optional<Eigen::Vector3d> reference_at(const std::vector<Plan>& plans, tn::TimeNs t) {
  const Plan* best = nullptr;
  for (const Plan& p : plans)
    if (std::max(p.recv_ns, p.start_ns) <= t && (!best || p.id > best->id)) best = &p;
  if (!best) return std::nullopt;
  const double s = std::clamp(tn::ns_to_s(t - best->start_ns), 0.0, best->traj.duration());
  return best->traj.position(s);
}

std::string find_bin(const std::string& dir, const std::string& name) {
  const fs::path p = fs::path(dir) / name;
  return fs::exists(p) ? p.string() : std::string();
}

/// How fluently a flight went, against an offline plan of the same mission.
struct Fluency {
  double offline_duration_s = std::nan(""), offline_length_m = std::nan("");
  std::string offline_note;  // "ok" or why the offline plan failed
  double flown_length_m = 0;
  int progress_reversals = 0, recoveries = 0;
  double attempt_success_rate = std::nan("");
};

Fluency fluency(const Record& rec, const std::string& world, const std::optional<tn::map::WorldInfo>& info,
                const std::optional<Eigen::Vector3d>& start, const std::string& mission_path,
                const std::string& planner_cfg, tn::TimeNs t0, tn::TimeNs t_end, bool quiet) {
  Fluency f;
  auto mission = tn::planner::load_mission(mission_path);
  // Offline plan.
  f.offline_note = "ok";
  [&] {
    if (!mission) return void(f.offline_note = mission.status().message());
    if (!start) return void(f.offline_note = "no start position (no --start and no world YAML)");
    auto vehicle = tn::load_vehicle_config(tn::default_vehicle_config_path());
    if (!vehicle) return void(f.offline_note = vehicle.status().message());
    auto options = tn::planner::load_planner_options(planner_cfg);
    if (!options) return void(f.offline_note = options.status().message());
    std::string cloud_path = world;
    if (info && !info->cloud_path.empty() && fs::exists(info->cloud_path)) cloud_path = info->cloud_path;
    auto cloud = tn::mapio::load_obstacles(cloud_path);
    if (!cloud) return void(f.offline_note = cloud.status().message());
    tn::map::Aabb bounds;
    for (const auto& p : *cloud) bounds.extend(p);
    if (info) bounds = info->bounds;
    if (options->bounds_set) bounds = options->bounds;
    auto maps = tn::map::build_dual_map(*cloud, bounds, *vehicle, options->map);
    if (!maps) return void(f.offline_note = maps.status().message());
    tn::planner::Planner planner(*vehicle, *options);
    tn::traj::State from;
    from.p = *start;
    double duration = 0, length = 0;
    for (const Eigen::Vector3d& wp : mission->waypoints) {
      tn::traj::State to;
      to.p = wp;
      const tn::planner::PlanResult r = planner.plan(*maps, from, to);
      if (!r.ok) return void(f.offline_note = "offline plan failed: " + r.reason.substr(0, 200));
      duration += r.traj.duration();
      length += r.traj.length();
      from = to;
    }
    f.offline_duration_s = duration;
    f.offline_length_m = length;
  }();
  if (!quiet)
    std::printf("fly: offline plan of the mission on the full world: %s%s\n",
                f.offline_note == "ok" ? tn::str(f.offline_duration_s, " s, ", f.offline_length_m, " m").c_str() : "",
                f.offline_note == "ok" ? "" : f.offline_note.c_str());
  // Recovery intervals: from a status marked with a recovery until the next published plan that is not.
  std::vector<std::pair<tn::TimeNs, tn::TimeNs>> rec_iv;
  std::size_t ok = 0, attempts = 0;
  bool in_recovery = false;
  for (const StatusRow& r : rec.status) {
    if (r.state != tn_msgs::PLANNER_STATE_SUCCEEDED && r.state != tn_msgs::PLANNER_STATE_FAILED) continue;
    ++attempts;
    ok += r.state == tn_msgs::PLANNER_STATE_SUCCEEDED;
    if (!r.recovery.empty() && !in_recovery) {
      ++f.recoveries;
      rec_iv.emplace_back(r.stamp, std::numeric_limits<tn::TimeNs>::max());
      in_recovery = true;
    } else if (r.recovery.empty() && in_recovery && r.state == tn_msgs::PLANNER_STATE_SUCCEEDED) {
      rec_iv.back().second = r.stamp;
      in_recovery = false;
    }
  }
  if (attempts > 0) f.attempt_success_rate = static_cast<double>(ok) / static_cast<double>(attempts);
  // Flown length and progress towards the current waypoint (distance still to go along the mission).
  std::vector<double> to_go;
  std::vector<char> excluded;
  std::size_t wp = 0;
  const double wp_radius = mission ? mission->waypoint_radius_m : 0.5;
  std::optional<Eigen::Vector3d> prev;
  for (const TruthSample& s : rec.truth) {
    if (s.t < t0 || s.t > t_end) continue;
    if (prev) f.flown_length_m += (s.p - *prev).norm();
    prev = s.p;
    if (!mission) continue;
    const auto& w = mission->waypoints;
    while (wp + 1 < w.size() && (s.p - w[wp]).norm() < wp_radius) ++wp;
    double d = (s.p - w[wp]).norm();
    for (std::size_t k = wp; k + 1 < w.size(); ++k) d += (w[k + 1] - w[k]).norm();
    to_go.push_back(d);
    bool recovering = false;
    for (const auto& [a, b] : rec_iv) recovering |= s.t >= a && s.t < b;
    excluded.push_back(recovering ? 1 : 0);
  }
  f.progress_reversals = tn::traj::count_progress_reversals(to_go, 0.5, excluded);
  return f;
}

int run_fly(int argc, char** argv) {
  auto args =
      tn::cli::Args::parse(argc, argv,
                           {"world", "world-info", "mission", "start", "out", "rate-factor", "timeout-s", "gap-band",
                            "driver-config", "mapper-config", "tracker-config", "planner-node-config", "planner-config",
                            "bin", "domain", "fault", "load", "record"},
                           {"help", "quiet"}, {{"timeout", "timeout-s"}});  // --timeout: scripts/fly_batch.py
  if (!args) return bad(args.status().message());
  if (args->has("help")) {
    std::fputs(kHelp, stdout);
    return tn::cli::kExitOk;
  }
  const bool quiet = args->has("quiet");
  auto world = args->require("world");
  if (!world) return bad(world.status().message());
  auto mission = args->require("mission");
  if (!mission) return bad(mission.status().message());
  if (!fs::exists(*world)) return bad("--world '" + *world + "' does not exist");
  if (!fs::exists(*mission)) return bad("--mission '" + *mission + "' does not exist");
  auto timeout = args->number("timeout-s", 120.0);
  if (!timeout) return bad(timeout.status().message());
  auto band = args->number("gap-band", 0.5);
  if (!band) return bad(band.status().message());
  if (!(*timeout > 0) || !(*band > 0)) return bad("--timeout-s and --gap-band must be > 0");
  auto load_n = args->integer("load", 0);
  if (!load_n) return bad(load_n.status().message());
  if (*load_n < 0 || *load_n > 64) return bad("--load must be in [0, 64]");
  std::vector<FaultSpec> faults;
  if (args->has("fault")) {
    auto f = parse_faults(args->get("fault"));
    if (!f) return bad(f.status().message());
    faults = *f;
  }

  std::optional<tn::map::WorldInfo> info;
  {
    std::string ipath = args->get("world-info");
    if (ipath.empty()) {
      fs::path guess = fs::path(*world).replace_extension(".yaml");
      if (fs::exists(guess)) ipath = guess.string();
    }
    if (!ipath.empty()) {
      auto wi = tn::map::load_world_info(ipath);
      if (!wi) return bad(wi.status().message());
      info = *wi;
    }
  }
  std::optional<Eigen::Vector3d> start;
  if (args->has("start")) {
    auto s = args->vec3("start");
    if (!s) return bad(s.status().message());
    start = *s;
  } else if (info) {
    start = info->start;
  }

  std::string bin = args->get("bin");
  if (bin.empty()) bin = fs::read_symlink("/proc/self/exe").parent_path().string();
  std::map<std::string, std::string> exe;
  for (const char* n : {"tn-driver", "tn-mapper", "tn-planner", "tn-tracker"}) {
    exe[n] = find_bin(bin, n);
    if (exe[n].empty()) return bad(std::string(n) + " not found in " + bin + " (build it or pass --bin)");
  }
  auto config = [&](const char* flag, const char* rel) -> std::string {
    std::string p = args->get(flag);
    if (p.empty()) p = tn::find_repo_file(rel);
    return p;
  };
  const std::string driver_cfg = config("driver-config", "config/driver.yaml");
  const std::string mapper_cfg = config("mapper-config", "config/mapper.yaml");
  const std::string tracker_cfg = config("tracker-config", "config/tracker.yaml");
  const std::string node_cfg = config("planner-node-config", "config/planner_node.yaml");
  const std::string planner_cfg = config("planner-config", "config/planner.yaml");
  for (const auto& [flag, rel, p] : {std::tuple{"driver-config", "config/driver.yaml", driver_cfg},
                                     {"mapper-config", "config/mapper.yaml", mapper_cfg},
                                     {"tracker-config", "config/tracker.yaml", tracker_cfg},
                                     {"planner-node-config", "config/planner_node.yaml", node_cfg},
                                     {"planner-config", "config/planner.yaml", planner_cfg}}) {
    if (p.empty())  // not given, and no repository checkout found from here or the binary's directory
      return bad(std::string("no --") + flag + " given and no " + rel + " found (run from a checkout or pass --" +
                 flag + " FILE)");
    if (!fs::exists(p)) return bad(std::string("--") + flag + ": config file '" + p + "' not found");
  }

  int domain = -1;
  if (args->has("domain")) {
    auto d = args->integer("domain", 0);
    if (!d) return bad(d.status().message());
    domain = *d;
  } else if (const char* e = std::getenv("TN_DDS_DOMAIN"); e && *e) {
    domain = std::atoi(e);
  } else {
    domain = 100 + static_cast<int>(::getpid() % 100);
  }
  if (domain < 0 || domain > 232) return bad("--domain must be in [0, 232]");
  ::setenv("TN_DDS_DOMAIN", std::to_string(domain).c_str(), 1);

  const fs::path out = args->get("out", "/tmp/tn-fly");
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return bad("cannot create --out '" + out.string() + "': " + ec.message());

  // --load: forked before any DDS entity exists here (the children share none of its state).
  tn::cli::BusyLoad load(static_cast<int>(*load_n));  // until the daemons have stopped
  // The observer.
  tt::ParticipantOptions po;
  po.domain_id = domain;
  po.name = "tn-fly";
  po.identity = "tn-spy";  // DDS Security: it only watches the bus
  auto dp = tt::Participant::create(po);
  if (!dp) return bad(dp.status().message());
  Record rec;
  // The LiDAR's mount (the clouds are in the sensor frame): driver config sim.lidar.extrinsic.
  Eigen::Vector3d ext_t(0.0, 0.0, 0.05), ext_rpy = Eigen::Vector3d::Zero();
  if (auto dc = tn::ConfigNode::load_file(driver_cfg)) {
    const tn::Status st1 = dc->get("sim.lidar.extrinsic.translation", ext_t, tn::Range::Closed(-10, 10), "m");
    const tn::Status st2 = dc->get("sim.lidar.extrinsic.rpy", ext_rpy, tn::Range::Closed(-360, 360), "deg");
    if (!st1.ok() || !st2.ok()) return bad(!st1.ok() ? st1.message() : st2.message());
  }
  const Eigen::Vector3d rpy = ext_rpy * (M_PI / 180.0);
  const Eigen::Matrix3d ext_R =
      (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  std::optional<tn::map::Gap> wall1;
  if (info && !info->gaps.empty()) {
    wall1 = info->gaps.front();
    for (const auto& g : info->gaps)
      if ((g.center - info->start).norm() < (wall1->center - info->start).norm()) wall1 = g;
  }
  auto scan_hits_wall1 = [&](const TruthSample& pose, const std::vector<float>& pts) {
    std::size_t n = 0;
    const tn::map::Aabb inner = info->bounds.expanded(-0.2);
    const Eigen::Matrix3d R = pose.q.toRotationMatrix();
    for (std::size_t i = 0; i + 3 < pts.size(); i += 4) {
      const Eigen::Vector3d q = pose.p + R * (ext_t + ext_R * Eigen::Vector3d(pts[i], pts[i + 1], pts[i + 2]));
      if (std::abs((q - wall1->center).dot(wall1->normal)) < 0.5 * wall1->thickness + 0.15 && inner.contains(q)) ++n;
    }
    return n;
  };

  tt::SubscriberOptions<tn_msgs::SimClock> oc;
  oc.on_sample = [&](const tn_msgs::SimClock& m, const tt::ReceiveInfo&) {
    std::lock_guard<std::mutex> lock(rec.mu);
    rec.now = std::max(rec.now, m.stamp_ns());
    if (m.rate_factor() > 0) rec.running = true;
  };
  tt::SubscriberOptions<tn_msgs::Odometry> og;
  og.on_sample = [&](const tn_msgs::Odometry& m, const tt::ReceiveInfo&) {
    const tt::OdometryFields f = tt::odometry_from_msg(m);
    std::lock_guard<std::mutex> lock(rec.mu);
    if (!rec.running) return;
    rec.truth.push_back({f.stamp_ns, f.position, f.linear_velocity, f.orientation});
    if (wall1 && !rec.first_wall_scan_ns) rec.truth_by_stamp[f.stamp_ns] = rec.truth.size() - 1;
  };
  tt::SubscriberOptions<tn_msgs::PointCloud> opc;
  opc.on_sample = [&](const tn_msgs::PointCloud& m, const tt::ReceiveInfo&) {
    std::lock_guard<std::mutex> lock(rec.mu);
    if (!wall1 || rec.first_wall_scan_ns || m.point_stride() != 4) return;
    rec.pending_clouds.emplace_back(m.header().stamp_ns(), m.data());
    // Clouds wait for the ground truth of their stamp (a few ms); check in stamp order.
    while (!rec.pending_clouds.empty() && !rec.first_wall_scan_ns) {
      auto& [stamp, pts] = rec.pending_clouds.front();
      auto it = rec.truth_by_stamp.find(stamp);
      if (it == rec.truth_by_stamp.end()) {
        if (rec.pending_clouds.size() < 4) break;
        rec.pending_clouds.erase(rec.pending_clouds.begin());  // no pose for it: skip
        continue;
      }
      const std::size_t n = scan_hits_wall1(rec.truth[it->second], pts);
      if (n >= 3) {
        rec.first_wall_scan_ns = stamp;
        rec.first_wall_points = n;
      }
      rec.pending_clouds.erase(rec.pending_clouds.begin());
    }
    if (rec.first_wall_scan_ns) {
      rec.pending_clouds.clear();
      rec.truth_by_stamp.clear();
    }
  };
  tt::SubscriberOptions<tn_msgs::Trajectory> otr;
  otr.on_sample = [&](const tn_msgs::Trajectory& m, const tt::ReceiveInfo&) {
    tt::TrajectoryMeta meta;
    auto tr = tt::from_msg(m, &meta);
    if (!tr) return;
    std::lock_guard<std::mutex> lock(rec.mu);
    // Against the newest maps: samples in space none of the last maps knows, or in occupied cells.
    if (!rec.maps.empty()) {
      bool unseen_plan = false;
      for (double s = 0;; s += 0.05) {
        const double ss = std::min(s, tr->duration());
        const Eigen::Vector3d q = tr->position(ss);
        ++rec.plan_samples;
        bool inside_any = false, known_any = false;
        for (const auto& mp : rec.maps) {
          const Eigen::Vector3d rel = (q - mp->origin) / mp->resolution_m;
          const Eigen::Vector3i c(static_cast<int>(std::floor(rel.x())), static_cast<int>(std::floor(rel.y())),
                                  static_cast<int>(std::floor(rel.z())));
          if ((c.array() < 0).any() || (c.array() >= mp->dims.array()).any()) continue;
          inside_any = true;
          const auto st = mp->state(c);
          known_any |= st != tn::map::CellState::kUnknown;
          if (mp == rec.maps.back() && st == tn::map::CellState::kOccupied) ++rec.plan_samples_occupied;
        }
        if (!rec.seen.empty()) {
          const Eigen::Vector3d rel = (q - rec.seen_origin) / rec.seen_res;
          const Eigen::Vector3i c(static_cast<int>(std::floor(rel.x())), static_cast<int>(std::floor(rel.y())),
                                  static_cast<int>(std::floor(rel.z())));
          const bool in = (c.array() >= 0).all() && (c.array() < rec.seen_dims.array()).all();
          // Seen by any map so far (the grid, updated every 5th map) or by one of the last 5 maps.
          inside_any |= in;
          known_any |=
              in &&
              rec.seen[(static_cast<std::size_t>(c.z()) * rec.seen_dims.y() + c.y()) * rec.seen_dims.x() + c.x()] != 0;
        }
        if (!inside_any)
          ++rec.plan_samples_outside;
        else if (!known_any) {
          ++rec.plan_samples_unseen;
          unseen_plan = true;
        }
        if (ss >= tr->duration()) break;
      }
      rec.plans_unseen += unseen_plan;
    }
    rec.plans.push_back({meta.plan_id, rec.now, meta.start_time_ns, std::move(*tr)});
  };
  tt::SubscriberOptions<tn_msgs::OccupancyMap> omap;
  omap.on_sample = [&](const tn_msgs::OccupancyMap& m, const tt::ReceiveInfo&) {
    auto snap = tt::from_msg(m);
    if (!snap) return;
    auto keep = std::make_shared<const tn::map::OccupancySnapshot>(std::move(*snap));
    std::lock_guard<std::mutex> lock(rec.mu);
    if (info && info->bounds.valid() && keep->resolution_m > 0) {
      if (rec.seen.empty()) {
        rec.seen_res = keep->resolution_m;
        // On the map lattice (origin_cell · h), covering the world's box.
        const Eigen::Vector3d lo = (info->bounds.min / rec.seen_res).array().floor() * rec.seen_res;
        rec.seen_origin = lo;
        rec.seen_dims = ((info->bounds.max - lo) / rec.seen_res).array().ceil().cast<int>().max(1);
        rec.seen.assign(static_cast<std::size_t>(rec.seen_dims.prod()), 0);
      }
      if (keep->resolution_m == rec.seen_res && rec.maps_received % 5 == 0) {
        // Only the overlap of this map's window with the grid (the forest's grid is 2025 x 125 x 50).
        const Eigen::Vector3i off =
            ((rec.seen_origin - keep->origin) / rec.seen_res).array().round().cast<int>();  // seen cell 0 in the map
        const Eigen::Vector3i lo = (-off).cwiseMax(0), hi = (keep->dims - off).cwiseMin(rec.seen_dims);
        for (int z = lo.z(); z < hi.z(); ++z)
          for (int y = lo.y(); y < hi.y(); ++y)
            for (int x = lo.x(); x < hi.x(); ++x) {
              const Eigen::Vector3i c = off + Eigen::Vector3i(x, y, z);
              if (keep->state(c) != tn::map::CellState::kUnknown)
                rec.seen[(static_cast<std::size_t>(z) * rec.seen_dims.y() + y) * rec.seen_dims.x() + x] = 1;
            }
      }
    }
    rec.maps.push_back(std::move(keep));
    while (rec.maps.size() > 5) rec.maps.pop_front();
    if (rec.maps_received > 0 && rec.running)
      rec.map_gap_max_ns = std::max(rec.map_gap_max_ns, rec.now - rec.last_map_ns);
    rec.last_map_ns = rec.now;
    ++rec.maps_received;
  };
  tt::SubscriberOptions<tn_msgs::PlannerStatus> ost;
  ost.on_sample = [&](const tn_msgs::PlannerStatus& m, const tt::ReceiveInfo&) {
    StatusRow r;
    r.plan_id = m.plan_id();
    r.state = static_cast<int>(m.state());
    r.lqmt = m.time_lqmt_s();
    r.search = m.time_search_s();
    r.corridor = m.time_corridor_s();
    r.se3 = m.time_se3_s();
    r.r3 = m.time_r3_s();
    r.verify = m.time_verify_s();
    r.refine = m.time_refine_s();
    r.total = m.time_total_s();
    r.segments = static_cast<int>(m.segment_decisions().size());
    for (auto d : m.segment_decisions()) r.se3_segments += d == tn_msgs::SEGMENT_DECISION_SE3;
    r.stamp = m.header().stamp_ns();
    r.reason = m.reason();
    r.recovery = m.recovery();
    std::lock_guard<std::mutex> lock(rec.mu);
    if (m.state() == tn_msgs::PLANNER_STATE_GOAL_REACHED && !rec.goal_reached) {
      rec.goal_reached = true;
      rec.goal_ns = std::max(rec.now, r.stamp);
    }
    rec.status.push_back(std::move(r));
  };
  tt::SubscriberOptions<tn_msgs::Heartbeat> ohb;
  ohb.on_sample = [&](const tn_msgs::Heartbeat& m, const tt::ReceiveInfo&) {
    std::lock_guard<std::mutex> lock(rec.mu);
    // The last detail before the daemon's "stopping" heartbeat (its counters, in the summary).
    if (m.state() != tn_msgs::NODE_STATE_STOPPING) rec.hb_detail[m.node_name()] = m.detail();
    rec.hb_state[m.node_name()] = static_cast<int>(m.state());
    ++rec.hb_count[m.node_name()];
  };
  auto s_clock = tt::Subscriber<tn_msgs::SimClock>::create(*dp, tt::topics::kClock, oc);
  auto s_truth = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kGroundTruth, og);
  auto s_cloud = tt::Subscriber<tn_msgs::PointCloud>::create(*dp, tt::topics::kLidarPoints, opc);
  auto s_traj = tt::Subscriber<tn_msgs::Trajectory>::create(*dp, tt::topics::kTrajectory, otr);
  auto s_status = tt::Subscriber<tn_msgs::PlannerStatus>::create(*dp, tt::topics::kPlannerStatus, ost);
  auto s_hb = tt::Subscriber<tn_msgs::Heartbeat>::create(*dp, tt::topics::kHeartbeat, ohb);
  auto s_map = tt::Subscriber<tn_msgs::OccupancyMap>::create(*dp, tt::topics::kMap, omap);
  for (const tn::Status* s : {&s_clock.status(), &s_truth.status(), &s_cloud.status(), &s_traj.status(),
                              &s_status.status(), &s_hb.status(), &s_map.status()})
    if (!s->ok()) return bad(s->message());

  struct sigaction sa {};
  sa.sa_sigaction = on_signal;
  sa.sa_flags = SA_SIGINFO;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);

  // The daemons: driver (paused until the first command), mapper, planner; the tracker last, once
  // the others are up, since its first command starts the sim clock.
  std::vector<std::unique_ptr<Daemon>> daemons;
  auto spawn = [&](const std::string& name, std::vector<std::string> a) {
    a.insert(a.begin(), exe[name]);
    daemons.push_back(std::make_unique<Daemon>(name, a, (out / (name + ".log")).string()));
    if (!daemons.back()->started()) {
      std::fprintf(stderr, "tn fly: cannot start %s\n", exe[name].c_str());
      return false;
    }
    return true;
  };
  std::vector<std::string> dargs = {"--config", driver_cfg, "--world", *world};
  if (start) dargs.insert(dargs.end(), {"--start", tn::str(start->x(), ",", start->y(), ",", start->z())});
  if (args->has("rate-factor")) dargs.insert(dargs.end(), {"--rate-factor", args->get("rate-factor")});
  const auto wall_begin = std::chrono::steady_clock::now();
  auto wall_s = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count(); };
  // --record: `tn record` (this binary) joins first, so it has every writer from its first sample on.
  std::unique_ptr<Daemon> recorder;
  if (args->has("record")) {
    const std::string self = fs::read_symlink("/proc/self/exe").string();
    recorder = std::make_unique<Daemon>(
        "tn-record", std::vector<std::string>{self, "record", args->get("record"), "--domain", std::to_string(domain)},
        (out / "tn-record.log").string());
    if (!recorder->started()) return bad("cannot start `" + self + " record`");
    // Ready once it says "recording to" (its participant exists), at most 10 s.
    for (int i = 0; i < 1000 && !g_signal; ++i) {
      std::ifstream log(out / "tn-record.log");
      const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
      if (text.find("recording to") != std::string::npos) break;
      if (recorder->poll()) return bad("tn record exited at start: " + text.substr(0, 400));
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  bool ok = spawn("tn-driver", dargs) && spawn("tn-mapper", {"--config", mapper_cfg}) &&
            spawn("tn-planner", {"--config", node_cfg, "--planner", planner_cfg, "--mission", *mission});
  std::string why_stop;
  if (ok) {
    // Wait (wall, at most 30 s) for the driver's heartbeat (sent on the wall clock while its sim
    // clock is paused; the mapper's and planner's follow the paused sim clock, so only their first
    // one exists), then give discovery among the others a moment.
    while (wall_s() < 30 && !g_signal) {
      {
        std::lock_guard<std::mutex> lock(rec.mu);
        if (rec.hb_state.count("tn-driver")) break;
      }
      for (auto& d : daemons)
        if (d->poll()) why_stop = d->name() + " exited with " + std::to_string(*d->poll()) + " at start";
      if (!why_stop.empty()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (why_stop.empty() && wall_s() >= 30) why_stop = "tn-driver did not come up within 30 s";
    for (int i = 0; i < 150 && why_stop.empty() && !g_signal; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (why_stop.empty() && !g_signal) ok = spawn("tn-tracker", {"--config", tracker_cfg});
  }
  if (!quiet)
    std::printf("fly: domain %d, world %s, mission %s, logs in %s\n", domain, world->c_str(), mission->c_str(),
                out.c_str());
  std::fflush(stdout);

  double last_print = -1e9;
  tn::TimeNs t_begin = -1;
  // Fault injection state, one per --fault entry.
  struct FaultRun {
    FaultSpec spec;
    int done = 0;
    double last_fire = -1e18, last_back = -1e18;
    int phase = 0;  // 0 idle, 1 waiting for the exit, 2 waiting to restart, 3 waiting until it is back
    double exit_wall = 0, restart_wall = 0;
    std::uint64_t hb_at_restart = 0;
    std::size_t plans_at_fire = 0, plans_at_restart = 0;
    std::size_t event = 0;
  };
  std::vector<FaultRun> runs;
  for (const auto& f : faults) runs.push_back({f});
  std::vector<FaultEvent> events;
  int restarts_total = 0;
  std::set<std::string> shm_files_killed;  // owned by instances SIGKILLed here (left behind: expected)  // restarted
                                           // daemons get DDS participant ids 30, 31, ... (fresh ports)
  auto daemon_of = [&](const std::string& name) -> Daemon* {
    for (auto& d : daemons)
      if (d->name() == name) return d.get();
    return nullptr;
  };
  auto expected_down = [&](const Daemon* d) {
    for (const auto& r : runs)
      if (r.spec.daemon == d->name() && (r.phase == 1 || r.phase == 2)) return true;
    return false;
  };
  while (ok && why_stop.empty()) {
    if (g_signal) {
      why_stop = tn::str("signal ", g_signal.load(), " from pid ", g_signal_pid.load());
      break;
    }
    for (auto& d : daemons)
      if (expected_down(d.get())) {
        continue;
      } else if (auto c = d->poll()) {
        why_stop = tn::str(d->name(), " exited with ", *c);
        break;
      }
    if (!why_stop.empty()) break;
    if (!runs.empty()) {
      double t = -1, speed = 0;
      std::size_t nplans_now = 0;
      std::string tracker_mode;
      std::map<std::string, std::uint64_t> hbc;
      {
        std::lock_guard<std::mutex> lock(rec.mu);
        if (t_begin >= 0) t = tn::ns_to_s(rec.now - t_begin);
        if (!rec.truth.empty()) speed = rec.truth.back().v.norm();
        nplans_now = rec.plans.size();
        hbc = rec.hb_count;
        const std::string& td = rec.hb_detail["tn-tracker"];
        if (const auto k = td.find("mode="); k != std::string::npos)
          tracker_mode = td.substr(k + 5, td.find(' ', k) - k - 5);
      }
      for (FaultRun& r : runs) {
        if (t < 0) break;
        Daemon* d = daemon_of(r.spec.daemon);
        if (!d) continue;
        if (r.phase == 0) {
          if (r.done >= r.spec.count || t < std::max(r.spec.t_s, r.last_back + r.spec.period_s)) continue;
          FaultEvent ev;
          ev.action = r.spec.action;
          ev.daemon = r.spec.daemon;
          ev.index = ++r.done;
          ev.t_s = t;
          ev.speed_mps = speed;
          r.last_fire = t;
          r.plans_at_fire = nplans_now;
          r.event = events.size();
          if (!tracker_mode.empty()) ev.tracker_modes.insert(tracker_mode);
          events.push_back(ev);
          if (!quiet)
            std::printf("fly: fault %s %s #%d at sim %.2f s (speed %.2f m/s)\n", ev.action.c_str(), ev.daemon.c_str(),
                        ev.index, t, speed);
          if (r.spec.action == "stall") {
            d->signal(SIGUSR2);
            r.hb_at_restart = hbc[r.spec.daemon];
            r.phase = 3;
            // The stall blocks the loop; "back" is the first heartbeat after one more than now.
          } else {
            if (r.spec.action == "kill")
              for (const auto& f : tt::shm_files_locked_by(d->pid())) shm_files_killed.insert(f);
            d->signal(r.spec.action == "kill" ? SIGKILL : SIGTERM);
            r.exit_wall = wall_s();
            r.phase = 1;
          }
          continue;
        }
        FaultEvent& ev = events[r.event];
        if (!tracker_mode.empty()) ev.tracker_modes.insert(tracker_mode);
        if (r.phase == 1) {
          if (auto c = d->poll()) {
            ev.exit_code = *c;
            ev.exited_wall_s = wall_s();
            r.exit_wall = wall_s();
            r.phase = 2;
          } else if (wall_s() - r.exit_wall > 5.0) {
            d->signal(SIGKILL);  // SIGTERM not honoured within 5 s
          }
        } else if (r.phase == 2) {
          if (wall_s() >= r.exit_wall + r.spec.restart_delay_s) {
            ev.plans_while_down = nplans_now - r.plans_at_fire;
            if (!d->restart(30 + (restarts_total++ % 60))) {
              why_stop = "cannot restart " + d->name();
              break;
            }
            ev.restarted_s = t;
            r.restart_wall = wall_s();
            r.hb_at_restart = hbc[r.spec.daemon];
            r.plans_at_restart = nplans_now;
            r.phase = 3;
          }
        } else if (r.phase == 3) {
          const bool back = r.spec.daemon == "tn-planner" && r.spec.action != "stall"
                                ? nplans_now > r.plans_at_restart
                                : hbc[r.spec.daemon] > r.hb_at_restart + (r.spec.action == "stall" ? 1 : 0);
          if (r.spec.action != "stall" && hbc[r.spec.daemon] == r.hb_at_restart && wall_s() - r.restart_wall > 5.0 &&
              ev.retries < 5) {
            // The new instance has not said a word in 5 s (seen after SIGKILLs: a restarted
            // participant that never hears the driver's clock): what a watchdog would do.
            if (!quiet)
              std::printf("fly: fault %s %s #%d: the restarted instance is silent after 5 s: SIGKILL, start again\n",
                          ev.action.c_str(), ev.daemon.c_str(), ev.index);
            for (const auto& f : tt::shm_files_locked_by(d->pid())) shm_files_killed.insert(f);
            d->signal(SIGKILL);
            d->stop(1.0);
            ++ev.retries;
            if (!d->restart(30 + (restarts_total++ % 60))) {
              why_stop = "cannot restart " + d->name();
              break;
            }
            r.restart_wall = wall_s();
            continue;
          }
          if (back) {
            ev.back_s = t;
            r.last_back = t;
            r.phase = 0;
            if (!quiet)
              std::printf("fly: fault %s %s #%d: back at sim %.2f s (%.2f s after the injection)\n", ev.action.c_str(),
                          ev.daemon.c_str(), ev.index, t, t - ev.t_s);
          }
        }
      }
      if (!why_stop.empty()) break;
    }
    tn::TimeNs now;
    bool reached;
    std::size_t nplans, nstatus;
    Eigen::Vector3d p = Eigen::Vector3d::Constant(std::nan(""));
    std::string pdetail, ddetail;
    {
      std::lock_guard<std::mutex> lock(rec.mu);
      now = rec.now;
      reached = rec.goal_reached;
      nplans = rec.plans.size();
      nstatus = rec.status.size();
      if (!rec.truth.empty()) p = rec.truth.back().p;
      pdetail = rec.hb_detail["tn-planner"];
      ddetail = rec.hb_detail["tn-driver"];
      if (rec.running && t_begin < 0) t_begin = now;
    }
    if (reached) {
      why_stop = "goal reached";
      break;
    }
    if (t_begin >= 0 && tn::ns_to_s(now - t_begin) > *timeout) {
      why_stop = tn::str("timeout after ", *timeout, " sim s");
      break;
    }
    if (!quiet && wall_s() - last_print >= 2.0) {
      last_print = wall_s();
      const auto c = ddetail.find("contacts=");
      std::printf("fly: wall %5.1f s  sim %5.1f s  p (%6.2f, %5.2f, %4.2f)  plans %zu/%zu  %s  [%s]\n", wall_s(),
                  tn::ns_to_s(now), p.x(), p.y(), p.z(), nplans, nstatus,
                  c == std::string::npos ? "" : ddetail.substr(c, ddetail.find(' ', c) - c).c_str(),
                  pdetail.substr(0, pdetail.find(" map_ms")).c_str());
      std::fflush(stdout);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // Let the vehicle settle a moment after the goal so the end of the flight is recorded.
  if (why_stop == "goal reached") std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // The shared-memory files each running daemon owns (its DDS segments and their lock files).
  std::set<std::string> shm_files;
  for (auto& d : daemons)
    if (d->started() && !d->poll())
      for (const auto& f : tt::shm_files_locked_by(d->pid())) shm_files.insert(f);
  std::map<std::string, int> codes;
  for (auto it = daemons.rbegin(); it != daemons.rend(); ++it) codes[(*it)->name()] = (*it)->stop(5.0);
  load.stop();
  if (recorder) codes["tn-record"] = recorder->stop(30.0);  // finishing the file (summary) takes a moment
  if (!quiet) std::printf("fly: stopped: %s\n", why_stop.c_str());

  // --- evaluation
  std::lock_guard<std::mutex> lock(rec.mu);
  std::sort(rec.plans.begin(), rec.plans.end(), [](const Plan& a, const Plan& b) { return a.id < b.id; });
  // Contacts: the driver's summary line.
  long contacts = -1;
  {
    std::ifstream in(out / "tn-driver.log");
    std::string line;
    while (std::getline(in, line)) {
      const auto k = line.find("DRIVER {");
      if (k == std::string::npos) continue;
      const auto c = line.find("\"contacts\": ", k);
      if (c != std::string::npos) contacts = std::atol(line.c_str() + c + 12);
    }
  }
  std::ofstream tcsv(out / "truth.csv");
  tcsv << "t,x,y,z,vx,vy,vz,rx,ry,rz,in_gap\n";
  double se_all = 0, se_gap = 0, max_gap = 0;
  std::size_t n_all = 0, n_gap = 0;
  for (const TruthSample& s : rec.truth) {
    const auto r = reference_at(rec.plans, s.t);
    bool in_gap = false;
    if (info)
      for (const auto& g : info->gaps) in_gap |= std::abs((s.p - g.center).dot(g.normal)) <= *band;
    char line[256];
    const Eigen::Vector3d rr = r ? *r : Eigen::Vector3d::Constant(std::nan(""));
    std::snprintf(line, sizeof(line), "%.4f,%.4f,%.4f,%.4f,%.3f,%.3f,%.3f,%.4f,%.4f,%.4f,%d\n", tn::ns_to_s(s.t),
                  s.p.x(), s.p.y(), s.p.z(), s.v.x(), s.v.y(), s.v.z(), rr.x(), rr.y(), rr.z(), in_gap ? 1 : 0);
    tcsv << line;
    if (!r) continue;
    const double e2 = (s.p - *r).squaredNorm();
    se_all += e2;
    ++n_all;
    if (in_gap) {
      se_gap += e2;
      ++n_gap;
      max_gap = std::max(max_gap, std::sqrt(e2));
    }
  }
  std::ofstream pcsv(out / "plans.csv");
  pcsv << "plan_id,t,x,y,z\n";
  for (const Plan& p : rec.plans)
    for (double s = 0;; s += 0.05) {
      const double ss = std::min(s, p.traj.duration());
      const Eigen::Vector3d q = p.traj.position(ss);
      char line[160];
      std::snprintf(line, sizeof(line), "%llu,%.4f,%.4f,%.4f,%.4f\n", static_cast<unsigned long long>(p.id),
                    tn::ns_to_s(p.start_ns) + ss, q.x(), q.y(), q.z());
      pcsv << line;
      if (ss >= p.traj.duration()) break;
    }
  std::ofstream scsv(out / "status.csv");
  scsv << "plan_id,state,t,lqmt_s,search_s,corridor_s,se3_s,r3_s,verify_s,refine_s,total_s,segments,se3_segments,"
          "recovery,reason\n";
  std::vector<double> tot, lq, se, co, s3, r3, ve, rf;
  std::size_t failures = 0;
  for (const StatusRow& r : rec.status) {
    std::string reason = r.reason;
    std::replace(reason.begin(), reason.end(), ',', ';');
    std::replace(reason.begin(), reason.end(), '\n', ' ');
    scsv << r.plan_id << ',' << r.state << ',' << num(tn::ns_to_s(r.stamp)) << ',' << num(r.lqmt, 6) << ','
         << num(r.search, 6) << ',' << num(r.corridor, 6) << ',' << num(r.se3, 6) << ',' << num(r.r3, 6) << ','
         << num(r.verify, 6) << ',' << num(r.refine, 6) << ',' << num(r.total, 6) << ',' << r.segments << ','
         << r.se3_segments << ',' << r.recovery << ',' << reason << '\n';
    if (r.state == tn_msgs::PLANNER_STATE_SUCCEEDED) {
      tot.push_back(r.total * 1e3);
      lq.push_back(r.lqmt * 1e3);
      se.push_back(r.search * 1e3);
      co.push_back(r.corridor * 1e3);
      s3.push_back(r.se3 * 1e3);
      r3.push_back(r.r3 * 1e3);
      ve.push_back(r.verify * 1e3);
      rf.push_back(r.refine * 1e3);
    } else if (r.state == tn_msgs::PLANNER_STATE_FAILED) {
      ++failures;
    }
  }
  std::vector<double> all_tot;
  for (const StatusRow& r : rec.status)
    if (r.state == tn_msgs::PLANNER_STATE_SUCCEEDED || r.state == tn_msgs::PLANNER_STATE_FAILED)
      all_tot.push_back(r.total * 1e3);

  const tn::TimeNs t0 = rec.plans.empty() ? 0 : rec.plans.front().start_ns;
  const tn::TimeNs t_end = rec.goal_reached ? rec.goal_ns : rec.now;
  const double flight_s = rec.plans.empty() ? 0.0 : tn::ns_to_s(t_end - t0);
  bool reached = rec.goal_reached;
  double goal_dist = std::nan("");
  if (info && !rec.truth.empty()) goal_dist = (rec.truth.back().p - info->goal).norm();
  const double gap_rms = n_gap ? std::sqrt(se_gap / n_gap) : std::nan("");
  const double rms = n_all ? std::sqrt(se_all / n_all) : std::nan("");
  const std::size_t replans = rec.plans.size();
  const double first_plan_s = rec.plans.empty() ? std::nan("") : tn::ns_to_s(rec.plans.front().recv_ns);
  const double first_wall_s = rec.first_wall_scan_ns ? tn::ns_to_s(*rec.first_wall_scan_ns) : std::nan("");
  double first_wall_dist = std::nan("");
  if (wall1 && !rec.truth.empty()) first_wall_dist = std::abs((rec.truth.front().p - wall1->center).dot(wall1->normal));

  // --- fluency: the flight against an offline plan of the same mission on the world's full cloud
  // (the same planner and vehicle configs, from rest to rest through every waypoint in turn).
  const Fluency flu = fluency(rec, *world, info, start, *mission, planner_cfg, t0, t_end, quiet);

  std::ostringstream js;
  js << "{\"reached\": " << (reached ? "true" : "false") << ", \"contacts\": " << contacts
     << ", \"gap_rms_error_m\": " << num(gap_rms) << ", \"replans\": " << replans
     << ", \"replan_median_ms\": " << num(median(tot), 2) << ", \"flight_time_s\": " << num(flight_s, 2)
     << ", \"replan_rate_hz\": " << num(flight_s > 0 ? replans / flight_s : std::nan(""), 3)
     << ", \"plan_failures\": " << failures << ", \"attempt_median_ms\": " << num(median(all_tot), 2)
     << ", \"offline_duration_s\": " << num(flu.offline_duration_s, 3)
     << ", \"offline_length_m\": " << num(flu.offline_length_m, 3)
     << ", \"flown_length_m\": " << num(flu.flown_length_m, 3)
     << ", \"time_ratio\": " << num(reached ? flight_s / flu.offline_duration_s : std::nan(""), 3)
     << ", \"length_ratio\": " << num(reached ? flu.flown_length_m / flu.offline_length_m : std::nan(""), 3)
     << ", \"progress_reversals\": " << flu.progress_reversals << ", \"recoveries\": " << flu.recoveries
     << ", \"attempt_success_rate\": " << num(flu.attempt_success_rate, 3)
     << ", \"offline_plan\": " << tn::json::quote(flu.offline_note)
     << ", \"stage_median_ms\": {\"lqmt\": " << num(median(lq), 3) << ", \"search\": " << num(median(se), 3)
     << ", \"corridor\": " << num(median(co), 3) << ", \"se3\": " << num(median(s3), 3)
     << ", \"r3\": " << num(median(r3), 3) << ", \"verify\": " << num(median(ve), 3)
     << ", \"refine\": " << num(median(rf), 3) << "}"
     << ", \"rms_error_m\": " << num(rms) << ", \"gap_max_error_m\": " << num(n_gap ? max_gap : std::nan(""))
     << ", \"gap_samples\": " << n_gap << ", \"goal_distance_m\": " << num(goal_dist, 3)
     << ", \"first_plan_sim_s\": " << num(first_plan_s, 3) << ", \"first_wall_scan_sim_s\": " << num(first_wall_s, 3)
     << ", \"first_wall_points\": " << rec.first_wall_points
     << ", \"start_wall_distance_m\": " << num(first_wall_dist, 3)
     << ", \"sim_time_s\": " << num(tn::ns_to_s(rec.now), 2) << ", \"wall_time_s\": " << num(wall_s(), 1)
     << ", \"stop\": " << tn::json::quote(why_stop) << ", \"load\": " << *load_n << ", \"exit_codes\": {";
  bool first = true;
  for (const auto& [n, c] : codes) {
    js << (first ? "" : ", ") << tn::json::quote(n) << ": " << c;
    first = false;
  }
  js << "}";
  const Eigen::Vector3d final_p = rec.truth.empty() ? Eigen::Vector3d::Constant(std::nan("")) : rec.truth.back().p;
  js << ", \"final_position\": [" << num(final_p.x(), 3) << ", " << num(final_p.y(), 3) << ", " << num(final_p.z(), 3)
     << "], \"maps_received\": " << rec.maps_received
     << ", \"map_gap_max_s\": " << num(tn::ns_to_s(rec.map_gap_max_ns), 3) << ", \"plan_samples\": " << rec.plan_samples
     << ", \"plan_samples_unseen\": " << rec.plan_samples_unseen << ", \"plans_unseen\": " << rec.plans_unseen
     << ", \"plan_samples_occupied\": " << rec.plan_samples_occupied
     << ", \"plan_samples_outside_map\": " << rec.plan_samples_outside << ", \"pids\": {";
  first = true;
  for (const auto& d : daemons) {
    js << (first ? "" : ", ") << tn::json::quote(d->name()) << ": [";
    for (std::size_t i = 0; i < d->pids().size(); ++i) js << (i ? ", " : "") << d->pids()[i];
    js << "]";
    first = false;
  }
  js << "}, \"restarts\": {";
  first = true;
  for (const auto& d : daemons) {
    js << (first ? "" : ", ") << tn::json::quote(d->name()) << ": " << (d->pids().empty() ? 0 : d->pids().size() - 1);
    first = false;
  }
  js << "}, \"heartbeat_detail\": {";
  first = true;
  for (const auto& [n, det] : rec.hb_detail) {
    js << (first ? "" : ", ") << tn::json::quote(n) << ": " << tn::json::quote(det);
    first = false;
  }
  js << "}, \"shm_files\": [";
  first = true;
  for (const auto& f : shm_files) {
    js << (first ? "" : ", ") << tn::json::quote(f);
    first = false;
  }
  js << "], \"shm_files_killed\": [";
  first = true;
  for (const auto& f : shm_files_killed) {
    js << (first ? "" : ", ") << tn::json::quote(f);
    first = false;
  }
  js << "], \"faults\": [";
  for (std::size_t i = 0; i < events.size(); ++i) {
    const FaultEvent& e = events[i];
    js << (i ? ", " : "") << "{\"action\": " << tn::json::quote(e.action)
       << ", \"daemon\": " << tn::json::quote(e.daemon) << ", \"index\": " << e.index << ", \"t_s\": " << num(e.t_s, 3)
       << ", \"speed_mps\": " << num(e.speed_mps, 3) << ", \"exit_code\": " << e.exit_code
       << ", \"restarted_s\": " << num(e.restarted_s >= 0 ? e.restarted_s : NAN, 3)
       << ", \"back_s\": " << num(e.back_s >= 0 ? e.back_s : NAN, 3) << ", \"retries\": " << e.retries
       << ", \"plans_while_down\": " << e.plans_while_down << ", \"tracker_modes\": [";
    bool f1 = true;
    for (const auto& m : e.tracker_modes) {
      js << (f1 ? "" : ", ") << tn::json::quote(m);
      f1 = false;
    }
    js << "]}";
  }
  js << "]}";
  std::ofstream(out / "summary.json") << js.str() << "\n";
  if (!quiet) {
    std::printf("fly: goal %s, contacts %ld, flight %.1f s (sim), %.1f s wall\n", reached ? "reached" : "NOT reached",
                contacts, flight_s, wall_s());
    std::printf("fly: tracking RMS %.3f m overall, %.3f m in the gaps (%zu samples, max %.3f m)\n", rms, gap_rms, n_gap,
                max_gap);
    std::printf(
        "fly: %zu plans published, %zu failed attempts, %.2f plans/s; median plan %.1f ms (all attempts %.1f ms)\n",
        replans, failures, flight_s > 0 ? replans / flight_s : 0.0, median(tot), median(all_tot));
    std::printf("fly: stage medians [ms]: lqmt %.2f  search %.2f  corridor %.2f  se3 %.2f  r3 %.2f  verify %.2f\n",
                median(lq), median(se), median(co), median(s3), median(r3), median(ve));
    if (wall1)
      std::printf("fly: first plan at sim %.2f s; first scan with returns from wall 1 at sim %.2f s\n", first_plan_s,
                  first_wall_s);
  }
  if (!quiet && !events.empty()) {
    std::printf("fly: faults injected:\n  %-6s %-11s %3s %8s %7s %5s %9s %8s %6s  %s\n", "action", "daemon", "#",
                "t[s]", "v[m/s]", "exit", "restart", "back[s]", "plans", "tracker modes");
    for (const FaultEvent& e : events) {
      std::string modes;
      for (const auto& m : e.tracker_modes) modes += (modes.empty() ? "" : ",") + m;
      std::printf("  %-6s %-11s %3d %8.2f %7.2f %5d %9.2f %8.2f %6zu  %s\n", e.action.c_str(), e.daemon.c_str(),
                  e.index, e.t_s, e.speed_mps, e.exit_code, e.restarted_s, e.back_s >= 0 ? e.back_s - e.t_s : NAN,
                  e.plans_while_down, modes.c_str());
    }
  }
  std::printf("FLY %s\n", js.str().c_str());
  std::fflush(stdout);
  bool daemons_ok = true;
  for (const auto& [n, c] : codes) daemons_ok &= c == 0;
  return reached && contacts == 0 && daemons_ok ? tn::cli::kExitOk : tn::cli::kExitFailed;
}

}  // namespace

TN_COMMAND(fly, "fly a SITL mission with the four daemons over DDS and summarise it", run_fly);
