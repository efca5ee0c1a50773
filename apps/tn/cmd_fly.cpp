// `tn fly`: one SITL flight of the four daemons (tn-driver, tn-mapper, tn-planner, tn-tracker) as
// real processes over DDS, observed from this process's own participant; writes what happened and
// one machine-readable summary. scripts/demo.sh and the integration test run it. The flight is
// tn::sitl::fly (libs/sitl); this file is its arguments.
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <tuple>

#include "args.hpp"
#include "command.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/world.hpp"
#include "tn/sitl/flight.hpp"

namespace {

namespace fs = std::filesystem;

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

tn::sitl::StopRequest g_stop;
void on_signal(int sig, siginfo_t* info, void*) {
  g_stop.signal = sig;
  g_stop.pid = info ? info->si_pid : 0;
}

/// --world-info, else FILE.yaml next to the mesh if there is one.
tn::Status read_world_info(const tn::cli::Args& args, const std::string& mesh, tn::sitl::FlyOptions& o) {
  std::string path = args.get("world-info");
  if (path.empty()) {
    const fs::path guess = fs::path(mesh).replace_extension(".yaml");
    if (fs::exists(guess)) path = guess.string();
  }
  if (path.empty()) return tn::Status::Ok();
  auto wi = tn::map::load_world_info(path);
  if (!wi) return wi.status();
  o.world = *wi;
  return tn::Status::Ok();
}

/// --world, --mission, --timeout-s, --gap-band, --load, --fault, the world YAML and --start.
tn::Status read_flight(const tn::cli::Args& args, tn::sitl::FlyOptions& o) {
  auto world = args.require("world");
  if (!world) return world.status();
  auto mission = args.require("mission");
  if (!mission) return mission.status();
  if (!fs::exists(*world)) return tn::InvalidArgument("--world '", *world, "' does not exist");
  if (!fs::exists(*mission)) return tn::InvalidArgument("--mission '", *mission, "' does not exist");
  o.world_mesh = *world;
  o.mission_path = *mission;
  auto timeout = args.number("timeout-s", 120.0);
  if (!timeout) return timeout.status();
  auto band = args.number("gap-band", 0.5);
  if (!band) return band.status();
  if (!(*timeout > 0) || !(*band > 0)) return tn::InvalidArgument("--timeout-s and --gap-band must be > 0");
  o.timeout_s = *timeout;
  o.gap_band_m = *band;
  auto load = args.integer("load", 0);
  if (!load) return load.status();
  if (*load < 0 || *load > 64) return tn::InvalidArgument("--load must be in [0, 64]");
  o.load = static_cast<int>(*load);
  if (args.has("fault")) {
    auto f = tn::sitl::parse_fault_schedule(args.get("fault"));
    if (!f) return f.status();
    o.faults = *f;
  }
  TN_RETURN_IF_ERROR(read_world_info(args, o.world_mesh, o));
  if (args.has("start")) {
    auto s = args.vec3("start");
    if (!s) return s.status();
    o.start = *s;
  } else if (o.world) {
    o.start = o.world->start;
  }
  return tn::Status::Ok();
}

/// --bin (the daemons) and the daemon configs (default: config/*.yaml of the repository).
tn::Status read_processes(const tn::cli::Args& args, tn::sitl::FlyOptions& o) {
  std::string bin = args.get("bin");
  if (bin.empty()) bin = fs::read_symlink("/proc/self/exe").parent_path().string();
  for (const char* n : {"tn-driver", "tn-mapper", "tn-planner", "tn-tracker"}) {
    const fs::path p = fs::path(bin) / n;
    if (!fs::exists(p)) return tn::InvalidArgument(n, " not found in ", bin, " (build it or pass --bin)");
    o.executables[n] = p.string();
  }
  tn::sitl::DaemonConfigs& c = o.configs;
  for (auto [flag, rel, path] : {std::tuple{"driver-config", "config/driver.yaml", &c.driver},
                                 {"mapper-config", "config/mapper.yaml", &c.mapper},
                                 {"tracker-config", "config/tracker.yaml", &c.tracker},
                                 {"planner-node-config", "config/planner_node.yaml", &c.planner_node},
                                 {"planner-config", "config/planner.yaml", &c.planner}}) {
    *path = args.get(flag);
    if (path->empty()) *path = tn::find_repo_file(rel);
    if (path->empty())  // not given, and no repository checkout found from here or the binary's directory
      return tn::InvalidArgument("no --", flag, " given and no ", rel, " found (run from a checkout or pass --", flag,
                                 " FILE)");
    if (!fs::exists(*path)) return tn::InvalidArgument("--", flag, ": config file '", *path, "' not found");
  }
  return tn::Status::Ok();
}

/// --domain (default $TN_DDS_DOMAIN, else 100 + pid % 100), exported for the daemons.
tn::Status read_domain(const tn::cli::Args& args, tn::sitl::FlyOptions& o) {
  if (args.has("domain")) {
    auto d = args.integer("domain", 0);
    if (!d) return d.status();
    o.domain_id = static_cast<int>(*d);
  } else if (const char* e = std::getenv("TN_DDS_DOMAIN"); e && *e) {
    o.domain_id = std::atoi(e);
  } else {
    o.domain_id = 100 + static_cast<int>(::getpid() % 100);
  }
  if (o.domain_id < 0 || o.domain_id > 232) return tn::InvalidArgument("--domain must be in [0, 232]");
  ::setenv("TN_DDS_DOMAIN", std::to_string(o.domain_id).c_str(), 1);
  return tn::Status::Ok();
}

/// Everything of FlyOptions from the command line; the output directory is created.
tn::Status read_options(const tn::cli::Args& args, tn::sitl::FlyOptions& o) {
  o.quiet = args.has("quiet");
  TN_RETURN_IF_ERROR(read_flight(args, o));
  TN_RETURN_IF_ERROR(read_processes(args, o));
  TN_RETURN_IF_ERROR(read_domain(args, o));
  o.out_dir = args.get("out", "/tmp/tn-fly");
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) return tn::InvalidArgument("cannot create --out '", o.out_dir.string(), "': ", ec.message());
  o.rate_factor = args.get("rate-factor");
  o.record_path = args.get("record");
  o.tn_executable = fs::read_symlink("/proc/self/exe").string();
  o.stop = &g_stop;
  return tn::Status::Ok();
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
  tn::sitl::FlyOptions options;
  if (const tn::Status st = read_options(*args, options); !st.ok()) return bad(st.message());
  struct sigaction sa {};
  sa.sa_sigaction = on_signal;
  sa.sa_flags = SA_SIGINFO;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  const auto result = tn::sitl::fly(options);
  if (!result) return bad(result.status().message());
  return result->success ? tn::cli::kExitOk : tn::cli::kExitFailed;
}

}  // namespace

TN_COMMAND(fly, "fly a SITL mission with the four daemons over DDS and summarise it", run_fly);
