#pragma once
// Subcommand registry of the `tn` tool. A subcommand file does:
//   static int run_world(int argc, char** argv);   // argv[0] is "world"
//   TN_COMMAND(world, "write a generated world as STL + PCD + YAML", run_world);
// Exit codes for every subcommand: 0 success, 1 the work failed (e.g. planning), 2 bad input.

#include <map>
#include <string>

namespace tn::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitBadInput = 2;

using CommandFn = int (*)(int argc, char** argv);
struct Command {
  std::string summary;
  CommandFn run = nullptr;
};

std::map<std::string, Command>& registry();

struct Registrar {
  Registrar(const char* name, const char* summary, CommandFn fn) { registry()[name] = Command{summary, fn}; }
};

}  // namespace tn::cli

#define TN_COMMAND(name, summary, fn) static ::tn::cli::Registrar tn_cmd_registrar_##name(#name, summary, fn)
