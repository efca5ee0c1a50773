// `tn latency`: the tracker's reaction time over DDS, odometry → control command, measured end to end
// against a real tn-tracker process on this host (issue 14).
//
// This process plays the driver: every 10 ms of the steady clock it publishes an IMU sample, an
// odometry sample (a hover) and then the tn/clock sample of the same stamp, as tn-driver's physics
// step does (rate factor 1: the tn clock runs with the wall clock). tn-tracker cycles on each clock
// sample and publishes its command; the latency of a cycle is the steady time from just before the
// odometry was written to the arrival here of the first command stamped at or after it. Both ends
// use the given DDS profile (default: the shipped config/dds/threadneedle.xml, shared memory + UDP).
// --load N runs N busy processes beside it (tn fly's), --realtime runs the tracker with its
// realtime.enabled (SCHED_FIFO 80 for its control loop) and this process at SCHED_FIFO 70 (the
// driver's) from before its participant exists (so its DDS threads too).
// Prints the percentiles and one line `LATENCY {...}` (also the tracker's own cycle time, from its
// TRACKER line). Exit 0 when every cycle was answered, 1 otherwise, 2 bad input.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "args.hpp"
#include "command.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/realtime.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/sitl/busy_load.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/topics.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
namespace tt = tn::transport;
using Steady = std::chrono::steady_clock;

constexpr const char* kHelp =
    "usage: tn latency [options]\n"
    "\n"
    "Odometry -> control command over DDS against a real tn-tracker on this host: this process\n"
    "publishes tn/imu, tn/odometry and tn/clock every 10 ms (as tn-driver does, rate factor 1) and\n"
    "times each until the tracker's command for it arrives. Prints p50 / p99 / max and a last line\n"
    "`LATENCY {...}` with the tracker's own cycle time.\n"
    "\n"
    "options:\n"
    "  --count N            measured cycles (default 3000 = 30 s), after 200 of warm-up\n"
    "  --load N             N busy processes beside it (as tn fly --load), default 0\n"
    "  --realtime           tracker with realtime.enabled (SCHED_FIFO 80 control loop), this process\n"
    "                       (and its DDS threads) at SCHED_FIFO 70\n"
    "  --profile FILE.xml   DDS profile for both (default: the shipped config/dds/threadneedle.xml)\n"
    "  --tracker-config F   (default config/tracker.yaml)\n"
    "  --bin DIR            where tn-tracker is (default: next to this tn)\n"
    "  --domain N           DDS domain (default 150 + pid % 80)\n"
    "  --out DIR            the tracker's log and the per-cycle latencies (default /tmp/tn-latency)\n";

int bad(const std::string& msg) {
  std::fprintf(stderr, "tn latency: %s\n", msg.c_str());
  return tn::cli::kExitBadInput;
}

double quantile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

double json_number(const std::string& js, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(js, m, std::regex("\"" + key + "\": ([-0-9.e]+)"))) return std::nan("");
  return std::stod(m[1]);
}

