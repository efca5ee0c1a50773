// `tn`: the threadneedle tool. `tn <command> [options]`; `tn help` lists the commands,
// `tn help CMD` is `tn CMD --help`, `tn --version` prints the version.
#include <cstdio>
#include <cstring>

#include "command.hpp"
#include "tn/core/log.hpp"

#ifndef TN_VERSION
#error "TN_VERSION is set by apps/tn/CMakeLists.txt (the project version)"
#endif

namespace tn::cli {
std::map<std::string, Command>& registry() {
  static std::map<std::string, Command> r;
  return r;
}
}  // namespace tn::cli

namespace {
void usage(FILE* out) {
  std::fprintf(out, "usage: tn <command> [options]\n       tn help <command>\n       tn --version\n\ncommands:\n");
  for (const auto& [name, cmd] : tn::cli::registry()) std::fprintf(out, "  %-10s %s\n", name.c_str(), cmd.summary.c_str());
  std::fprintf(out, "\n`tn help <command>` (= `tn <command> --help`) describes a command's options.\n");
}

bool is(const char* arg, const char* a, const char* b = nullptr) {
  return !std::strcmp(arg, a) || (b != nullptr && !std::strcmp(arg, b));
}

const tn::cli::Command* find(const char* name) {
  auto& reg = tn::cli::registry();
  auto it = reg.find(name);
  if (it == reg.end()) {
    std::fprintf(stderr, "tn: unknown command '%s' (try `tn help`)\n", name);
    return nullptr;
  }
  return &it->second;
}
}  // namespace

int main(int argc, char** argv) {
  tn::log::set_name("tn");
  if (argc >= 2 && is(argv[1], "--version", "-V")) {
    std::printf("tn %s\n", TN_VERSION);
    return tn::cli::kExitOk;
  }
  if (argc >= 3 && is(argv[1], "help")) {  // `tn help CMD` runs `tn CMD --help`
    const tn::cli::Command* cmd = find(argv[2]);
    if (cmd == nullptr) return tn::cli::kExitBadInput;
    char help_flag[] = "--help";
    char* sub_argv[] = {argv[2], help_flag, nullptr};
    return cmd->run(2, sub_argv);
  }
  if (argc < 2 || is(argv[1], "help") || is(argv[1], "--help", "-h")) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? tn::cli::kExitBadInput : tn::cli::kExitOk;
  }
  const tn::cli::Command* cmd = find(argv[1]);
  if (cmd == nullptr) return tn::cli::kExitBadInput;
  return cmd->run(argc - 1, argv + 1);
}
