// `tn replay FILE.mcap`: republishes a recording (tn record, tn fly --record) on the bus, each
// message's bytes exactly as recorded, paced by the recorded log times at --rate, so tn-mapper /
// tn-planner can be re-run on a real or simulated flight.
//   tn replay FILE.mcap [--topics a,b] [--rate R] [--start-delay S] [--profile F] [--domain D] [--quiet]
// Each channel is published with the QoS class of its topic (kTopics) or, for a foreign topic, the
// reliability/durability recorded in its channel metadata; the type name is the recorded one
// (dds.type, else the schema name). Streaming: one chunk in memory at a time.
// Exit: 0 all published, 1 a publish failed or the file is corrupt past the start, 2 bad input.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "args.hpp"
#include "command.hpp"
#include "tn/record/reader.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/raw.hpp"
#include "tn/transport/shutdown.hpp"

namespace {

using tn::cli::kExitBadInput;
using tn::cli::kExitFailed;
using tn::cli::kExitOk;
namespace tt = tn::transport;
namespace rec = tn::record;

constexpr const char* kHelp =
    "usage: tn replay FILE.mcap [options]\n"
    "\n"
    "Publishes the messages of a recording (tn record / tn fly --record) again, bytes as recorded, in\n"
    "file order, paced by their log times: message k goes out (log_k - log_0) / R s after the first.\n"
    "A recording made at SITL rate_factor 0.5 replays at the same wall speed with --rate 1. tn-driver's\n"
    "replay backend (config/driver.yaml backend: replay) replays the driver's topics paced by sim time.\n"
    "\n"
    "options:\n"
    "  --topics a,b,...   only these channels (each must be in the file; default: all)\n"
    "  --rate R           speed factor on the recorded timing, (0, 100] (default 1)\n"
    "  --start-delay S    wall seconds before the first message, [0, 60] (default 1: discovery)\n"
    "  --profile FILE     DDS profiles (default $TN_DDS_PROFILE or config/dds/threadneedle.xml)\n"
    "  --domain D         DDS domain (default $TN_DDS_DOMAIN, else the profile's <domainId>, else 73)\n"
    "  --quiet            no progress line\n"
    "\n"
    "Last stdout line: REPLAY {\"file\": ..., \"published\": N, \"topics\": {...}, \"errors\": E}.\n"
    "exit: 0 ok, 1 a publish failed or the file is corrupt after the start, 2 bad input\n";

int bad_input(const tn::Status& s) { return tn::cli::report("replay", kExitBadInput, s); }

std::string meta(const rec::Channel& c, const std::string& key) {
  auto it = c.metadata.find(key);
  return it == c.metadata.end() ? std::string() : it->second;
}

int run_replay(int argc, char** argv) {
  auto args =
      tn::cli::Args::parse(argc, argv, {"topics", "rate", "start-delay", "profile", "domain"}, {"quiet", "help"});
  if (!args) return bad_input(args.status());
  if (args->has("help")) {
    std::fputs(kHelp, stdout);
    return kExitOk;
  }
  if (args->positional().size() != 1)
    return bad_input(tn::InvalidArgument("give one recording: tn replay FILE.mcap [options] (see --help)"));
  const std::string path = args->positional()[0];
  auto rate = args->number("rate", 1.0);
  auto delay = args->number("start-delay", 1.0);
  auto domain = args->integer("domain", -1);
  for (const tn::Status* s : {&rate.status(), &delay.status(), &domain.status()})
    if (!s->ok()) return bad_input(*s);
  if (!(*rate > 0 && *rate <= 100)) return bad_input(tn::InvalidArgument("--rate ", *rate, " is outside (0, 100]"));
  if (!(*delay >= 0 && *delay <= 60))
    return bad_input(tn::InvalidArgument("--start-delay ", *delay, " is outside [0, 60] s"));
  const bool quiet = args->has("quiet");

  auto reader = rec::Reader::open(path);
  if (!reader) return bad_input(reader.status());
  auto summary = (*reader)->read_summary();
  if (!summary)
    return bad_input(tn::Error(summary.status().code(), summary.status().message(), " (`tn record repair ", path,
                               " OUT.mcap` rewrites the complete chunks of an unfinished recording)"));
  std::set<std::string> want;
  if (args->has("topics")) {
    std::stringstream ss(args->get("topics"));
    std::string t;
    while (std::getline(ss, t, ','))
      if (!t.empty()) want.insert(t);
    if (want.empty()) return bad_input(tn::InvalidArgument("--topics is empty"));
    for (const auto& w : want) {
      bool found = false;
      for (const auto& [id, c] : summary->channels) found |= c.topic == w;
      if (!found) {
        std::string have;
        for (const auto& [id, c] : summary->channels) have += (have.empty() ? "" : ", ") + c.topic;
        return bad_input(tn::InvalidArgument(path, ": --topics ", w, ": the recording has no such channel (it has: ",
                                             have.empty() ? "none" : have, ")"));
      }
    }
  }

  auto stop = tt::ShutdownFlag::install();
  if (!stop) return bad_input(stop.status());
  tt::ParticipantOptions po;
  po.profile_file = args->get("profile");
  po.domain_id = *domain;
  po.name = "tn-replay";
  po.identity = "tn-driver";  // DDS Security: it plays the driver's topics
  auto dp = tt::Participant::create(po);
  if (!dp) return bad_input(dp.status());

  // One raw writer per selected channel.
  std::map<std::uint16_t, tt::RawPublisher> pubs;
  std::map<std::uint16_t, std::uint64_t> count;
  for (const auto& [id, c] : summary->channels) {
    if (!want.empty() && !want.count(c.topic)) continue;
    if (c.message_encoding != "cdr") {
      std::fprintf(stderr, "tn replay: %s: channel %s has message encoding '%s', not cdr: skipped\n", path.c_str(),
                   c.topic.c_str(), c.message_encoding.c_str());
      continue;
    }
    std::string type = meta(c, "dds.type");
    if (type.empty() && summary->schemas.count(c.schema_id)) type = summary->schemas.at(c.schema_id).name;
    if (type.empty())
      return bad_input(tn::InvalidArgument(path, ": channel ", id, " (", c.topic,
                                           ") has neither dds.type metadata nor a schema: its DDS type is unknown"));
    const tt::QosClass qos = tt::replay_qos_class(c.topic, meta(c, "dds.reliability") == "reliable",
                                                  meta(c, "dds.durability") == "transient-local");
    auto p = tt::RawPublisher::create(*dp, c.topic, type, qos);
    if (!p) return bad_input(p.status());
    pubs.emplace(id, std::move(*p));
    count[id] = 0;
  }
  if (pubs.empty()) return bad_input(tn::InvalidArgument(path, ": no cdr channel to replay"));
  const auto& st = summary->statistics;
  if (!quiet)
    std::fprintf(stderr, "tn replay: %s: %zu channels, %llu messages over %.1f s, rate %.3g, domain %d\n", path.c_str(),
                 pubs.size(), static_cast<unsigned long long>(st ? st->message_count : 0),
                 st && st->message_end_time > st->message_start_time
                     ? static_cast<double>(st->message_end_time - st->message_start_time) * 1e-9
                     : 0.0,
                 *rate, dp->domain_id());

  const auto dur = [](double s) {
    return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
  };
  const auto wall0 = std::chrono::steady_clock::now() + dur(*delay);
  while (!(*stop)->requested() && std::chrono::steady_clock::now() < wall0) (*stop)->wait_for(0.01);
  rec::MessageView m;
  bool have_first = false;
  std::uint64_t log0 = 0, published = 0, errors = 0, last_log = 0;
  tn::Status read_error;
  auto next_print = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (!(*stop)->requested()) {
    auto more = (*reader)->next(m);
    if (!more) {
      read_error = more.status();
      break;
    }
    if (!*more) break;
    auto p = pubs.find(m.channel_id);
    if (p == pubs.end()) continue;
    if (!have_first) {
      have_first = true;
      log0 = m.log_time;
    }
    last_log = std::max(last_log, m.log_time);
    const double t = static_cast<double>(std::max(m.log_time, log0) - log0) * 1e-9 / *rate;
    const auto when = wall0 + dur(t);
    while (!(*stop)->requested() && std::chrono::steady_clock::now() < when)
      std::this_thread::sleep_until(std::min(when, std::chrono::steady_clock::now() + std::chrono::milliseconds(50)));
    if ((*stop)->requested()) break;
    if (auto s = p->second.publish(m.data, m.size); s.ok()) {
      ++published;
      ++count[m.channel_id];
    } else if (errors++ % 1000 == 0) {
      std::fprintf(stderr, "tn replay: %s\n", s.message().c_str());
    }
    if (!quiet && std::chrono::steady_clock::now() >= next_print) {
      next_print += std::chrono::seconds(1);
      std::fprintf(stderr, "tn replay: %6.1f s of the recording, %llu messages published\n",
                   static_cast<double>(last_log - log0) * 1e-9, static_cast<unsigned long long>(published));
    }
  }
  // Reliable readers get everything before we go; best-effort ones a moment to drain.
  for (auto& [id, p] : pubs) (void)p.wait_for_acknowledgments(0.5);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  std::ostringstream js;
  js << "{\"file\": \"" << path << "\", \"published\": " << published << ", \"errors\": " << errors
     << ", \"topics\": {";
  bool first = true;
  for (const auto& [id, n] : count) {
    js << (first ? "" : ", ") << '"' << summary->channels.at(id).topic << "\": " << n;
    first = false;
  }
  js << "}, \"stopped\": " << ((*stop)->requested() ? "true" : "false") << "}";
  if (!read_error.ok()) std::fprintf(stderr, "tn replay: %s\n", read_error.message().c_str());
  if (!quiet)
    std::fprintf(stderr, "tn replay: %s: %llu messages published (%llu errors)%s\n", path.c_str(),
                 static_cast<unsigned long long>(published), static_cast<unsigned long long>(errors),
                 (*stop)->requested() ? ", stopped by a signal" : "");
  std::printf("REPLAY %s\n", js.str().c_str());
  std::fflush(stdout);
  if (!read_error.ok()) return have_first ? kExitFailed : kExitBadInput;
  return errors == 0 ? kExitOk : kExitFailed;
}

}  // namespace

TN_COMMAND(replay, "republish an MCAP recording on the bus (bytes as recorded, paced by log time)", run_replay);