int run_latency(int argc, char** argv) {
  auto args = tn::cli::Args::parse(argc, argv, {"count", "load", "profile", "tracker-config", "bin", "domain", "out"},
                                   {"help", "realtime"});
  if (!args) return bad(args.status().message());
  if (args->has("help")) {
    std::fputs(kHelp, stdout);
    return tn::cli::kExitOk;
  }
  auto count = args->integer("count", 3000);
  auto load_n = args->integer("load", 0);
  auto domain = args->integer("domain", 150 + static_cast<int>(::getpid() % 80));
  if (!count) return bad(count.status().message());
  if (!load_n) return bad(load_n.status().message());
  if (!domain) return bad(domain.status().message());
  if (*count < 10 || *count > 1000000) return bad("--count must be in [10, 1000000]");
  if (*load_n < 0 || *load_n > 64) return bad("--load must be in [0, 64]");
  if (*domain < 0 || *domain > 232) return bad("--domain must be in [0, 232]");
  const bool realtime = args->has("realtime");
  std::string bin = args->get("bin");
  if (bin.empty()) bin = fs::read_symlink("/proc/self/exe").parent_path().string();
  const std::string tracker_exe = (fs::path(bin) / "tn-tracker").string();
  if (!fs::exists(tracker_exe)) return bad(tracker_exe + " not found (build it or pass --bin)");
  std::string profile = args->get("profile");
  if (profile.empty()) profile = tn::find_repo_file(tt::kDefaultProfileFile);
  std::string tracker_cfg = args->get("tracker-config");
  if (tracker_cfg.empty()) tracker_cfg = tn::find_repo_file("config/tracker.yaml");
  for (const auto& p : {profile, tracker_cfg})
    if (p.empty() || !fs::exists(p)) return bad("'" + p + "' not found");
  const fs::path out = args->get("out", "/tmp/tn-latency");
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return bad("cannot create --out '" + out.string() + "': " + ec.message());
  if (realtime) {  // the tracker's config with realtime.enabled: true
    std::ifstream in(tracker_cfg);
    std::stringstream ss;
    ss << in.rdbuf();
    std::string text = ss.str();
    const std::regex re("(realtime:\\s*\\n\\s*enabled:\\s*)false");
    if (!std::regex_search(text, re)) return bad("no 'realtime:\\n  enabled: false' in " + tracker_cfg);
    text = std::regex_replace(text, re, "$1true");
    tracker_cfg = (out / "tracker-realtime.yaml").string();
    std::ofstream(tracker_cfg) << text;
  }

  tn::sitl::BusyLoad load(*load_n);  // before any DDS entity exists here
  if (realtime) {
    tn::RealtimeOptions ro{true, 70, -1, false};
    const tn::RealtimeResult r = tn::apply_realtime(ro, "tn latency (the driver's side)");
    if (!r.fifo) std::fprintf(stderr, "tn latency: SCHED_FIFO refused for this process (not root?)\n");
  }

  tt::ParticipantOptions po;
  po.domain_id = *domain;
  po.profile_file = profile;
  po.name = "tn-latency";
  po.identity = "tn-driver";  // DDS Security: it plays the driver (odometry, IMU, clock)
  auto dp = tt::Participant::create(po);
  if (!dp) return bad(dp.status().message());
  auto clock_pub = tt::Publisher<tn_msgs::SimClock>::create(*dp, tt::topics::kClock);
  auto odom_pub = tt::Publisher<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry);
  auto imu_pub = tt::Publisher<tn_msgs::Imu>::create(*dp, tt::topics::kImu);
  for (const tn::Status* s : {&clock_pub.status(), &odom_pub.status(), &imu_pub.status()})
    if (!s->ok()) return bad(s->message());

  // The cycles: publish time of each odometry sample (steady), its stamp; answered when a command
  // stamped at or after it arrives.
  const int warmup = 200, n = warmup + *count;
  std::vector<Steady::time_point> sent(static_cast<std::size_t>(n));
  std::vector<double> latency_ms(static_cast<std::size_t>(n), std::nan(""));
  std::mutex mu;
  int next_unanswered = 0, published = 0;
  std::atomic<long> commands{0};
  const tn::TimeNs t0 = tn::kNsPerSec;  // tn clock of cycle 0
  const tn::TimeNs period = 10'000'000;
  tt::SubscriberOptions<tn_msgs::ControlCommand> co;
  co.on_sample = [&](const tn_msgs::ControlCommand& m, const tt::ReceiveInfo&) {
    const auto now = Steady::now();
    ++commands;
    std::lock_guard<std::mutex> lock(mu);
    // The newest cycle this command answers (stamp ≥ that cycle's odometry stamp).
    const tn::TimeNs stamp = m.header().stamp_ns();
    while (next_unanswered < published && t0 + next_unanswered * period <= stamp) {
      latency_ms[static_cast<std::size_t>(next_unanswered)] =
          std::chrono::duration<double, std::milli>(now - sent[static_cast<std::size_t>(next_unanswered)]).count();
      ++next_unanswered;
    }
  };
  auto control_sub = tt::Subscriber<tn_msgs::ControlCommand>::create(*dp, tt::topics::kControl, co);
  if (!control_sub) return bad(control_sub.status().message());

  // The tracker.
  const std::string log = (out / "tn-tracker.log").string();
  std::vector<std::string> targs = {
      tracker_exe, "--config", tracker_cfg, "--profile", profile, "--domain", std::to_string(*domain)};
  std::vector<char*> argv_c;
  for (auto& a : targs) argv_c.push_back(a.data());
  argv_c.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv_c[0], &fa, nullptr, argv_c.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return bad("cannot start " + tracker_exe);
  auto tracker_exited = [&] {
    int st = 0;
    return ::waitpid(pid, &st, WNOHANG) == pid;
  };

  // Wait for discovery both ways (at most 20 s): the tracker's command writer and its readers.
  tn_msgs::SimClock clock_msg;
  tn_msgs::Odometry odom_msg;
  tn_msgs::Imu imu_msg;
  tt::OdometryFields f;
  f.position = Eigen::Vector3d(0, 0, 1);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero(), force(0, 0, tn::kGravity);
  const auto wait_until = Steady::now() + std::chrono::seconds(20);
  bool up = false;
  while (Steady::now() < wait_until && !tracker_exited()) {
    if (control_sub->matched_publishers() > 0 && odom_pub->matched_subscribers() > 0 &&
        clock_pub->matched_subscribers() > 0) {
      up = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!up) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    std::fprintf(stderr, "tn latency: tn-tracker did not match within 20 s (log %s)\n", log.c_str());
    return tn::cli::kExitFailed;
  }
  std::printf("latency: tn-tracker pid %d on domain %d (%s), load %d, realtime %s; %d cycles\n", pid, *domain,
              profile.c_str(), *load_n, realtime ? "on" : "off", *count);
  std::fflush(stdout);

  // The driver's loop: IMU, odometry, then the clock, every 10 ms.
  auto next = Steady::now();
  for (int k = 0; k < n; ++k) {
    std::this_thread::sleep_until(next);
    next += std::chrono::nanoseconds(period);
    const tn::TimeNs t = t0 + k * period;
    tt::fill_imu(t, zero, force, nullptr, imu_msg);
    (void)imu_pub->publish(imu_msg);
    f.stamp_ns = t;
    tt::fill_odometry(f, "world", "body", odom_msg);
    {
      std::lock_guard<std::mutex> lock(mu);
      sent[static_cast<std::size_t>(k)] = Steady::now();
      published = k + 1;
    }
    (void)odom_pub->publish(odom_msg);
    tt::fill_clock(t, 1.0, clock_msg);
    (void)clock_pub->publish(clock_msg);
    if (tracker_exited()) break;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last answers
  ::kill(pid, SIGTERM);
  int st = 0;
  for (int i = 0; i < 100 && ::waitpid(pid, &st, WNOHANG) != pid; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  load.stop();

  std::vector<double> v;
  int missed = 0;
  {
    std::lock_guard<std::mutex> lock(mu);
    for (int k = warmup; k < published; ++k) {
      if (std::isnan(latency_ms[static_cast<std::size_t>(k)]))
        ++missed;
      else
        v.push_back(latency_ms[static_cast<std::size_t>(k)]);
    }
  }
  {
    std::ofstream csv(out / "latency.csv");
    csv << "cycle,latency_ms\n";
    for (int k = warmup; k < published; ++k)
      csv << k - warmup << ',' << latency_ms[static_cast<std::size_t>(k)] << '\n';
  }
  std::string tracker_line;
  {
    std::ifstream in(log);
    std::string line;
    while (std::getline(in, line))
      if (line.rfind("TRACKER {", 0) == 0) tracker_line = line;
  }
  const double p50 = quantile(v, 0.5), p90 = quantile(v, 0.9), p99 = quantile(v, 0.99),
               mx = v.empty() ? std::nan("") : *std::max_element(v.begin(), v.end());
  std::printf(
      "latency: odometry -> command over DDS: p50 %.3f ms, p90 %.3f ms, p99 %.3f ms, max %.3f ms (%zu cycles, "
      "%d unanswered)\n",
      p50, p90, p99, mx, v.size(), missed);
  std::printf("latency: tn-tracker's cycle (predictor + supervisor + MPC): p50 %.1f us, p99 %.1f us, max %.1f us\n",
              json_number(tracker_line, "loop_p50_us"), json_number(tracker_line, "loop_p99_us"),
              json_number(tracker_line, "loop_max_us"));
  std::printf(
      "LATENCY {\"cycles\": %zu, \"unanswered\": %d, \"p50_ms\": %.4f, \"p90_ms\": %.4f, \"p99_ms\": %.4f, \"max_ms\": "
      "%.4f, \"load\": %d, \"realtime\": %s, \"tracker_loop_p50_us\": %.1f, \"tracker_loop_p99_us\": %.1f, "
      "\"tracker_loop_max_us\": %.1f, \"commands\": %ld}\n",
      v.size(), missed, p50, p90, p99, mx, *load_n, realtime ? "true" : "false",
      json_number(tracker_line, "loop_p50_us"), json_number(tracker_line, "loop_p99_us"),
      json_number(tracker_line, "loop_max_us"), commands.load());
  std::fflush(stdout);
  return missed == 0 && !v.empty() ? tn::cli::kExitOk : tn::cli::kExitFailed;
}

}  // namespace

TN_COMMAND(latency, "odometry -> control command latency over DDS against a real tn-tracker (p50/p99)", run_latency);
