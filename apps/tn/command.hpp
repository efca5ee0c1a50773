#pragma once
// Subcommand registry of the `tn` tool. A subcommand file does:
//   static int run_world(int argc, char** argv);   // argv[0] is "world"
//   TN_COMMAND(world, "write a generated world as STL + PCD + YAML", run_world);
// Exit codes for every subcommand: 0 success, 1 the work failed (e.g. planning), 2 bad input.

#include <cstdio>
#include <map>
#include <string>

#include "tn/core/status.hpp"

namespace tn::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitBadInput = 2;

/// The one error line of a subcommand: "tn <cmd>: <message>" on stderr; returns `code`.
inline int report(const char* cmd, int code, const Status& s) {
  std::fprintf(stderr, "tn %s: %s\n", cmd, s.message().c_str());
  return code;
}

/// A command with subcommands (`tn dds send-trajectory`): without one, `usage` goes to stderr and
/// `code` is 2; with --help / -h, to stdout and `code` is 0. Returns whether it handled argv.
inline bool subcommand_help(int argc, char** argv, void (*usage)(FILE*), int& code) {
  const bool help = argc >= 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h");
  if (argc >= 2 && !help) return false;
  usage(help ? stdout : stderr);
  code = help ? kExitOk : kExitBadInput;
  return true;
}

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
