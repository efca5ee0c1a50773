// `tn spy`: look at a running stack from another terminal (the logic is tn::transport::spy).
//   tn spy list [--wait-s W]                               participants, topics, types, writers/readers, QoS
//   tn spy echo TOPIC [--count N] [--timeout-s T] [--max-items K]   samples as YAML, from the discovered type
//   tn spy hz TOPIC [--window-s W] [--windows N] [--timeout-s T]    rate, jitter, bandwidth per window
// common: --profile FILE (default $TN_DDS_PROFILE or config/dds/threadneedle.xml), --domain D
// ($TN_DDS_DOMAIN or 0). With $ROS_DISCOVERY_SERVER set the spy is a super client of that server.
// Exit: 0 ok; 1 nothing (or too little) arrived in time — one line on stderr names the topic; 2 bad input.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "args.hpp"
#include "command.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/log.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn/transport/spy.hpp"

namespace {

using tn::cli::kExitBadInput;
using tn::cli::kExitFailed;
using tn::cli::kExitOk;
namespace tt = tn::transport;
namespace spy = tn::transport::spy;

int bad_input(const tn::Status& s) { return tn::cli::report("spy", kExitBadInput, s); }
int failed(const tn::Status& s) { return tn::cli::report("spy", kExitFailed, s); }

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: tn spy <subcommand> [options]\n"
      "  list [--wait-s W]   participants, topics, types, writer/reader counts and QoS (W = 2 s of discovery)\n"
      "  echo TOPIC          print samples as YAML, decoded from the type the writers announce\n"
      "      --count N (0: until Ctrl-C / timeout) --timeout-s T (0: none) --max-items K (64, longer arrays cut)\n"
      "  hz TOPIC            rate, jitter (std of inter-arrival), bandwidth, one line per window\n"
      "      --window-s W (1) --windows N (0: until Ctrl-C / timeout) --timeout-s T (0: none)\n"
      "common: --profile FILE (default $TN_DDS_PROFILE or %s) --domain D ($TN_DDS_DOMAIN, else the profile's "
      "<domainId>, else 73)\n"
      "        $ROS_DISCOVERY_SERVER=host:port[;host:port]: discover through `fastdds discovery` servers\n"
      "exit: 0 ok, 1 nothing (or fewer than N samples) arrived in time, 2 bad input\n",
      tt::kDefaultProfileFile);
}

struct Common {
  spy::SpyOptions spy;
  double timeout_s = 0;  // 0: none
};

tn::Status parse_common(const tn::cli::Args& args, Common& c) {
  c.spy.participant.profile_file = args.get("profile");
  auto domain = args.integer("domain", -1);
  if (!domain) return domain.status();
  c.spy.participant.domain_id = *domain;
  if (args.has("timeout-s")) {
    auto t = args.number("timeout-s", 0);
    if (!t) return t.status();
    if (!(*t >= 0 && *t <= 1e6)) return tn::InvalidArgument("--timeout-s ", *t, " is outside [0, 1e6] s");
    c.timeout_s = *t;
  }
  return tn::Status::Ok();
}

using SteadyTime = std::chrono::steady_clock::time_point;

