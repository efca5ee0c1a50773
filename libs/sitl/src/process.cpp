#include "tn/sitl/process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

extern char** environ;

namespace tn::sitl {
namespace {

constexpr const char kParticipantIdVar[] = "TN_DDS_PARTICIPANT_ID=";

/// The parent's environment with $TN_DDS_PARTICIPANT_ID replaced as `participant_id` says.
std::vector<std::string> child_environment(int participant_id) {
  std::vector<std::string> env;
  const std::size_t n = std::strlen(kParticipantIdVar);
  for (char** e = environ; *e; ++e)
    if (participant_id == ProcessOptions::kInheritParticipantId || std::strncmp(*e, kParticipantIdVar, n) != 0)
      env.emplace_back(*e);
  if (participant_id >= 0) env.push_back(kParticipantIdVar + std::to_string(participant_id));
  return env;
}

}  // namespace

Process::Process(std::vector<std::string> args, ProcessOptions options)
    : args_(std::move(args)), options_(std::move(options)) {
  if (options_.name.empty() && !args_.empty()) options_.name = std::filesystem::path(args_[0]).filename().string();
  spawn();
}

namespace {
ProcessOptions separate_outputs(const std::string& out_path, const std::string& err_path) {
  ProcessOptions o;
  o.stdout_path = out_path;
  o.stderr_path = err_path;
  return o;
}
}  // namespace

Process::Process(const std::vector<std::string>& args, const std::string& out_path, const std::string& err_path)
    : Process(args, separate_outputs(out_path, err_path)) {}

Process::~Process() {
  if (pid_ <= 0 || poll()) return;
  if (options_.destroy_grace_s > 0) {
    stop(options_.destroy_grace_s);
    return;
  }
  ::kill(pid_, SIGKILL);
  wait(1e9);
}

std::optional<int> Process::poll() {
  if (!exit_code_ && pid_ > 0) {
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) exit_code_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  return exit_code_;
}

std::optional<int> Process::wait(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!poll() && pid_ > 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return exit_code_;
}

void Process::signal(int sig) {
  if (pid_ > 0 && !poll()) ::kill(pid_, sig);
}

int Process::stop(double grace_s) {
  if (pid_ <= 0) return -1;
  if (poll()) return *exit_code_;
  ::kill(pid_, SIGTERM);
  if (wait(grace_s)) return *exit_code_;
  ::kill(pid_, SIGKILL);
  int st = 0;
  ::waitpid(pid_, &st, 0);
  exit_code_ = 128 + SIGKILL;
  return *exit_code_;
}

bool Process::restart(int participant_id) {
  if (pid_ > 0 && !poll()) return false;
  {
    std::ofstream log(options_.stdout_path, std::ios::app);
    log << "=== tn fly: restarting " << options_.name << " (start " << pids_.size() + 1 << ") ===\n";
  }
  exit_code_.reset();
  options_.participant_id = participant_id;
  options_.append = true;
  spawn();
  return started();
}

std::string Process::slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void Process::spawn() {
  std::vector<char*> argv;
  for (const auto& a : args_) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const int mode = O_WRONLY | O_CREAT | (options_.append ? O_APPEND : O_TRUNC);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, options_.stdout_path.c_str(), mode, 0644);
  if (options_.stderr_path.empty())
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
  else
    posix_spawn_file_actions_addopen(&fa, 2, options_.stderr_path.c_str(), mode, 0644);
  std::vector<std::string> env = child_environment(options_.participant_id);
  std::vector<char*> envp;
  for (auto& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  pid_ = -1;
  if (argv[0] == nullptr || posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), envp.data()) != 0) pid_ = -1;
  posix_spawn_file_actions_destroy(&fa);
  if (pid_ > 0) pids_.push_back(pid_);
}

}  // namespace tn::sitl
