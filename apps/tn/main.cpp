// `tn`: the threadneedle tool. `tn <command> [options]`; `tn help` lists the commands.
#include <cstdio>
#include <cstring>

#include "command.hpp"
#include "tn/core/log.hpp"

namespace tn::cli {
std::map<std::string, Command>& registry() {
  static std::map<std::string, Command> r;
  return r;
}
}  // namespace tn::cli

namespace {
void usage(FILE* out) {
  std::fprintf(out, "usage: tn <command> [options]\n\ncommands:\n");
  for (const auto& [name, cmd] : tn::cli::registry()) std::fprintf(out, "  %-10s %s\n", name.c_str(), cmd.summary.c_str());
  std::fprintf(out, "\n`tn <command> --help` describes a command's options.\n");
}
}  // namespace

int main(int argc, char** argv) {
  tn::log::set_name("tn");
  if (argc < 2 || !std::strcmp(argv[1], "help") || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? tn::cli::kExitBadInput : tn::cli::kExitOk;
  }
  auto& reg = tn::cli::registry();
  auto it = reg.find(argv[1]);
  if (it == reg.end()) {
    std::fprintf(stderr, "tn: unknown command '%s' (try `tn help`)\n", argv[1]);
    return tn::cli::kExitBadInput;
  }
  return it->second.run(argc - 1, argv + 1);
}
