// `tn bench`: the paper's Table I and Maze figure (Ren, Liang et al., ICRA 2023, Sec. V-A),
// reproduced for MR-search and the baselines in the same run, on the same maps, options and limits.
//
// Worlds are generated in-process (tn::map::make_office / make_forest / make_maze), sampled every
// 5 cm and mapped once per world (the map time is reported apart from t_c). Every plan runs in a
// forked child process that the parent kills at the deadline, so no plan can hang the bench: a
// plan that times out (or crashes) is a failure, as is one whose own planning time exceeds the
// timeout. The parent holds no threads while it forks (the planner's search threads live only in
// the child); the maps are shared copy-on-write.
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "args.hpp"
#include "command.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/json_write.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/map/mesh.hpp"
#include "tn/map/pcd.hpp"
#include "tn/map/world.hpp"
#include "tn/planner/planner.hpp"
#include "tn/trajectory/json.hpp"

namespace {

using tn::cli::kExitBadInput;
using tn::cli::kExitFailed;
using tn::cli::kExitOk;
namespace fs = std::filesystem;

constexpr const char* kUsage =
    "usage: tn bench [--suite office|forest|maze|all] [--repeat N] [--out DIR] [--methods mr,han,r3,liu]\n"
    "                [--timeout-s S] [--config planner.yaml] [--vehicle vehicle.yaml] [--forest-seed K]\n"
    "                [--no-plots] [--quiet]\n"
    "Benchmarks the planning methods (paper Sec. V-A, Table I and the Maze figure) on generated worlds.\n"
    "  office  the vendored Office map, start (8, 13, 1.3) -> goal (28.5, 14, 1.3); --repeat N plans\n"
    "  forest  a 162 m channel of pillars crossed by 5 gapped walls (stand-in for Zhangjiajie); N plans\n"
    "  maze    1..10 walls with one narrow tilted gap each, seeds 100..109, one plan per world\n"
    "Per suite and method (Table I): success (verified) count, t_c median and p90, trajectory length l\n"
    "and execution time t_e, SE(3) pieces, all over verified plans only: a method without one shows\n"
    "'fail', never a time. Speed-ups of MR over each other method are computed only over the queries\n"
    "(world and repeat) both solved, with their count. Writes DIR/summary.csv, DIR/summary.json,\n"
    "DIR/runs.csv, DIR/maze.csv, DIR/speedup.csv and, with scripts/bench_plot.py, DIR/maze.png and\n"
    "DIR/traj_<suite>.png.\n"
    "Defaults: --suite all --repeat 3 --out bench_out --methods mr,han,r3 --timeout-s 60 (per plan);\n"
    "liu (Liu et al.'s lattice search, seconds per plan) only when asked for.\n"
    "Exit 0: the bench ran (plan failures are results); 1: a world, map or output file failed; 2: bad input.\n";

int bad(const std::string& msg) {
  std::fprintf(stderr, "tn bench: %s\n", msg.c_str());
  return kExitBadInput;
}

// ---------------------------------------------------------------------------------------------
// One plan in a child process.

struct Outcome {
  bool ok = false;
  bool timed_out = false;
  std::string reason;
  double planning_time_s = 0;
  std::map<std::string, double> timing_s;
  double length_m = 0, duration_s = 0;
  int se3_pieces = 0;
  tn::traj::Trajectory traj, rejected;
};

bool write_all(int fd, const std::string& s) {
  std::size_t off = 0;
  while (off < s.size()) {
    const ssize_t n = ::write(fd, s.data() + off, s.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    off += static_cast<std::size_t>(n);
  }
  return true;
}

constexpr char kSep = '\x1e';  // between the result record and the rejected trajectory's record

/// Runs one plan in a forked child with a deadline of timeout_s (+ 2 s for start-up and output).
Outcome run_isolated(const tn::map::DualMap& maps, const tn::VehicleConfig& vehicle,
                     const tn::planner::PlannerOptions& options, const tn::traj::State& s0, const tn::traj::State& s1,
                     double timeout_s) {
  Outcome out;
  int fds[2];
  if (::pipe(fds) != 0) {
    out.reason = std::string("bench: pipe: ") + std::strerror(errno);
    return out;
  }
  std::fflush(stdout);
  std::fflush(stderr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    out.reason = std::string("bench: fork: ") + std::strerror(errno);
    return out;
  }
  if (pid == 0) {
    ::close(fds[0]);
    tn::planner::Planner planner(vehicle, options);
    const tn::planner::PlanResult r = planner.plan(maps, s0, s1);
    tn::traj::PlanRecord rec;
    rec.ok = r.ok;
    rec.reason = r.ok ? "" : (r.reason.empty() ? std::string("failed") : r.reason);
    rec.planning_time_s = r.planning_time_s;
    rec.timing_s = r.timing_s;
    rec.radius = vehicle.radius_m;
    rec.half_height = vehicle.half_height_m;
    rec.v_max = vehicle.v_max_mps;
    rec.a_max = vehicle.a_max_mps2;
    rec.j_max = vehicle.j_max_mps3;
    rec.method = tn::planner::to_string(options.method);
    if (r.ok) rec.traj = r.traj;
    std::string msg = tn::traj::to_json(rec);
    if (!r.ok && !r.rejected.empty()) {
      tn::traj::PlanRecord dbg = rec;
      dbg.ok = true;
      dbg.reason.clear();
      dbg.traj = r.rejected;
      msg += kSep;
      msg += tn::traj::to_json(dbg);
    }
    const bool written = write_all(fds[1], msg);
    ::close(fds[1]);
    ::_exit(written ? 0 : 3);
  }
  ::close(fds[1]);
  std::string msg;
  tn::Stopwatch watch;
  const double deadline = timeout_s + 2.0;
  bool eof = false;
  char buf[1 << 16];
  while (!eof) {
    const double left = deadline - watch.elapsed_s();
    if (left <= 0) break;
    pollfd p{fds[0], POLLIN, 0};
    const int pr = ::poll(&p, 1, static_cast<int>(std::ceil(left * 1e3)));
    if (pr < 0 && errno == EINTR) continue;
    if (pr <= 0) break;
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      eof = true;
    } else {
      msg.append(buf, static_cast<std::size_t>(n));
    }
  }
  ::close(fds[0]);
  int status = 0;
  if (!eof) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
    out.timed_out = true;
    out.planning_time_s = timeout_s;
    out.reason = tn::str("timeout: no result within ", timeout_s, " s (the plan was killed)");
    return out;
  }
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    out.reason = WIFSIGNALED(status) ? tn::str("the plan crashed (signal ", WTERMSIG(status), ")")
                                     : tn::str("the plan's process exited with ", WEXITSTATUS(status));
    return out;
  }
  const std::size_t sep = msg.find(kSep);
  auto rec = tn::traj::parse_plan_json(msg.substr(0, sep), "plan result");
  if (!rec) {
    out.reason = "bench: " + rec.status().message();
    return out;
  }
  out.ok = rec->ok;
  out.reason = rec->reason;
  out.planning_time_s = rec->planning_time_s;
  out.timing_s = rec->timing_s;
  if (rec->ok) {
    out.traj = std::move(rec->traj);
    out.length_m = out.traj.length();
    out.duration_s = out.traj.duration();
    for (const auto& piece : out.traj.pieces()) out.se3_pieces += piece.kind == tn::traj::PieceKind::kSE3 ? 1 : 0;
  }
  if (sep != std::string::npos) {
    auto dbg = tn::traj::parse_plan_json(msg.substr(sep + 1), "rejected trajectory");
    if (dbg) out.rejected = std::move(dbg->traj);
  }
  if (out.ok && out.planning_time_s > timeout_s) {
    out.ok = false;
    out.timed_out = true;
    out.reason = tn::str("timeout: planning took ", out.planning_time_s, " s > ", timeout_s, " s");
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Records and statistics.

struct Run {
  std::string suite, case_name, method;
  int walls = 0;
  std::uint64_t seed = 0;
  int repeat = 0;
  double map_build_s = 0;
  Outcome o;
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(std::floor(pos));
  const std::size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (v[j] - v[i]) * (pos - static_cast<double>(i));
}

/// Every statistic but fail_tc_median is over verified plans only (NaN when there is none): a
/// failure is counted as a failure, never as a planning time.
struct Summary {
  std::string suite, method;
  int runs = 0, success = 0, timeouts = 0;
  double tc_median = 0, tc_p90 = 0;
  double fail_tc_median = 0;  ///< Time spent on the failed plans (timeouts: the timeout) [s].
  double length = 0, duration = 0, se3_pieces = 0, map_build = 0;
};

Summary summarise(const std::vector<const Run*>& runs) {
  Summary s;
  std::vector<double> tc_fail, tc_ok, len, dur, se3, map;
  std::set<std::string> cases;
  for (const Run* r : runs) {
    s.suite = r->suite;
    s.method = r->method;
    ++s.runs;
    if (r->o.timed_out) ++s.timeouts;
    if (cases.insert(r->case_name).second) map.push_back(r->map_build_s);
    if (!r->o.ok) {
      tc_fail.push_back(r->o.planning_time_s);
      continue;
    }
    ++s.success;
    tc_ok.push_back(r->o.planning_time_s);
    len.push_back(r->o.length_m);
    dur.push_back(r->o.duration_s);
    se3.push_back(r->o.se3_pieces);
  }
  s.tc_median = quantile(tc_ok, 0.5);
  s.tc_p90 = quantile(tc_ok, 0.9);
  s.fail_tc_median = quantile(tc_fail, 0.5);
  s.length = quantile(len, 0.5);
  s.duration = quantile(dur, 0.5);
  s.se3_pieces = quantile(se3, 0.5);
  s.map_build = quantile(map, 0.5);
  return s;
}

std::string num(double v, int prec = 6) {
  if (!std::isfinite(v)) return "";
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", prec, v);
  return b;
}
std::string jnum(double v) { return std::isfinite(v) ? num(v, 9) : "null"; }
std::string jstr(const std::string& s) { return tn::json::quote(s); }
std::string csv_str(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"') o += '"';
    o += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return o + "\"";
}

const char* kStages[] = {"lqmt", "search", "line_seed", "corridor", "shortcut", "se3", "r3", "refine", "verify"};

bool write_file(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << text;
  f.close();
  return static_cast<bool>(f);
}

std::string ms(double s) { return std::isfinite(s) ? tn::str(num(1e3 * s, 4)) : "-"; }

/// MR-search's speed-up over another method on one suite (or one maze gap count), computed only
/// over the queries (world and repeat) that both solved.
struct Speedup {
  std::string suite, method;
  int gaps = 0;                                          ///< Maze: the number of gaps; 0: the whole suite.
  int queries = 0;                                       ///< Queries MR-search and the method both ran.
  int common = 0;                                        ///< ... of which both solved.
  double mr_tc = std::nan(""), other_tc = std::nan("");  ///< t_c medians over the common queries [s].
  double ratio() const { return other_tc / mr_tc; }
};

Speedup speedup(const std::vector<Run>& runs, const std::string& suite, int gaps, const std::string& method) {
  Speedup u;
  u.suite = suite;
  u.method = method;
  u.gaps = gaps;
  std::map<std::pair<std::string, int>, const Run*> mr;
  for (const Run& r : runs)
    if (r.suite == suite && (gaps == 0 || r.walls == gaps) && r.method == "mr") mr[{r.case_name, r.repeat}] = &r;
  std::vector<double> a, b;
  for (const Run& r : runs) {
    if (r.suite != suite || (gaps != 0 && r.walls != gaps) || r.method != method) continue;
    auto it = mr.find({r.case_name, r.repeat});
    if (it == mr.end()) continue;
    ++u.queries;
    if (!r.o.ok || !it->second->o.ok) continue;
    ++u.common;
    a.push_back(it->second->o.planning_time_s);
    b.push_back(r.o.planning_time_s);
  }
  u.mr_tc = quantile(a, 0.5);
  u.other_tc = quantile(b, 0.5);
  return u;
}

/// "3.2x" (mr faster), "0.5x (method faster)", or "none in common".
std::string speedup_text(const Speedup& u) {
  if (u.common == 0) return "none in common";
  const double r = u.ratio();
  return num(r, 3) + "x" + (r < 1.0 ? " (" + u.method + " faster)" : "");
}

// ---------------------------------------------------------------------------------------------

struct Case {
  std::string suite, name;
  int walls = 0;
  std::uint64_t seed = 0;
  bool picture = false;  // the suite's trajectory picture is drawn from this case
};

int run_bench(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::fputs(kUsage, stdout);
      return kExitOk;
    }
  }
  // Hidden, for the smoke test: --maze-walls W (gaps 1..W), --maze-seeds K (seeds 100..100+K-1).
  auto args = tn::cli::Args::parse(argc, argv,
                                   {"suite", "repeat", "out", "methods", "timeout-s", "config", "vehicle",
                                    "forest-seed", "maze-walls", "maze-seeds"},
                                   {"no-plots", "quiet"});
  if (!args) return bad(args.status().message());
  if (!args->positional().empty()) return bad("unexpected argument '" + args->positional()[0] + "'");
  const std::string suite = args->get("suite", "all");
  if (suite != "office" && suite != "forest" && suite != "maze" && suite != "all")
    return bad("--suite '" + suite + "' is not one of office, forest, maze, all");
  auto repeat = args->integer("repeat", 3);
  if (!repeat) return bad(repeat.status().message());
  if (*repeat < 1 || *repeat > 1000) return bad(tn::str("--repeat ", *repeat, " is outside [1, 1000]"));
  auto timeout = args->number("timeout-s", 60.0);
  if (!timeout) return bad(timeout.status().message());
  if (!(*timeout > 0 && *timeout <= 3600)) return bad(tn::str("--timeout-s ", *timeout, " is outside (0, 3600]"));
  auto maze_walls = args->integer("maze-walls", 10);
  if (!maze_walls) return bad(maze_walls.status().message());
  if (*maze_walls < 1 || *maze_walls > 10) return bad(tn::str("--maze-walls ", *maze_walls, " is outside [1, 10]"));
  auto maze_seeds = args->integer("maze-seeds", 10);
  if (!maze_seeds) return bad(maze_seeds.status().message());
  if (*maze_seeds < 1 || *maze_seeds > 100) return bad(tn::str("--maze-seeds ", *maze_seeds, " is outside [1, 100]"));
  auto forest_seed = args->integer("forest-seed", 1);
  if (!forest_seed) return bad(forest_seed.status().message());
  if (*forest_seed < 0) return bad(tn::str("--forest-seed ", *forest_seed, " is negative"));

  std::vector<tn::planner::Method> methods;
  {
    std::stringstream ss(args->get("methods", "mr,han,r3"));
    std::string item;
    while (std::getline(ss, item, ',')) {
      auto m = tn::planner::parse_method(item);
      if (!m) return bad("--methods: " + m.status().message());
      if (std::find(methods.begin(), methods.end(), *m) != methods.end()) return bad("--methods: '" + item + "' twice");
      methods.push_back(*m);
    }
    if (methods.empty()) return bad("--methods: empty list");
  }
  const std::string vehicle_path = args->get("vehicle", tn::default_vehicle_config_path());
  auto vehicle = tn::load_vehicle_config(vehicle_path);
  if (!vehicle) return bad(vehicle.status().message());
  tn::planner::PlannerOptions options;
  const std::string config_path = args->get("config", tn::find_repo_file("config/planner.yaml"));
  if (!config_path.empty()) {
    auto o = tn::planner::load_planner_options(config_path);
    if (!o) return bad(o.status().message());
    options = *o;
  }
  options.timeout_s = *timeout;
  const fs::path out_dir = args->get("out", "bench_out");
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec || !fs::is_directory(out_dir)) return bad("--out " + out_dir.string() + ": cannot create the directory");
  const bool quiet = args->has("quiet");

  std::vector<Case> cases;
  if (suite == "office" || suite == "all") cases.push_back({"office", "office", 0, 0, true});
  if (suite == "forest" || suite == "all")
    cases.push_back({"forest", tn::str("forest_s", *forest_seed), 0, static_cast<std::uint64_t>(*forest_seed), true});
  if (suite == "maze" || suite == "all") {
    for (int w = 1; w <= *maze_walls; ++w)
      for (int k = 0; k < *maze_seeds; ++k)
        cases.push_back({"maze", tn::str("maze_w", w, "_s", 100 + k), w, static_cast<std::uint64_t>(100 + k),
                         w == *maze_walls && k == 0});
  }
  int total_plans = 0;
  for (const Case& c : cases) total_plans += (c.suite == "maze" ? 1 : *repeat) * static_cast<int>(methods.size());

  std::printf("tn bench: %zu world(s), %zu method(s), %d plan(s), timeout %g s per plan, results in %s\n", cases.size(),
              methods.size(), total_plans, *timeout, out_dir.string().c_str());
  std::vector<Run> runs;
  runs.reserve(static_cast<std::size_t>(total_plans));
  tn::Stopwatch bench_watch;
  int done = 0;
  for (const Case& c : cases) {
    tn::Expected<tn::map::World> world = tn::Status(tn::ErrorCode::kInternal, "no world");
    if (c.suite == "office") {
      world = tn::map::make_office();
    } else if (c.suite == "forest") {
      world = tn::map::make_forest(c.seed);
    } else {
      tn::map::MazeOptions mo;
      mo.walls = c.walls;
      world = tn::map::make_maze(c.seed, mo);
    }
    if (!world) {
      std::fprintf(stderr, "tn bench: %s: %s\n", c.name.c_str(), world.status().message().c_str());
      return kExitFailed;
    }
    tn::Stopwatch map_watch;
    tn::map::PointCloud cloud = tn::map::sample_surface(world->mesh, 0.05);
    const std::size_t npoints = cloud.size();
    auto maps = tn::map::build_dual_map(std::move(cloud), world->bounds, *vehicle, options.map);
    if (!maps) {
      std::fprintf(stderr, "tn bench: %s: map: %s\n", c.name.c_str(), maps.status().message().c_str());
      return kExitFailed;
    }
    const double map_s = map_watch.elapsed_s();
    if (!quiet)
      std::printf("  %s: %zu points, maps in %.0f ms (sampling included; dual map %.0f ms)\n", c.name.c_str(), npoints,
                  1e3 * map_s, 1e3 * maps->build_time_s);
    if (c.picture) {
      // A lighter cloud for the picture (10 cm samples).
      if (auto st = tn::map::save_pcd((out_dir / ("world_" + c.suite + ".pcd")).string(),
                                      tn::map::sample_surface(world->mesh, 0.10));
          !st.ok())
        std::fprintf(stderr, "tn bench: %s\n", st.message().c_str());
    }
    tn::traj::State s0, s1;
    s0.p = world->start;
    s1.p = world->goal;
    const int reps = c.suite == "maze" ? 1 : *repeat;
    for (tn::planner::Method m : methods) {
      tn::planner::PlannerOptions o = options;
      o.method = m;
      for (int rep = 0; rep < reps; ++rep) {
        Run r;
        r.suite = c.suite;
        r.case_name = c.name;
        r.method = tn::planner::to_string(m);
        r.walls = c.walls;
        r.seed = c.seed;
        r.repeat = rep;
        r.map_build_s = maps->build_time_s;
        r.o = run_isolated(*maps, *vehicle, o, s0, s1, *timeout);
        ++done;
        std::string line = tn::str("[", done, "/", total_plans, "] ", c.name, " ", r.method);
        if (reps > 1) line += tn::str(" #", rep + 1);
        if (r.o.ok) {
          line += tn::str(": ok ", ms(r.o.planning_time_s), " ms, l ", num(r.o.length_m, 4), " m, t_e ",
                          num(r.o.duration_s, 4), " s, ", r.o.se3_pieces, " SE(3) pieces");
        } else {
          std::string why = r.o.reason.substr(0, 160);
          line += tn::str(": FAILED after ", ms(r.o.planning_time_s), " ms: ", why);
        }
        std::printf("%s\n", line.c_str());
        std::fflush(stdout);
        if (c.picture && rep == 0) {
          tn::traj::PlanRecord rec;
          rec.ok = r.o.ok;
          rec.reason = r.o.reason;
          rec.planning_time_s = r.o.planning_time_s;
          rec.map_build_s = r.map_build_s;
          rec.timing_s = r.o.timing_s;
          rec.radius = vehicle->radius_m;
          rec.half_height = vehicle->half_height_m;
          rec.v_max = vehicle->v_max_mps;
          rec.a_max = vehicle->a_max_mps2;
          rec.j_max = vehicle->j_max_mps3;
          rec.method = r.method;
          rec.traj = r.o.traj;
          const std::string base = (out_dir / ("traj_" + c.suite + "_" + r.method)).string();
          (void)tn::traj::write_plan_json(base + ".json", rec);
          std::error_code rm;
          fs::remove(base + ".rejected.json", rm);
          if (!r.o.ok && !r.o.rejected.empty()) {
            rec.ok = true;
            rec.reason.clear();
            rec.traj = r.o.rejected;
            (void)tn::traj::write_plan_json(base + ".rejected.json", rec);
          }
        }
        r.o.traj = tn::traj::Trajectory();
        r.o.rejected = tn::traj::Trajectory();
        runs.push_back(std::move(r));
      }
    }
  }

  // --- summaries
  std::vector<std::string> suites;
  for (const Case& c : cases)
    if (std::find(suites.begin(), suites.end(), c.suite) == suites.end()) suites.push_back(c.suite);
  std::vector<Summary> summaries;
  for (const auto& s : suites) {
    for (auto m : methods) {
      std::vector<const Run*> sel;
      for (const Run& r : runs)
        if (r.suite == s && r.method == tn::planner::to_string(m)) sel.push_back(&r);
      summaries.push_back(summarise(sel));
    }
  }
  struct MazeRow {
    int gaps;
    Summary s;
  };
  std::vector<MazeRow> maze_rows;
  for (int w = 1; w <= *maze_walls; ++w) {
    for (auto m : methods) {
      std::vector<const Run*> sel;
      for (const Run& r : runs)
        if (r.suite == "maze" && r.walls == w && r.method == tn::planner::to_string(m)) sel.push_back(&r);
      if (!sel.empty()) maze_rows.push_back({w, summarise(sel)});
    }
  }

  // --- speed-ups: MR over each other method, only over the queries both solved
  std::vector<Speedup> speedups;
  if (std::find(methods.begin(), methods.end(), tn::planner::Method::kMr) != methods.end()) {
    for (const auto& suite_name : suites) {
      std::vector<int> groups{0};  // 0: the whole suite; maze: also per number of gaps
      if (suite_name == "maze")
        for (int w = 1; w <= *maze_walls; ++w) groups.push_back(w);
      for (auto m : methods) {
        if (m == tn::planner::Method::kMr) continue;
        for (int g : groups) speedups.push_back(speedup(runs, suite_name, g, tn::planner::to_string(m)));
      }
    }
  }

  // --- table
  std::printf("\nTable I (success: verified plans; t_c, l, t_e, SE(3) pieces: over verified plans only)\n");
  std::printf("%-7s %-6s %9s %12s %12s %9s %8s %5s %9s\n", "suite", "method", "success", "t_c med ms", "t_c p90 ms",
              "l m", "t_e s", "SE3", "map ms");
  for (const Summary& s : summaries) {
    const bool any = s.success > 0;
    std::printf("%-7s %-6s %4d/%-4d %12s %12s %9s %8s %5s %9s\n", s.suite.c_str(), s.method.c_str(), s.success, s.runs,
                any ? ms(s.tc_median).c_str() : "fail", any ? ms(s.tc_p90).c_str() : "fail",
                any ? num(s.length, 4).c_str() : "-", any ? num(s.duration, 4).c_str() : "-",
                any ? num(s.se3_pieces, 3).c_str() : "-", ms(s.map_build).c_str());
  }
  if (!speedups.empty()) {
    std::printf("\nSpeed-up of mr over each method, over the queries both solved (t_c medians on those)\n");
    std::printf("%-7s %-5s %-6s %9s %12s %12s %10s\n", "suite", "gaps", "method", "common", "mr ms", "method ms",
                "speed-up");
    for (const Speedup& u : speedups) {
      if (u.gaps != 0) continue;
      std::printf("%-7s %-5s %-6s %4d/%-4d %12s %12s %10s\n", u.suite.c_str(), "all", u.method.c_str(), u.common,
                  u.queries, u.common ? ms(u.mr_tc).c_str() : "-", u.common ? ms(u.other_tc).c_str() : "-",
                  speedup_text(u).c_str());
    }
  }
  if (!maze_rows.empty()) {
    std::printf("\nMaze: success count and t_c median (verified plans) per number of gaps\n%-5s", "gaps");
    for (auto m : methods) std::printf(" %18s", tn::planner::to_string(m));
    for (auto m : methods)
      if (m != tn::planner::Method::kMr && !speedups.empty())
        std::printf(" %-24s", (std::string("mr vs ") + tn::planner::to_string(m)).c_str());
    std::printf("\n");
    for (int w = 1; w <= *maze_walls; ++w) {
      std::printf("%-5d", w);
      for (auto m : methods) {
        for (const MazeRow& row : maze_rows) {
          if (row.gaps == w && row.s.method == tn::planner::to_string(m))
            std::printf(" %4d/%-3d %9s", row.s.success, row.s.runs,
                        row.s.success ? (ms(row.s.tc_median) + " ms").c_str() : "fail");
        }
      }
      for (const Speedup& u : speedups)
        if (u.suite == "maze" && u.gaps == w)
          std::printf(" %-24s", (tn::str("n=", u.common, " ") + speedup_text(u)).c_str());
      std::printf("\n");
    }
  }

  // --- files
  std::ostringstream sc, js, rc, mc, uc;
  uc << "suite,gaps,method,queries,common,mr_tc_median_s,method_tc_median_s,speedup\n";
  for (const Speedup& u : speedups)
    uc << u.suite << ',' << u.gaps << ',' << u.method << ',' << u.queries << ',' << u.common << ',' << num(u.mr_tc, 9)
       << ',' << num(u.other_tc, 9) << ',' << (u.common ? num(u.ratio(), 9) : "") << '\n';
  sc << "suite,method,runs,success,timeouts,tc_median_s,tc_p90_s,fail_tc_median_s,length_m,duration_s,se3_pieces,"
        "map_build_s\n";
  for (const Summary& s : summaries)
    sc << s.suite << ',' << s.method << ',' << s.runs << ',' << s.success << ',' << s.timeouts << ','
       << num(s.tc_median, 9) << ',' << num(s.tc_p90, 9) << ',' << num(s.fail_tc_median, 9) << ',' << num(s.length, 9)
       << ',' << num(s.duration, 9) << ',' << num(s.se3_pieces, 9) << ',' << num(s.map_build, 9) << '\n';
  mc << "gaps,method,runs,success,timeouts,tc_median_s,tc_p90_s,fail_tc_median_s\n";
  for (const MazeRow& row : maze_rows)
    mc << row.gaps << ',' << row.s.method << ',' << row.s.runs << ',' << row.s.success << ',' << row.s.timeouts << ','
       << num(row.s.tc_median, 9) << ',' << num(row.s.tc_p90, 9) << ',' << num(row.s.fail_tc_median, 9) << '\n';
  rc << "suite,case,walls,seed,method,repeat,ok,timeout,planning_time_s";
  for (const char* k : kStages) rc << ",t_" << k << "_s";
  rc << ",length_m,duration_s,se3_pieces,map_build_s,reason\n";
  for (const Run& r : runs) {
    rc << r.suite << ',' << r.case_name << ',' << r.walls << ',' << r.seed << ',' << r.method << ',' << r.repeat << ','
       << (r.o.ok ? 1 : 0) << ',' << (r.o.timed_out ? 1 : 0) << ',' << num(r.o.planning_time_s, 9);
    for (const char* k : kStages) {
      auto it = r.o.timing_s.find(k);
      rc << ',' << num(it == r.o.timing_s.end() ? 0.0 : it->second, 9);
    }
    rc << ',' << (r.o.ok ? num(r.o.length_m, 9) : "") << ',' << (r.o.ok ? num(r.o.duration_s, 9) : "") << ','
       << (r.o.ok ? std::to_string(r.o.se3_pieces) : "") << ',' << num(r.map_build_s, 9) << ',' << csv_str(r.o.reason)
       << '\n';
  }
  auto summary_json = [](const Summary& s) {
    return tn::str("{\"suite\": ", jstr(s.suite), ", \"method\": ", jstr(s.method), ", \"runs\": ", s.runs,
                   ", \"success\": ", s.success, ", \"timeouts\": ", s.timeouts,
                   ", \"tc_median_s\": ", jnum(s.tc_median), ", \"tc_p90_s\": ", jnum(s.tc_p90),
                   ", \"fail_tc_median_s\": ", jnum(s.fail_tc_median), ", \"length_m\": ", jnum(s.length),
                   ", \"duration_s\": ", jnum(s.duration), ", \"se3_pieces\": ", jnum(s.se3_pieces),
                   ", \"map_build_s\": ", jnum(s.map_build), "}");
  };
  js << "{\n  \"format\": \"threadneedle.bench/1\",\n  \"timeout_s\": " << jnum(*timeout)
     << ",\n  \"repeat\": " << *repeat << ",\n  \"wall_time_s\": " << jnum(bench_watch.elapsed_s())
     << ",\n  \"methods\": [";
  for (std::size_t i = 0; i < methods.size(); ++i) js << (i ? ", " : "") << jstr(tn::planner::to_string(methods[i]));
  js << "],\n  \"suites\": [";
  for (std::size_t i = 0; i < suites.size(); ++i) js << (i ? ", " : "") << jstr(suites[i]);
  js << "],\n  \"summary\": [\n";
  for (std::size_t i = 0; i < summaries.size(); ++i)
    js << "    " << summary_json(summaries[i]) << (i + 1 < summaries.size() ? ",\n" : "\n");
  js << "  ],\n  \"maze\": [\n";
  for (std::size_t i = 0; i < maze_rows.size(); ++i) {
    std::string sj = summary_json(maze_rows[i].s);
    js << "    {\"gaps\": " << maze_rows[i].gaps << ", " << sj.substr(1) << (i + 1 < maze_rows.size() ? ",\n" : "\n");
  }
  js << "  ],\n  \"speedups\": [\n";
  for (std::size_t i = 0; i < speedups.size(); ++i) {
    const Speedup& u = speedups[i];
    js << "    {\"suite\": " << jstr(u.suite) << ", \"gaps\": " << u.gaps << ", \"method\": " << jstr(u.method)
       << ", \"queries\": " << u.queries << ", \"common\": " << u.common << ", \"mr_tc_median_s\": " << jnum(u.mr_tc)
       << ", \"method_tc_median_s\": " << jnum(u.other_tc) << ", \"speedup\": " << (u.common ? jnum(u.ratio()) : "null")
       << "}" << (i + 1 < speedups.size() ? ",\n" : "\n");
  }
  js << "  ],\n  \"runs\": [\n";
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const Run& r = runs[i];
    js << "    {\"suite\": " << jstr(r.suite) << ", \"case\": " << jstr(r.case_name) << ", \"walls\": " << r.walls
       << ", \"seed\": " << r.seed << ", \"method\": " << jstr(r.method) << ", \"repeat\": " << r.repeat
       << ", \"ok\": " << (r.o.ok ? "true" : "false") << ", \"timeout\": " << (r.o.timed_out ? "true" : "false")
       << ", \"planning_time_s\": " << jnum(r.o.planning_time_s) << ", \"timing_s\": {";
    bool first = true;
    for (const auto& [k, v] : r.o.timing_s) {
      js << (first ? "" : ", ") << jstr(k) << ": " << jnum(v);
      first = false;
    }
    js << "}, \"length_m\": " << (r.o.ok ? jnum(r.o.length_m) : "null")
       << ", \"duration_s\": " << (r.o.ok ? jnum(r.o.duration_s) : "null") << ", \"se3_pieces\": " << r.o.se3_pieces
       << ", \"map_build_s\": " << jnum(r.map_build_s) << ", \"reason\": " << jstr(r.o.reason) << "}"
       << (i + 1 < runs.size() ? ",\n" : "\n");
  }
  js << "  ]\n}\n";
  bool files_ok = write_file(out_dir / "summary.csv", sc.str()) && write_file(out_dir / "summary.json", js.str()) &&
                  write_file(out_dir / "runs.csv", rc.str()) && write_file(out_dir / "speedup.csv", uc.str());
  if (!maze_rows.empty()) files_ok = files_ok && write_file(out_dir / "maze.csv", mc.str());
  if (!files_ok) {
    std::fprintf(stderr, "tn bench: cannot write the results to %s\n", out_dir.string().c_str());
    return kExitFailed;
  }
  std::printf("\nwrote %s/{summary.csv,summary.json,runs.csv,speedup.csv%s} in %.1f s\n", out_dir.string().c_str(),
              maze_rows.empty() ? "" : ",maze.csv", bench_watch.elapsed_s());

  if (!args->has("no-plots")) {
    const std::string script = tn::find_repo_file("scripts/bench_plot.py");
    if (script.empty()) {
      std::fprintf(stderr, "tn bench: scripts/bench_plot.py not found; no figures written\n");
    } else {
      const std::string cmd = "/usr/bin/python3 '" + script + "' '" + out_dir.string() + "'";
      if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "tn bench: plotting failed (%s)\n", cmd.c_str());
    }
  }
  return kExitOk;
}

}  // namespace

TN_COMMAND(bench, "benchmark MR-search against the baselines (Table I, Maze figure)", run_bench);
