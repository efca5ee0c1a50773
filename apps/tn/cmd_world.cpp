// `tn world <maze|forest|office> --out PREFIX ...`: writes a world as PREFIX.stl (exact mesh),
// PREFIX.pcd (surface samples) and PREFIX.yaml (start, goal, bounds, parameters, gaps);
// `--mission-out FILE` also writes a mission to the world's goal, ready for `tn fly --mission FILE`.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>

#include "args.hpp"
#include "command.hpp"
#include "tn/core/config.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/world.hpp"

namespace {

constexpr const char* kHelp =
    "usage: tn world <maze|forest|office> --out PREFIX [options]\n"
    "\n"
    "Writes PREFIX.stl (exact mesh, binary), PREFIX.pcd (surface samples, binary) and PREFIX.yaml\n"
    "(kind, seed, start, goal, bounds, parameters, gaps). Same seed -> same world.\n"
    "\n"
    "  maze     closed corridor y in [-1.5, 1.5], z in [0, 3] crossed by walls, each with one tilted\n"
    "           rectangular gap (narrow side 0.36-0.46 m, long side 0.7-0.9 m, tilt within +-60 deg)\n"
    "  forest   ~160 m channel, 10 m wide, 4 m high, through box pillars and >= 5 walls with gaps\n"
    "  office   the vendored Office mesh (sikang/mpl_ros, Apache-2.0), start (8,13,1.3), goal (28.5,14,1.3)\n"
    "\n"
    "options:\n"
    "  --out PREFIX          output path prefix (required); parent directories are created\n"
    "  --seed N              generator seed, unsigned 64-bit (default 1; maze and forest)\n"
    "  --walls N             number of walls (maze: 1..10, default 5; forest: 5..20, default 5)\n"
    "  --pillars N           maze: pillars per bay between walls (default 0); forest: pillars (default 140)\n"
    "  --wall-spacing M      maze: distance between walls [m] (default 4)\n"
    "  --cloud-spacing M     surface sampling spacing of the PCD [m] (default 0.05; covering radius 0.75x)\n"
    "  --config FILE         YAML with the generator's options (MazeOptions / ForestOptions keys; flags win)\n"
    "  --vehicle FILE        vehicle file to check the gap sizes against (default: config/vehicle.yaml if found)\n"
    "  --mission-out FILE    also write a mission for `tn fly --mission`: one waypoint at the world's\n"
    "                        goal, goal_radius 0.3 m, named <kind><walls>-seed<seed> (maze) or\n"
    "                        <kind>-seed<seed>; parent directories are created\n"
    "  --help                this text\n"
    "\n"
    "exit codes: 0 written, 1 failed (I/O, missing data), 2 bad input\n";

int bad(const std::string& msg) {
  std::fprintf(stderr, "tn world: %s\n", msg.c_str());
  return tn::cli::kExitBadInput;
}
int failed(const tn::Status& st) {
  std::fprintf(stderr, "tn world: %s\n", st.to_string().c_str());
  return tn::cli::kExitFailed;
}

/// The mission `scripts/demo.sh` flies: the world's goal as the one waypoint (the planner sees the
/// mission, never the world file). Numbers as in the world YAML (%.9g).
tn::Status write_mission(const std::string& path, const std::string& name, const Eigen::Vector3d& goal) {
  std::error_code ec;
  if (const auto dir = std::filesystem::path(path).parent_path(); !dir.empty())
    std::filesystem::create_directories(dir, ec);
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return tn::Error(tn::ErrorCode::kIo, path, ": cannot write: ", std::strerror(errno));
  auto z = [](double d) { return d == 0 ? 0.0 : d; };
  std::fprintf(f,
               "# Mission written by `tn world`: fly to the world's goal. World ENU [m].\n"
               "name: %s\nid: 1\ngoal_radius: 0.3\nwaypoints:\n  - {p: [%.9g, %.9g, %.9g]}\n",
               name.c_str(), z(goal.x()), z(goal.y()), z(goal.z()));
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) return tn::Error(tn::ErrorCode::kIo, path, ": write failed");
  return tn::Status::Ok();
}