/// Seconds left until `deadline` (huge when there is no timeout).
double remaining_s(const Common& c, SteadyTime start) {
  if (c.timeout_s <= 0) return 1e6;
  return c.timeout_s - std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// Opens a reader on `topic`, retrying discovery in short steps so Ctrl-C and the timeout apply.
tn::Expected<std::unique_ptr<spy::TopicReader>> open_reader(spy::Spy& s, const std::string& topic, spy::ReadOptions opt,
                                                            const Common& c, SteadyTime start,
                                                            const tt::ShutdownFlag& stop,
                                                            std::function<void(const spy::Sample&)> cb) {
  for (;;) {
    const double left = remaining_s(c, start);
    opt.discover_timeout_s = std::max(0.05, std::min(1.0, left));
    auto r = s.read(topic, opt, cb);
    if (r) return r;
    if (r.status().code() != tn::ErrorCode::kNotFound && r.status().code() != tn::ErrorCode::kFailed) return r;
    if (stop.requested() || remaining_s(c, start) <= 0) {
      // Name the whole wait, not the last step of it.
      const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::string msg = r.status().message();
      const auto at = msg.find(" within ");
      const auto end = at == std::string::npos ? std::string::npos : msg.find(" s", at + 8);
      if (end != std::string::npos)
        msg.replace(at, end - at,
                    c.timeout_s > 0 && !stop.requested() ? tn::str(" within ", c.timeout_s)
                                                         : tn::str(" in ", static_cast<int>(waited * 10) / 10.0));
      return tn::Error(r.status().code(), msg, stop.requested() ? " (interrupted)" : "");
    }
  }
}

int run_list(const tn::cli::Args& args) {
  Common c;
  if (auto st = parse_common(args, c); !st.ok()) return bad_input(st);
  auto wait_s = args.number("wait-s", 2.0);
  if (!wait_s) return bad_input(wait_s.status());
  if (!(*wait_s > 0 && *wait_s <= 3600))
    return bad_input(tn::InvalidArgument("--wait-s ", *wait_s, " is outside (0, 3600] s"));
  auto s = spy::Spy::create(c.spy);
  if (!s) return bad_input(s.status());
  (*s)->wait_discovery(*wait_s);
  const spy::Graph g = (*s)->graph();
  std::printf("domain: %d  profile: %s\n%s", (*s)->domain_id(), (*s)->profile_file().c_str(), g.to_text().c_str());
  return kExitOk;
}

int run_echo(const tn::cli::Args& args, const std::string& topic) {
  Common c;
  if (auto st = parse_common(args, c); !st.ok()) return bad_input(st);
  auto count = args.integer("count", 0);
  auto max_items = args.integer("max-items", 64);
  if (!count) return bad_input(count.status());
  if (!max_items) return bad_input(max_items.status());
  if (*count < 0) return bad_input(tn::InvalidArgument("--count ", *count, " is negative"));
  if (*max_items < 1 || *max_items > 1000000)
    return bad_input(tn::InvalidArgument("--max-items ", *max_items, " is outside [1, 1000000]"));
  auto stop = tt::ShutdownFlag::install();
  if (!stop) return failed(stop.status());
  const SteadyTime start = std::chrono::steady_clock::now();
  auto s = spy::Spy::create(c.spy);
  if (!s) return bad_input(s.status());

  std::mutex print_mu;
  std::atomic<int> printed{0};
  tt::ShutdownFlag* flag = stop->get();
  const int want = *count;
  auto cb = [&](const spy::Sample& sample) {
    std::lock_guard<std::mutex> lock(print_mu);
    if (want > 0 && printed.load() >= want) return;
    std::fputs("---\n", stdout);
    std::fputs(sample.yaml.c_str(), stdout);
    std::fflush(stdout);
    if (++printed >= want && want > 0) flag->request();
  };
  spy::ReadOptions opt;
  opt.max_items = *max_items;
  auto reader = open_reader(**s, topic, opt, c, start, **stop, cb);
  if (!reader) return failed(reader.status());
  std::fprintf(stderr, "tn spy: echo %s (%s, reader %s)\n", topic.c_str(), (*reader)->type_name().c_str(),
               (*reader)->qos_text().c_str());
  while (!(*stop)->wait_for(0.05))
    if (remaining_s(c, start) <= 0) break;
  reader->reset();
  const int got = printed.load();
  if (want > 0 && got < want)
    return failed(tn::Error(tn::ErrorCode::kTimeout, "received ", got, " of ", want, " samples of '", topic,
                            "' within ", c.timeout_s, " s"));
  if (want == 0 && got == 0) return failed(tn::Error(tn::ErrorCode::kTimeout, "no sample of '", topic, "' arrived"));
  return kExitOk;
}

int run_hz(const tn::cli::Args& args, const std::string& topic) {
  Common c;
  if (auto st = parse_common(args, c); !st.ok()) return bad_input(st);
  auto window_s = args.number("window-s", 1.0);
  auto windows = args.integer("windows", 0);
  if (!window_s) return bad_input(window_s.status());
  if (!windows) return bad_input(windows.status());
  if (!(*window_s >= 0.05 && *window_s <= 3600))
    return bad_input(tn::InvalidArgument("--window-s ", *window_s, " is outside [0.05, 3600] s"));
  if (*windows < 0) return bad_input(tn::InvalidArgument("--windows ", *windows, " is negative"));
  auto stop = tt::ShutdownFlag::install();
  if (!stop) return failed(stop.status());
  const SteadyTime start = std::chrono::steady_clock::now();
  auto s = spy::Spy::create(c.spy);
  if (!s) return bad_input(s.status());

  std::mutex mu;
  std::vector<tn::TimeNs> arrivals;
  std::vector<std::size_t> sizes;
  auto cb = [&](const spy::Sample& sample) {
    std::lock_guard<std::mutex> lock(mu);
    arrivals.push_back(sample.receive_steady_ns);
    sizes.push_back(sample.cdr_bytes);
  };
  spy::ReadOptions opt;
  opt.decode = false;
  opt.history = false;
  auto reader = open_reader(**s, topic, opt, c, start, **stop, cb);
  if (!reader) return failed(reader.status());
  std::fprintf(stderr, "tn spy: hz %s (%s, reader %s), %.3g s windows\n", topic.c_str(), (*reader)->type_name().c_str(),
               (*reader)->qos_text().c_str(), *window_s);

  int printed = 0;
  tn::TimeNs carry = -1;  // last arrival of the previous window: its gap to the first of this one counts
  auto window_end = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                           std::chrono::duration<double>(*window_s));
  while (!(*stop)->requested()) {
    const double to_end = std::chrono::duration<double>(window_end - std::chrono::steady_clock::now()).count();
    if (to_end > 0 && !(*stop)->wait_for(std::min(to_end, 0.05)) && remaining_s(c, start) > 0) continue;
    if ((*stop)->requested() || to_end > 0) break;  // Ctrl-C or timeout inside a window: not a full window
    std::vector<tn::TimeNs> a;
    std::vector<std::size_t> b;
    {
      std::lock_guard<std::mutex> lock(mu);
      a.swap(arrivals);
      b.swap(sizes);
    }
    std::vector<tn::TimeNs> times = a;
    if (carry >= 0 && !times.empty()) times.insert(times.begin(), carry);
    if (!a.empty()) carry = a.back();
    const spy::RateStats st = spy::rate_stats(times, b, *window_s);
    std::printf(
        "hz: {topic: %s, rate_hz: %.3f, jitter_ms: %.3f, min_ms: %.3f, max_ms: %.3f, bandwidth_Bps: %.1f, "
        "mean_bytes: %.1f, samples: %zu, window_s: %.3f}\n",
        topic.c_str(), st.rate_hz, st.jitter_s * 1e3, st.min_period_s * 1e3, st.max_period_s * 1e3, st.bandwidth_Bps,
        st.mean_bytes, a.size(), *window_s);
    std::fflush(stdout);
    ++printed;
    if (*windows > 0 && printed >= *windows) break;
    if (remaining_s(c, start) <= 0) break;
    window_end +=
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(*window_s));
  }
  reader->reset();
  if (printed == 0 || carry < 0)
    return failed(tn::Error(tn::ErrorCode::kTimeout, "no sample of '", topic, "' arrived",
                            printed == 0 ? " (no full window)" : ""));
  return kExitOk;
}

