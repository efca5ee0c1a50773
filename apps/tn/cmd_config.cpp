// `tn config check FILE [--kind K]`: validates any config file with the loader of the program that
// reads it (unknown keys, types, bounds: one line naming file, line and key; exit 2).
// `tn config show KIND [--from FILE]`: every key of a field-listed options struct with its unit,
// default and bounds, as a Markdown table (docs/config.md is this output).
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "args.hpp"
#include "command.hpp"
#include "tn/core/config.hpp"
#include "tn/core/fields.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/world.hpp"
#include "tn/mapper/mapper_node.hpp"
#include "tn/planner/planner.hpp"
#include "tn/planner/planner_daemon.hpp"
#include "tn/planner/receding.hpp"

namespace {

namespace fs = std::filesystem;
using tn::cli::kExitBadInput;
using tn::cli::kExitFailed;
using tn::cli::kExitOk;

constexpr const char* kHelp =
    "usage: tn config check FILE [--kind KIND]     validate a config file\n"
    "       tn config show KIND [--from FILE]      every key: unit, default (or FILE's value), bounds\n"
    "\n"
    "KIND (check guesses it from the file name: planner.yaml, vehicle.yaml, <daemon>.yaml, a file under\n"
    "missions/, a world YAML written by `tn world`):\n"
    "  planner        config/planner.yaml (tn::planner::PlannerOptions)          check, show\n"
    "  planner_node   config/planner_node.yaml (tn::planner::PlannerNodeConfig)  show (check: tn-planner)\n"
    "  mapper         config/mapper.yaml (tn::mapper::MapperNodeOptions)         show (check: tn-mapper)\n"
    "  vehicle        config/vehicle.yaml                                        check\n"
    "  mission        config/missions/*.yaml (as `tn mission check`)             check\n"
    "  world          a world YAML of `tn world`                                 check\n"
    "  tn-driver, tn-mapper, tn-planner (planner_node.yaml), tn-tracker: the daemon's own loader\n"
    "                 (`<daemon> --config FILE --check-config`, found next to this tn)   check\n"
    "exit codes: 0 valid, 1 the check could not run, 2 invalid (one line naming file, line and key)\n";

int bad(const std::string& msg) {
  std::fprintf(stderr, "tn config: %s\n", msg.c_str());
  return kExitBadInput;
}

/// The kind a file's name says, or "" when it says none.
std::string guess_kind(const fs::path& file) {
  const std::string stem = file.stem().string();
  if (stem == "planner") return "planner";
  if (stem == "vehicle") return "vehicle";
  if (stem == "planner_node") return "tn-planner";
  for (const char* d : {"driver", "mapper", "tracker"})
    if (stem == d) return std::string("tn-") + d;
  if (file.parent_path().filename() == "missions") return "mission";
  return "";
}

/// Runs `exe --config file --check-config`; its stderr line is the message.
int check_with_daemon(const std::string& daemon, const std::string& file) {
  const fs::path exe = fs::read_symlink("/proc/self/exe").parent_path() / daemon;
  if (!fs::exists(exe)) {
    std::fprintf(stderr, "tn config: %s not found next to tn (%s): cannot check '%s'\n", daemon.c_str(),
                 exe.parent_path().c_str(), file.c_str());
    return kExitFailed;
  }
  const pid_t pid = ::fork();
  if (pid < 0) return kExitFailed;
  if (pid == 0) {
    const std::string e = exe.string();
    ::execl(e.c_str(), e.c_str(), "--config", file.c_str(), "--check-config", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int st = 0;
  if (::waitpid(pid, &st, 0) != pid || !WIFEXITED(st)) return kExitFailed;
  const int code = WEXITSTATUS(st);
  return code == 0 ? kExitOk : code == 2 ? kExitBadInput : kExitFailed;
}

int run_check(const tn::cli::Args& args) {
  if (args.positional().size() != 2) return bad("give one file: tn config check FILE [--kind KIND]");
  const std::string file = args.positional()[1];
  if (!fs::exists(file)) return bad("'" + file + "' does not exist");
  std::string kind = args.get("kind");
  if (kind.empty()) kind = guess_kind(file);
  if (kind.empty()) {  // a world YAML names its kind and mesh
    auto root = tn::ConfigNode::load_file(file);
    if (root && root->has("kind") && root->has("mesh")) kind = "world";
  }
  if (kind.empty()) return bad("cannot tell what '" + file + "' configures: pass --kind (see `tn help config`)");
  tn::Status st;
  if (kind == "planner") {
    st = tn::planner::load_planner_options(file).status();
  } else if (kind == "vehicle") {
    st = tn::load_vehicle_config(file).status();
  } else if (kind == "mission") {
    st = tn::planner::load_mission(file).status();
  } else if (kind == "world") {
    st = tn::map::load_world_info(file).status();
  } else if (kind == "tn-driver" || kind == "tn-mapper" || kind == "tn-planner" || kind == "tn-tracker") {
    const int code = check_with_daemon(kind, file);
    if (code == kExitOk) std::printf("%s: valid %s config\n", file.c_str(), kind.c_str());
    return code;
  } else {
    return bad("unknown kind '" + kind + "' (see `tn help config`)");
  }
  if (!st.ok()) return bad(st.message());
  std::printf("%s: valid %s config\n", file.c_str(), kind.c_str());
  return kExitOk;
}

/// The rows of a field-listed kind, from its defaults or from `from` (its keys' values; keys
/// outside the list, e.g. `dds`, are not checked here).
tn::Expected<std::vector<tn::fields::Row>> show_rows(const std::string& kind, const std::string& from) {
  if (kind == "planner") {
    if (from.empty()) return tn::fields::document(tn::planner::PlannerOptions{});
    auto o = tn::planner::load_planner_options(from);
    if (!o) return o.status();
    return tn::fields::document(*o);
  }
  std::optional<tn::ConfigNode> root;
  if (!from.empty()) {
    auto r = tn::ConfigNode::load_file(from);
    if (!r) return r.status();
    root = std::move(*r);
  }
  if (kind == "planner_node" || kind == "tn-planner") {
    tn::planner::PlannerNodeConfig o;
    if (root) TN_RETURN_IF_ERROR(o.load(*root));
    return tn::fields::document(o);
  }
  if (kind == "mapper" || kind == "tn-mapper") {
    tn::mapper::MapperNodeOptions o;
    if (root) {
      auto vehicle = tn::load_vehicle_config(tn::default_vehicle_config_path());
      if (!vehicle) return vehicle.status();
      TN_RETURN_IF_ERROR(o.load(*root, *vehicle));
    }
    return tn::fields::document(o);
  }
  return tn::InvalidArgument("`tn config show` knows: planner, planner_node, mapper (not '", kind, "')");
}

int run_show(const tn::cli::Args& args) {
  if (args.positional().size() != 2) return bad("give one kind: tn config show KIND (planner, planner_node, mapper)");
  auto rows = show_rows(args.positional()[1], args.get("from"));
  if (!rows) return bad(rows.status().message());
  std::fputs(tn::fields::to_markdown(*rows).c_str(), stdout);
  return kExitOk;
}

int run_config(int argc, char** argv) {
  auto args = tn::cli::Args::parse(argc, argv, {"kind", "from"}, {"help"});
  if (!args) return bad(args.status().message());
  if (args->has("help") || args->positional().empty()) {
    std::fputs(kHelp, args->has("help") ? stdout : stderr);
    return args->has("help") ? kExitOk : kExitBadInput;
  }
  const std::string sub = args->positional()[0];
  if (sub == "check") return run_check(*args);
  if (sub == "show") return run_show(*args);
  return bad("unknown subcommand '" + sub + "' (check or show)");
}

}  // namespace

TN_COMMAND(config, "check a config file; show every key of an options struct with unit, default, bounds", run_config);
