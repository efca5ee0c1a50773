// `tn dds`: DDS checks and the two-process trajectory demo.
//   tn dds send-trajectory [--count N] [--interval-ms M] [--profile FILE] [--domain D] [--plan-id P]
//                          [--wait-s S] [--dump FILE]
//   tn dds recv-trajectory [--count N] [--timeout-s S] [--profile FILE] [--domain D] [--dump FILE]
//   tn dds topics [--profile FILE]
//   tn dds pong [--timeout-s S] [--qos event|sensor]  /  tn dds ping [--count N] [--size-kib K] [--interval-ms M]
// The sender stamps each sample with its send time (tn::SystemClock); the receiver prints
// receive time − stamp as the one-way latency. --dump writes canonical_dump() of every sample
// (sent or received) so two runs can be compared field by field.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <fstream>
#include <mutex>
#include <numeric>
#include <string>
#include <thread>
#include <vector>

#include "args.hpp"
#include "command.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/log.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/trajectory/trajectory.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn/transport/topics.hpp"
#include "tn/transport/trajectory_msg.hpp"

namespace {

using tn::cli::kExitBadInput;
using tn::cli::kExitFailed;
using tn::cli::kExitOk;
namespace tt = tn::transport;

int bad_input(const tn::Status& s) { return tn::cli::report("dds", kExitBadInput, s); }
int failed(const tn::Status& s) { return tn::cli::report("dds", kExitFailed, s); }

constexpr const char* kPingTopic = "tn/dds/ping";
constexpr const char* kPongTopic = "tn/dds/pong";

void usage(FILE* out) {
  std::fprintf(out,
               "usage: tn dds <subcommand> [options]\n"
               "  send-trajectory  publish sample trajectories on %s\n"
               "      --count N (1) --interval-ms M (100) --plan-id P (1, first plan id) --wait-s S (10, wait for a\n"
               "      subscriber; 0: do not wait) --dump FILE (canonical dump of what was sent)\n"
               "  recv-trajectory  receive trajectories, print them and the latency (receive - stamp)\n"
               "      --count N (1) --timeout-s S (10) --dump FILE (canonical dump of what arrived)\n"
               "      exit 0 when N samples arrived, 1 on timeout\n"
               "  topics           list the topics, their types and the QoS of their profiles\n"
               "  pong             echo %s back on %s (run in a second process for ping)\n"
               "      --timeout-s S (60, exit after S s without a ping) --qos event|sensor (event)\n"
               "  ping             measure round trips through a pong process\n"
               "      --count N (200) --size-kib K (0: header only) --interval-ms M (5) --qos event|sensor (event)\n"
               "common: --profile FILE (XML profiles; default $TN_DDS_PROFILE or %s)\n"
               "        --domain D (DDS domain id; default $TN_DDS_DOMAIN, else the profile's <domainId>, else 73)\n",
               std::string(tt::topics::kTrajectory).c_str(), kPingTopic, kPongTopic, tt::kDefaultProfileFile);
}

/// A 7th-order rest-to-rest piece from a to b in T seconds: p(t) = a + (b − a)·s(t/T) with
/// s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ (zero velocity, acceleration and jerk at both ends).
tn::traj::Piece rest_to_rest(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double T, tn::traj::PieceKind kind) {
  static constexpr double kS[tn::traj::kNumCoeffs] = {0, 0, 0, 0, 35, -84, 70, -20};
  tn::traj::Piece piece;
  piece.duration = T;
  piece.kind = kind;
  const Eigen::Vector3d d = b - a;
  for (int k = 0; k < tn::traj::kNumCoeffs; ++k) piece.coeffs.col(k) = d * (kS[k] / std::pow(T, k));
  piece.coeffs.col(0) += a;
  return piece;
}

/// Three rest-to-rest pieces through a small gate course; `shift` moves the start so that every
/// sample differs. Durations give a peak speed of ~2 m/s (peak of s' is 35/16).
tn::traj::Trajectory sample_trajectory(int index) {
  const std::vector<Eigen::Vector3d> wp = {{0.1 * index, 0.0, 1.0}, {2.0, 1.0, 1.5}, {4.0, 0.0, 1.2}, {5.0, -1.0, 1.0}};
  tn::traj::Trajectory traj;
  for (std::size_t i = 0; i + 1 < wp.size(); ++i) {
    const double dist = (wp[i + 1] - wp[i]).norm();
    const double T = std::max(0.5, 35.0 / 16.0 * dist / 2.0);
    traj.append(rest_to_rest(wp[i], wp[i + 1], T, i == 1 ? tn::traj::PieceKind::kSE3 : tn::traj::PieceKind::kR3));
  }
  return traj;
}

struct Common {
  tt::ParticipantOptions participant;
  std::string dump;
};

tn::Status parse_common(const tn::cli::Args& args, Common& c) {
  c.participant.profile_file = args.get("profile");
  auto domain = args.integer("domain", -1);
  if (!domain) return domain.status();
  c.participant.domain_id = *domain;
  c.dump = args.get("dump");
  return tn::Status::Ok();
}

int send_trajectory(const tn::cli::Args& args) {
  Common common;
  if (auto s = parse_common(args, common); !s.ok()) return bad_input(s);
  auto count = args.integer("count", 1);
  auto interval_ms = args.integer("interval-ms", 100);
  auto plan_id = args.integer("plan-id", 1);
  auto wait_s = args.number("wait-s", 10.0);
  for (const tn::Status* s : {&count.status(), &interval_ms.status(), &plan_id.status(), &wait_s.status()})
    if (!s->ok()) return bad_input(*s);
  if (*count < 1) return bad_input(tn::InvalidArgument("--count = ", *count, " must be >= 1"));
  if (*interval_ms < 0) return bad_input(tn::InvalidArgument("--interval-ms = ", *interval_ms, " must be >= 0"));
  if (*plan_id < 0) return bad_input(tn::InvalidArgument("--plan-id = ", *plan_id, " must be >= 0"));
  if (*wait_s < 0) return bad_input(tn::InvalidArgument("--wait-s = ", *wait_s, " must be >= 0"));

  std::ofstream dump;
  if (!common.dump.empty()) {
    dump.open(common.dump);
    if (!dump) return bad_input(tn::InvalidArgument("--dump: cannot write '", common.dump, "'"));
  }
  auto shutdown = tt::ShutdownFlag::install();
  if (!shutdown) return failed(shutdown.status());
  auto participant = tt::Participant::create(common.participant);
  if (!participant) return failed(participant.status());
  auto pub = tt::Publisher<tn_msgs::Trajectory>::create(*participant, tt::topics::kTrajectory);
  if (!pub) return failed(pub.status());

  if (*wait_s > 0) {
    tn::Stopwatch sw;
    while (!pub->wait_for_subscribers(1, 0.05)) {
      if ((*shutdown)->requested()) return failed(tn::Error(tn::ErrorCode::kCancelled, "interrupted"));
      if (sw.elapsed_s() > *wait_s)
        return failed(tn::Error(tn::ErrorCode::kTimeout, "no subscriber matched ", pub->topic(), " within ", *wait_s,
                                " s (domain ", participant->domain_id(), ")"));
    }
    tn::log::info("subscriber matched after ", sw.elapsed_s() * 1e3, " ms");
  }

  tn::SystemClock clock;
  tn::VehicleConfig vehicle;
  for (int i = 0; i < *count; ++i) {
    if (i > 0 && (*shutdown)->wait_for(*interval_ms * 1e-3)) break;
    tt::TrajectoryMeta meta;
    meta.plan_id = static_cast<std::uint64_t>(*plan_id) + static_cast<std::uint64_t>(i);
    meta.body_radius_m = vehicle.radius_m;
    meta.body_half_height_m = vehicle.half_height_m;
    meta.v_max_mps = vehicle.v_max_mps;
    meta.a_max_mps2 = vehicle.a_max_mps2;
    meta.j_max_mps3 = vehicle.j_max_mps3;
    const tn::traj::Trajectory traj = sample_trajectory(i);
    meta.stamp_ns = clock.now();
    meta.start_time_ns = meta.stamp_ns + tn::s_to_ns(0.1);
    auto msg = tt::to_msg(traj, meta);
    if (!msg) return failed(msg.status());
    msg->header().stamp_ns(clock.now());  // as late as possible: the latency is measured from here
    if (auto s = pub->publish(*msg); !s.ok()) return failed(s);
    // Keep last 1: the next write would replace this sample before a reader that is still
    // completing discovery has it. Waiting for the acknowledgment delivers every sample.
    if (auto s = pub->wait_for_acknowledgments(5.0); !s.ok()) return failed(s);
    if (dump) dump << "sample " << i << '\n' << tt::canonical_dump(*msg);
    std::printf("sent plan %llu: %zu pieces, %.3f s\n", static_cast<unsigned long long>(meta.plan_id), traj.size(),
                traj.duration());
    std::fflush(stdout);
  }
  if ((*shutdown)->requested()) return failed(tn::Error(tn::ErrorCode::kCancelled, "interrupted"));
  return kExitOk;
}

struct Received {
  tn_msgs::Trajectory msg;
  double latency_us = 0;
};

int recv_trajectory(const tn::cli::Args& args) {
  Common common;
  if (auto s = parse_common(args, common); !s.ok()) return bad_input(s);
  auto count = args.integer("count", 1);
  auto timeout_s = args.number("timeout-s", 10.0);
  if (!count.ok()) return bad_input(count.status());
  if (!timeout_s.ok()) return bad_input(timeout_s.status());
  if (*count < 1) return bad_input(tn::InvalidArgument("--count = ", *count, " must be >= 1"));
  if (!(*timeout_s > 0)) return bad_input(tn::InvalidArgument("--timeout-s = ", *timeout_s, " must be > 0"));

  std::ofstream dump;
  if (!common.dump.empty()) {
    dump.open(common.dump);
    if (!dump) return bad_input(tn::InvalidArgument("--dump: cannot write '", common.dump, "'"));
  }
  auto shutdown = tt::ShutdownFlag::install();
  if (!shutdown) return failed(shutdown.status());
  auto participant = tt::Participant::create(common.participant);
  if (!participant) return failed(participant.status());

  std::mutex mu;
  std::condition_variable cv;
  std::deque<Received> queue;
  tt::SubscriberOptions<tn_msgs::Trajectory> opts;
  opts.validator = [](const tn_msgs::Trajectory& t) { return tt::validate_trajectory(t); };
  opts.on_sample = [&](const tn_msgs::Trajectory& t, const tt::ReceiveInfo& info) {
    Received r{t, static_cast<double>(info.receive_ns - t.header().stamp_ns()) * 1e-3};
    {
      std::lock_guard<std::mutex> lock(mu);
      queue.push_back(std::move(r));
    }
    cv.notify_one();
  };
  auto sub = tt::Subscriber<tn_msgs::Trajectory>::create(*participant, tt::topics::kTrajectory, std::move(opts));
  if (!sub) return failed(sub.status());

  tn::Stopwatch sw;
  std::vector<double> latencies;
  int got = 0;
  while (got < *count && !(*shutdown)->requested() && sw.elapsed_s() < *timeout_s) {
    std::deque<Received> batch;
    {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait_for(lock, std::chrono::milliseconds(20), [&] { return !queue.empty(); });
      batch.swap(queue);
    }
    for (auto& r : batch) {
      if (got >= *count) break;
      const auto& m = r.msg;
      double total = 0;
      for (const auto& p : m.pieces()) total += p.duration_s();
      std::printf("plan %llu: %zu pieces, %.3f s, start_time_ns %lld, latency %.1f us\n",
                  static_cast<unsigned long long>(m.plan_id()), m.pieces().size(), total,
                  static_cast<long long>(m.start_time_ns()), r.latency_us);
      for (std::size_t i = 0; i < m.pieces().size(); ++i) {
        const auto& p = m.pieces()[i];
        const auto& c = p.coeffs();
        std::printf("  piece %zu %-3s %.3f s  p0 = (%.3f, %.3f, %.3f)  c4 = (%.4g, %.4g, %.4g)\n", i,
                    p.kind() == tn_msgs::PIECE_KIND_SE3 ? "SE3" : "R3", p.duration_s(), c[0], c[8], c[16], c[4], c[12],
                    c[20]);
      }
      if (dump) dump << "sample " << got << '\n' << tt::canonical_dump(m);
      latencies.push_back(r.latency_us);
      ++got;
    }
    std::fflush(stdout);
  }
  if (dump) dump.flush();
  const auto stats = sub->stats();
  if (!latencies.empty()) {
    std::vector<double> sorted = latencies;
    std::sort(sorted.begin(), sorted.end());
    const double mean = std::accumulate(sorted.begin(), sorted.end(), 0.0) / static_cast<double>(sorted.size());
    std::printf("latency us: min %.1f median %.1f mean %.1f max %.1f (%zu samples)\n", sorted.front(),
                sorted[sorted.size() / 2], mean, sorted.back(), sorted.size());
  }
  std::printf("received %d of %d (invalid dropped %llu, lost %llu)\n", got, *count,
              static_cast<unsigned long long>(stats.invalid), static_cast<unsigned long long>(stats.lost));
  std::fflush(stdout);
  if (got >= *count) return kExitOk;
  if ((*shutdown)->requested())
    return failed(tn::Error(tn::ErrorCode::kCancelled, "interrupted after ", got, " samples"));
  return failed(tn::Error(tn::ErrorCode::kTimeout, "timeout: ", got, " of ", *count, " trajectories within ",
                          *timeout_s, " s on ", sub->topic(), " (domain ", participant->domain_id(), ")"));
}

int list_topics(const tn::cli::Args& args) {
  Common common;
  if (auto s = parse_common(args, common); !s.ok()) return bad_input(s);
  auto file = tt::resolve_profile_file(common.participant.profile_file);
  if (!file) return failed(file.status());
  if (auto s = tt::load_profile_file(*file); !s.ok()) return failed(s);
  std::printf("profiles: %s\n", file->c_str());
  std::printf("%-20s %-24s %-8s %s\n", "topic", "type", "class", "writer QoS");
  for (const auto& t : tt::kTopics) {
    auto q = tt::writer_profile_qos(t.qos);
    if (!q) return failed(q.status());
    std::printf("%-20s %-24s %-8s %s, %s, %s %d\n", std::string(t.name).c_str(), std::string(t.type_name).c_str(),
                tt::to_string(t.qos), q->reliable ? "reliable" : "best effort",
                q->transient_local ? "transient local" : "volatile", q->keep_all ? "keep all" : "keep last",
                q->history_depth);
  }
  return kExitOk;
}

tn::Expected<tt::QosClass> parse_qos(const tn::cli::Args& args) {
  const std::string q = args.get("qos", "event");
  if (q == "event") return tt::QosClass::kEvent;
  if (q == "sensor") return tt::QosClass::kSensor;
  return tn::InvalidArgument("--qos = '", q, "' (must be event or sensor)");
}

// Echo server for `tn dds ping`: every sample on tn/dds/ping is written back on tn/dds/pong from
// the receive callback (no queueing, so the round trip is transport time).
int pong(const tn::cli::Args& args) {
  Common common;
  if (auto s = parse_common(args, common); !s.ok()) return bad_input(s);
  auto timeout_s = args.number("timeout-s", 60.0);
  auto qos = parse_qos(args);
  if (!timeout_s.ok()) return bad_input(timeout_s.status());
  if (!qos.ok()) return bad_input(qos.status());
  auto shutdown = tt::ShutdownFlag::install();
  if (!shutdown) return failed(shutdown.status());
  auto participant = tt::Participant::create(common.participant);
  if (!participant) return failed(participant.status());
  auto pub = tt::Publisher<tn_msgs::PointCloud>::create(*participant, kPongTopic, *qos);
  if (!pub) return failed(pub.status());
  std::atomic<long> echoed{0};
  tt::SubscriberOptions<tn_msgs::PointCloud> opts;
  opts.qos = *qos;
  opts.on_sample = [&](const tn_msgs::PointCloud& c, const tt::ReceiveInfo&) {
    if (pub->publish(c).ok()) ++echoed;
  };
  auto sub = tt::Subscriber<tn_msgs::PointCloud>::create(*participant, kPingTopic, std::move(opts));
  if (!sub) return failed(sub.status());
  long last = -1;
  tn::Stopwatch idle;
  while (!(*shutdown)->wait_for(0.1)) {
    if (echoed.load() != last) {
      last = echoed.load();
      idle.reset();
    }
    if (idle.elapsed_s() > *timeout_s) break;
  }
  std::printf("echoed %ld samples\n", echoed.load());
  return kExitOk;
}

int ping(const tn::cli::Args& args) {
  Common common;
  if (auto s = parse_common(args, common); !s.ok()) return bad_input(s);
  auto count = args.integer("count", 200);
  auto size_kib = args.integer("size-kib", 0);
  auto interval_ms = args.integer("interval-ms", 5);
  auto qos = parse_qos(args);
  for (const tn::Status* s : {&count.status(), &size_kib.status(), &interval_ms.status(), &qos.status()})
    if (!s->ok()) return bad_input(*s);
  if (*count < 1) return bad_input(tn::InvalidArgument("--count = ", *count, " must be >= 1"));
  if (*size_kib < 0 || *size_kib > 64 * 1024)
    return bad_input(tn::InvalidArgument("--size-kib = ", *size_kib, " must be in [0, 65536]"));
  if (*interval_ms < 0) return bad_input(tn::InvalidArgument("--interval-ms = ", *interval_ms, " must be >= 0"));
  auto shutdown = tt::ShutdownFlag::install();
  if (!shutdown) return failed(shutdown.status());
  auto participant = tt::Participant::create(common.participant);
  if (!participant) return failed(participant.status());
  auto pub = tt::Publisher<tn_msgs::PointCloud>::create(*participant, kPingTopic, *qos);
  if (!pub) return failed(pub.status());
  tn::SteadyClock steady;
  std::mutex mu;
  std::condition_variable cv;
  tn::TimeNs echoed_stamp = -1, echoed_at = 0;
  tt::SubscriberOptions<tn_msgs::PointCloud> opts;
  opts.qos = *qos;
  opts.on_sample = [&](const tn_msgs::PointCloud& c, const tt::ReceiveInfo&) {
    const tn::TimeNs now = steady.now();
    {
      std::lock_guard<std::mutex> lock(mu);
      echoed_stamp = c.header().stamp_ns();
      echoed_at = now;
    }
    cv.notify_one();
  };
  auto sub = tt::Subscriber<tn_msgs::PointCloud>::create(*participant, kPongTopic, std::move(opts));
  if (!sub) return failed(sub.status());
  if (!pub->wait_for_subscribers(1, 20.0) || !sub->wait_for_publishers(1, 20.0))
    return failed(tn::Error(tn::ErrorCode::kTimeout, "no `tn dds pong` matched within 20 s (domain ",
                            participant->domain_id(), ")"));

  tn_msgs::PointCloud msg;
  msg.header().frame_id("ping");
  msg.point_stride(4);
  msg.point_count(static_cast<std::uint32_t>(*size_kib) * 1024 / 16);
  msg.data().assign(static_cast<std::size_t>(msg.point_count()) * 4, 0.5f);
  const int warmup = 5;
  std::vector<double> rtt_us;
  int lost = 0;
  for (int i = 0; i < warmup + *count && !(*shutdown)->requested(); ++i) {
    if (i > 0 && *interval_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(*interval_ms));
    const tn::TimeNs sent = steady.now();
    msg.header().stamp_ns(sent);
    if (auto s = pub->publish(msg); !s.ok()) return failed(s);
    std::unique_lock<std::mutex> lock(mu);
    if (!cv.wait_for(lock, std::chrono::seconds(2), [&] { return echoed_stamp == sent; })) {
      ++lost;
      continue;
    }
    if (i >= warmup) rtt_us.push_back(static_cast<double>(echoed_at - sent) * 1e-3);
  }
  if (rtt_us.empty()) return failed(tn::Error(tn::ErrorCode::kFailed, "no round trip completed (", lost, " lost)"));
  std::sort(rtt_us.begin(), rtt_us.end());
  auto pct = [&](double p) { return rtt_us[std::min(rtt_us.size() - 1, static_cast<std::size_t>(p * rtt_us.size()))]; };
  std::printf(
      "ping %s, payload %d KiB (%zu bytes of points), qos %s: round trip us min %.1f median %.1f p90 %.1f "
      "p99 %.1f max %.1f (%zu samples, %d lost)\n",
      participant->profile_file().c_str(), *size_kib, msg.data().size() * sizeof(float), tt::to_string(*qos),
      rtt_us.front(), pct(0.5), pct(0.9), pct(0.99), rtt_us.back(), rtt_us.size(), lost);
  return lost == 0 ? kExitOk : kExitFailed;
}

int run_dds(int argc, char** argv) {
  if (int code = 0; tn::cli::subcommand_help(argc, argv, usage, code)) return code;
  const std::string sub = argv[1];
  std::set<std::string> flags = {"profile", "domain"};
  if (sub == "send-trajectory") {
    flags.insert({"count", "interval-ms", "plan-id", "wait-s", "dump"});
  } else if (sub == "recv-trajectory") {
    flags.insert({"count", "timeout-s", "dump"});
  } else if (sub == "pong") {
    flags.insert({"timeout-s", "qos"});
  } else if (sub == "ping") {
    flags.insert({"count", "size-kib", "interval-ms", "qos"});
  } else if (sub != "topics") {
    std::fprintf(stderr, "tn dds: unknown subcommand '%s' (try `tn dds --help`)\n", sub.c_str());
    return kExitBadInput;
  }
  auto args = tn::cli::Args::parse(argc - 1, argv + 1, flags, {"help"});
  if (!args) return bad_input(args.status());
  if (args->has("help")) {
    usage(stdout);
    return kExitOk;
  }
  if (!args->positional().empty())
    return bad_input(tn::InvalidArgument("unexpected argument '", args->positional().front(), "'"));
  if (sub == "send-trajectory") return send_trajectory(*args);
  if (sub == "recv-trajectory") return recv_trajectory(*args);
  if (sub == "pong") return pong(*args);
  if (sub == "ping") return ping(*args);
  return list_topics(*args);
}

}  // namespace

TN_COMMAND(dds, "DDS: send/receive sample trajectories (two-process demo), ping/pong latency, list topics", run_dds);