int run_spy(int argc, char** argv) {
  if (int code = 0; tn::cli::subcommand_help(argc, argv, usage, code)) return code;
  const std::string sub = argv[1];
  std::set<std::string> flags = {"profile", "domain"};
  if (sub == "list") {
    flags.insert("wait-s");
  } else if (sub == "echo") {
    flags.insert({"count", "timeout-s", "max-items"});
  } else if (sub == "hz") {
    flags.insert({"window-s", "windows", "timeout-s"});
  } else {
    std::fprintf(stderr, "tn spy: unknown subcommand '%s' (try `tn spy --help`)\n", sub.c_str());
    return kExitBadInput;
  }
  auto args = tn::cli::Args::parse(argc - 1, argv + 1, flags, {"help"});
  if (!args) return bad_input(args.status());
  if (args->has("help")) {
    usage(stdout);
    return kExitOk;
  }
  const auto& pos = args->positional();
  if (sub == "list") {
    if (!pos.empty()) return bad_input(tn::InvalidArgument("unexpected argument '", pos.front(), "'"));
    return run_list(*args);
  }
  if (pos.size() != 1)
    return bad_input(tn::InvalidArgument("tn spy ", sub, " takes exactly one TOPIC (got ", pos.size(), ")"));
  return sub == "echo" ? run_echo(*args, pos[0]) : run_hz(*args, pos[0]);
}

}  // namespace

TN_COMMAND(spy, "DDS spy: list participants/topics/QoS, echo any topic as YAML, measure rates (hz)", run_spy);
