// `tn plan`: plan from rest to rest on an obstacle cloud or mesh and write the trajectory JSON.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

#include "args.hpp"
#include "command.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/log.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/mapio/pcd.hpp"
#include "tn/planner/planner.hpp"
#include "tn/trajectory/json.hpp"

namespace {

using tn::cli::kExitBadInput;
using tn::cli::kExitFailed;
using tn::cli::kExitOk;

constexpr const char* kUsage =
    "usage: tn plan --map WORLD.(pcd|stl) --start x,y,z --goal x,y,z --out TRAJ.json\n"
    "               [--method mr|han|r3|liu] [--config planner.yaml] [--vehicle vehicle.yaml]\n"
    "               [--plot TRAJ.png] [--quiet]\n"
    "       tn plan --map plan_N.pcd --query plan_N.yaml --out TRAJ.json [options]\n"
    "Plans from rest at --start to rest at --goal (metres, ENU) on the obstacle cloud (PCD) or mesh\n"
    "(STL, sampled every 5 cm) and writes the threadneedle.trajectory/1 JSON. Exit 0: planned and\n"
    "verified; 1: planning failed (the JSON says why); 2: bad input.\n"
    "--query replays an attempt the receding planner wrote with $TN_RECEDING_DUMP=DIR: its map bounds,\n"
    "its full start state (p, v, a, j: a replan starts in motion) and its goal (at rest).\n";

int bad(const std::string& msg) {
  std::fprintf(stderr, "tn plan: %s\n", msg.c_str());
  return kExitBadInput;
}

int run_plan(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::fputs(kUsage, stdout);
      return kExitOk;
    }
  }
  auto args = tn::cli::Args::parse(
      argc, argv, {"map", "start", "goal", "query", "out", "config", "vehicle", "plot", "method"}, {"quiet"});
  if (!args) return bad(args.status().message());
  if (!args->positional().empty()) return bad("unexpected argument '" + args->positional()[0] + "'");
  auto map_path = args->require("map");
  if (!map_path) return bad(map_path.status().message());
  auto out_path = args->require("out");
  if (!out_path) return bad(out_path.status().message());
  // --query: bounds, a full start state and the goal from a receding planner's dump.
  std::optional<tn::traj::State> query_start;
  std::optional<tn::map::Aabb> query_bounds;
  tn::Expected<Eigen::Vector3d> start = tn::Status(tn::ErrorCode::kNotFound, "--start is required");
  tn::Expected<Eigen::Vector3d> goal = tn::Status(tn::ErrorCode::kNotFound, "--goal is required");
  if (args->has("query")) {
    auto q = tn::ConfigNode::load_file(args->get("query"));
    if (!q) return bad(q.status().message());
    tn::traj::State s;
    Eigen::Vector3d g, lo, hi;
    for (const auto& [key, out] : {std::pair<const char*, Eigen::Vector3d*>{"start.p", &s.p},
                                   {"start.v", &s.v},
                                   {"start.a", &s.a},
                                   {"start.j", &s.j},
                                   {"goal", &g},
                                   {"bounds.min", &lo},
                                   {"bounds.max", &hi}}) {
      if (!q->has(key)) return bad(tn::str(args->get("query"), ": no '", key, "'"));
      if (auto st = q->get(key, *out, tn::Range::Closed(-1e5, 1e5), ""); !st.ok()) return bad(st.message());
    }
    std::string reason;
    (void)q->get("reason", reason);
    query_start = s;
    query_bounds = tn::map::Aabb{lo, hi};
    start = s.p;
    goal = g;
  } else {
    start = args->vec3("start");
    if (!start) return bad(start.status().message());
    goal = args->vec3("goal");
    if (!goal) return bad(goal.status().message());
  }

  const std::string vehicle_path = args->get("vehicle", tn::default_vehicle_config_path());
  auto vehicle = tn::load_vehicle_config(vehicle_path);
  if (!vehicle) return bad(vehicle.status().message());
  std::string config_path = args->get("config", tn::find_repo_file("config/planner.yaml"));
  tn::planner::PlannerOptions options;
  if (!config_path.empty()) {
    auto o = tn::planner::load_planner_options(config_path);
    if (!o) return bad(o.status().message());
    options = *o;
  }
  if (args->has("method")) {
    auto m = tn::planner::parse_method(args->get("method"));
    if (!m) return bad("--method: " + m.status().message());
    options.method = *m;
  }

  auto cloud = tn::mapio::load_obstacles(*map_path);
  if (!cloud) return bad(cloud.status().message());
  if (cloud->empty()) return bad(*map_path + ": no obstacle points");
  tn::map::Aabb bounds;
  for (const auto& p : *cloud) bounds.extend(p);
  if (options.bounds_set) bounds = options.bounds;
  if (query_bounds) bounds = *query_bounds;

  tn::Stopwatch map_watch;
  auto maps = tn::map::build_dual_map(*cloud, bounds, *vehicle, options.map);
  if (!maps) return bad(maps.status().message());
  const double map_build_s = map_watch.elapsed_s();

  // Start and goal: inside the map and with the level body clear of every obstacle point.
  const double clear = options.verify.safety_margin_m;
  for (const auto& [name, p] : {std::pair<const char*, Eigen::Vector3d>{"--start", *start}, {"--goal", *goal}}) {
    if (query_start && std::string(name) == "--start") continue;  // a state on a verified plan
    if ((p.array() < bounds.min.array()).any() || (p.array() > bounds.max.array()).any())
      return bad(tn::str(name, " = ", p, " is outside the map bounds ", bounds.min, " .. ", bounds.max, " m"));
    std::vector<std::uint32_t> near;
    maps->points.radius_query(p, vehicle->radius_m + clear, near);
    for (auto idx : near) {
      Eigen::Vector3d d = maps->points.points()[idx] - p;
      d.x() /= vehicle->radius_m + clear;
      d.y() /= vehicle->radius_m + clear;
      d.z() /= vehicle->half_height_m + clear;
      if (d.squaredNorm() <= 1.0)
        return bad(tn::str(name, " = ", p, " is inside an obstacle: the level body touches point ",
                           maps->points.points()[idx]));
    }
  }

  tn::planner::Planner planner(*vehicle, options);
  tn::traj::State s0, s1;
  s0.p = *start;
  if (query_start) s0 = *query_start;
  s1.p = *goal;
  const auto result = planner.plan(*maps, s0, s1);

  tn::traj::PlanRecord rec;
  rec.ok = result.ok;
  rec.reason = result.reason;
  rec.planning_time_s = result.planning_time_s;
  rec.map_build_s = map_build_s;
  rec.timing_s = result.timing_s;
  rec.radius = vehicle->radius_m;
  rec.half_height = vehicle->half_height_m;
  rec.v_max = vehicle->v_max_mps;
  rec.a_max = vehicle->a_max_mps2;
  rec.j_max = vehicle->j_max_mps3;
  rec.method = tn::planner::to_string(options.method);
  if (result.ok) rec.traj = result.traj;
  for (const auto& b : result.blocks) rec.blocks.push_back({b.t_begin, b.t_end, b.seed_directions, b.seed_midpoints});
  if (auto st = tn::traj::write_plan_json(*out_path, rec); !st.ok()) return bad(st.message());

  if (!args->has("quiet")) {
    std::printf("tn plan: %s %s in %.1f ms (map %.1f ms): %zu pieces, %d SE(3), duration %.2f s, length %.2f m\n",
                tn::planner::to_string(options.method), result.ok ? "planned" : "FAILED", 1e3 * result.planning_time_s,
                1e3 * map_build_s, result.traj.size(), result.se3_pieces, result.traj.duration(), result.traj.length());
    if (result.ok)
      std::printf("  %s (stitched sub-problems: %.2f s)\n", result.refined ? "refined" : "NOT refined",
                  result.stitched_duration_s);
    for (const auto& seg : result.segments)
      std::printf("  segment (%.2f %.2f %.2f) -> (%.2f %.2f %.2f): %s %s\n", seg.s.x(), seg.s.y(), seg.s.z(), seg.e.x(),
                  seg.e.y(), seg.e.z(), seg.decision.c_str(), seg.note.c_str());
    if (!result.ok) std::printf("  reason: %s\n", result.reason.c_str());
  }
  if (args->has("plot")) {
    std::string plotted = *out_path;
    if (!result.ok && !result.rejected.empty()) {
      // Show what the verifier rejected (never as the plan: a separate, clearly named file).
      tn::traj::PlanRecord dbg = rec;
      dbg.ok = true;
      dbg.reason = "";
      dbg.traj = result.rejected;
      plotted = *out_path + ".rejected.json";
      if (tn::traj::write_plan_json(plotted, dbg).ok())
        std::fprintf(stderr, "tn plan: the rejected trajectory is in %s (for diagnosis only)\n", plotted.c_str());
    }
    const std::string script = tn::find_repo_file("scripts/plot_traj.py");
    if (script.empty()) {
      std::fprintf(stderr, "tn plan: scripts/plot_traj.py not found; no plot written\n");
    } else {
      const std::string cmd = "/usr/bin/python3 '" + script + "' '" + plotted + "' --map '" + *map_path + "' --out '" +
                              args->get("plot") + "'";
      if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "tn plan: plotting failed (%s)\n", cmd.c_str());
    }
  }
  return result.ok ? kExitOk : kExitFailed;
}

}  // namespace

TN_COMMAND(plan, "plan a trajectory through a world (MR-search, or a baseline)", run_plan);
