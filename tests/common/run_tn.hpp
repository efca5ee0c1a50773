#pragma once
// Runs the built `tn` tool as a user would (through the shell) and keeps its exit code, stdout and
// stderr: the CLI tests' one helper. Needs TN_BINARY_DIR (set by tn_add_gtest) and gtest.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace tn::test {

inline const std::string kTn = std::string(TN_BINARY_DIR) + "/bin/tn";

struct CliRun {
  int code = -1;  ///< exit code; -1 when the process did not exit normally
  std::string out, err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// `tn ARGS` (ARGS as shell words), output captured in files under the test's temp dir, named by
/// this process's pid (ctest runs the CLI test binaries side by side, and TempDir() is shared: one
/// file name for all of them had one test read another's output).
inline CliRun run_tn(const std::string& args) {
  const std::string dir = ::testing::TempDir();
  const std::string tag = std::to_string(::getpid());
  const std::string o = dir + "tn_cli_out_" + tag + ".txt", e = dir + "tn_cli_err_" + tag + ".txt";
  const int st = std::system((kTn + " " + args + " >" + o + " 2>" + e).c_str());
  CliRun r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.out = slurp(o);
  r.err = slurp(e);
  std::remove(o.c_str());
  std::remove(e.c_str());
  return r;
}

}  // namespace tn::test