int run_world(int argc, char** argv) {
  auto args = tn::cli::Args::parse(
      argc, argv,
      {"out", "seed", "walls", "pillars", "wall-spacing", "cloud-spacing", "config", "vehicle", "mission-out"},
      {"help"});
  if (!args) return bad(args.status().message());
  if (args->has("help")) {
    std::fputs(kHelp, stdout);
    return tn::cli::kExitOk;
  }
  const auto& pos = args->positional();
  if (pos.size() != 1) return bad("expected one world kind (maze, forest or office); see `tn world --help`");
  const std::string kind = pos[0];
  if (kind != "maze" && kind != "forest" && kind != "office")
    return bad("unknown world kind '" + kind + "' (expected maze, forest or office)");
  auto out = args->require("out");
  if (!out) return bad(out.status().message());

  std::uint64_t seed = 1;
  if (args->has("seed")) {
    const std::string s = args->get("seed");
    char* end = nullptr;
    errno = 0;
    seed = std::strtoull(s.c_str(), &end, 10);
    if (s.empty() || s[0] == '-' || !end || *end != '\0' || errno == ERANGE)
      return bad("--seed = '" + s + "' is not an unsigned 64-bit integer");
  }
  auto spacing = args->number("cloud-spacing", 0.05);
  if (!spacing) return bad(spacing.status().message());
  if (!(*spacing >= 0.005 && *spacing <= 1.0)) return bad("--cloud-spacing must be in [0.005, 1] m");

  tn::VehicleConfig vehicle;
  {
    std::string vpath = args->get("vehicle");
    if (vpath.empty()) vpath = tn::find_repo_file("config/vehicle.yaml");
    if (!vpath.empty()) {
      auto v = tn::load_vehicle_config(vpath);
      if (!v) return bad(v.status().message());
      vehicle = *v;
    }
  }
  std::optional<tn::ConfigNode> config;
  if (args->has("config")) {
    if (kind == "office") return bad("--config applies to maze and forest only");
    auto c = tn::ConfigNode::load_file(args->get("config"));
    if (!c) return bad(c.status().message());
    config = *c;
  }

  tn::Expected<tn::map::World> world = tn::InvalidArgument("unset");
  if (kind == "maze") {
    tn::map::MazeOptions o;
    if (config) {
      if (auto st = o.load(*config); !st.ok()) return bad(st.message());
      if (auto st = config->finish(); !st.ok()) return bad(st.message());
    }
    auto walls = args->integer("walls", o.walls);
    auto pillars = args->integer("pillars", o.pillars_per_bay);
    auto ws = args->number("wall-spacing", o.wall_spacing_m);
    if (!walls) return bad(walls.status().message());
    if (!pillars) return bad(pillars.status().message());
    if (!ws) return bad(ws.status().message());
    o.walls = *walls;
    o.pillars_per_bay = *pillars;
    o.wall_spacing_m = *ws;
    if (auto st = o.validate(vehicle); !st.ok()) return bad(st.message());
    world = tn::map::make_maze(seed, o);
  } else if (kind == "forest") {
    tn::map::ForestOptions o;
    if (config) {
      if (auto st = o.load(*config); !st.ok()) return bad(st.message());
      if (auto st = config->finish(); !st.ok()) return bad(st.message());
    }
    if (args->has("wall-spacing")) return bad("--wall-spacing applies to maze only");
    auto walls = args->integer("walls", o.walls);
    auto pillars = args->integer("pillars", o.pillars);
    if (!walls) return bad(walls.status().message());
    if (!pillars) return bad(pillars.status().message());
    o.walls = *walls;
    o.pillars = *pillars;
    if (auto st = o.validate(vehicle); !st.ok()) return bad(st.message());
    world = tn::map::make_forest(seed, o);
  } else {
    for (const char* f : {"seed", "walls", "pillars", "wall-spacing"})
      if (args->has(f)) return bad(std::string("--") + f + " does not apply to office");
    world = tn::map::make_office();
  }
  if (!world) {
    if (world.status().code() == tn::ErrorCode::kInvalidArgument) return bad(world.status().message());
    return failed(world.status());
  }
  if (auto st = tn::map::write_world(*world, *out, *spacing); !st.ok()) return failed(st);
  const auto& w = *world;
  if (args->has("mission-out")) {
    std::string name = w.kind;
    if (kind == "maze") name += std::to_string(w.gaps.size());
    if (kind != "office") name += "-seed" + std::to_string(w.seed);
    if (auto st = write_mission(args->get("mission-out"), name, w.goal); !st.ok()) return failed(st);
  }
  std::printf(
      "%s seed %llu: %zu triangles, %zu points, %zu gaps, start (%.3f, %.3f, %.3f), goal (%.3f, %.3f, %.3f) -> "
      "%s.{stl,pcd,yaml}\n",
      w.kind.c_str(), static_cast<unsigned long long>(w.seed), w.mesh.num_triangles(),
      tn::map::count_surface_samples(w.mesh, *spacing), w.gaps.size(), w.start.x(), w.start.y(), w.start.z(),
      w.goal.x(), w.goal.y(), w.goal.z(), out->c_str());
  return tn::cli::kExitOk;
}

}  // namespace

TN_COMMAND(world, "write a generated world (maze, forest, office) as STL + PCD + YAML", run_world);
