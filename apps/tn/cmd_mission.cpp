// `tn mission`: check a mission file, or publish it to the running planner over DDS.
//   tn mission check FILE
//   tn mission send FILE [--wait-s S] [--hold] [--profile FILE] [--domain D]
// FILE is config/missions/*.yaml (format: tn/planner/receding.hpp, tn::planner::Mission), loaded
// and validated by tn::planner::load_mission: unknown keys, malformed YAML, missing or non-finite
// waypoints and out-of-range limits are exit 2 with one line naming file:line: field.
// `send` publishes it once on tn/mission (QoS class state: reliable, transient local, keep last 1),
// waits up to S s (default 10) for a subscriber and for its acknowledgment, then exits; with
// --hold it stays (until Ctrl-C) so a planner started later still receives it.
// Exit: 0 sent (and acknowledged), 1 no subscriber / not acknowledged in time, 2 bad input.
// Note: tn_msgs::Mission carries id, waypoints and speed limit; waypoint_radius and goal_radius
// of the file are not part of the message (the planner uses its defaults for them).
#include <cstdio>
#include <string>

#include "args.hpp"
#include "command.hpp"
#include "tn/core/clock.hpp"
#include "tn/planner/receding.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn/transport/topics.hpp"
#include "tn/transport/validate.hpp"

namespace {

using tn::cli::kExitBadInput;
using tn::cli::kExitFailed;
using tn::cli::kExitOk;
namespace tt = tn::transport;

int bad_input(const tn::Status& s) { return tn::cli::report("mission", kExitBadInput, s); }
int failed(const tn::Status& s) { return tn::cli::report("mission", kExitFailed, s); }

void usage(FILE* out) {
  std::fprintf(out,
               "usage: tn mission check FILE                 validate a mission file\n"
               "       tn mission send FILE [options]        validate it and publish it on %s\n"
               "  --wait-s S      wait up to S s for a subscriber and its acknowledgment (10; 0: do not wait)\n"
               "  --hold          stay until Ctrl-C so late subscribers get it (transient local)\n"
               "  --profile FILE  DDS profiles (default $TN_DDS_PROFILE or %s)\n"
               "  --domain D      DDS domain (default $TN_DDS_DOMAIN, else the profile's <domainId>, else 73)\n"
               "exit: 0 ok, 1 no subscriber / no acknowledgment in time, 2 bad file or option\n",
               std::string(tt::topics::kMission).c_str(), tt::kDefaultProfileFile);
}

std::string summary(const tn::planner::Mission& m) {
  const Eigen::Vector3d& g = m.waypoints.back();
  return tn::str("mission '", m.name, "' (id ", m.id, ", ", m.waypoints.size(), " waypoint",
                 m.waypoints.size() == 1 ? "" : "s", ", goal (", g.x(), ", ", g.y(), ", ", g.z(), ") m",
                 m.speed_limit_mps > 0 ? tn::str(", speed limit ", m.speed_limit_mps, " m/s") : std::string(), ")");
}

tn_msgs::Mission to_msg(const tn::planner::Mission& m, tn::TimeNs stamp_ns) {
  tn_msgs::Mission msg;
  msg.header().stamp_ns(stamp_ns);
  msg.header().frame_id("world");
  msg.mission_id(m.id);
  for (const auto& w : m.waypoints) {
    tn_msgs::Vector3 v;
    v.x(w.x());
    v.y(w.y());
    v.z(w.z());
    msg.waypoints().push_back(v);
  }
  msg.has_speed_limit(m.speed_limit_mps > 0);
  msg.speed_limit_mps(m.speed_limit_mps);
  return msg;
}

int send(const tn::cli::Args& args, const tn::planner::Mission& mission) {
  auto wait_s = args.number("wait-s", 10.0);
  if (!wait_s) return bad_input(wait_s.status());
  if (!(*wait_s >= 0 && *wait_s <= 3600))
    return bad_input(tn::InvalidArgument("--wait-s ", *wait_s, " is outside [0, 3600] s"));
  tt::ParticipantOptions po;
  po.profile_file = args.get("profile");
  auto domain = args.integer("domain", -1);
  if (!domain) return bad_input(domain.status());
  po.domain_id = *domain;
  po.name = "tn-mission";
  po.identity = "tn-gcs";  // DDS Security: the ground station, which may publish tn/mission

  const tn_msgs::Mission msg = to_msg(mission, tn::SystemClock().now());
  if (auto s = tt::validate(msg); !s.ok()) return bad_input(s);

  auto stop = tt::ShutdownFlag::install();
  if (!stop) return failed(stop.status());
  auto dp = tt::Participant::create(po);
  if (!dp) return bad_input(dp.status());
  auto pub = tt::Publisher<tn_msgs::Mission>::create(*dp, tt::topics::kMission);
  if (!pub) return failed(pub.status());
  const bool hold = args.has("hold");
  if (*wait_s > 0 && !pub->wait_for_subscribers(1, *wait_s) && !hold)
    return failed(tn::Error(tn::ErrorCode::kTimeout, "no subscriber of ", tt::topics::kMission, " within ", *wait_s,
                            " s (domain ", dp->domain_id(), "; is tn-planner running?); ", summary(mission),
                            " not sent"));
  if (auto s = pub->publish(msg); !s.ok()) return failed(s);
  if (*wait_s > 0 && pub->matched_subscribers() > 0) {
    if (auto s = pub->wait_for_acknowledgments(*wait_s); !s.ok()) return failed(s);
  }
  std::printf("tn mission: sent %s on %s to %d subscriber%s (domain %d)\n", summary(mission).c_str(),
              std::string(tt::topics::kMission).c_str(), pub->matched_subscribers(),
              pub->matched_subscribers() == 1 ? "" : "s", dp->domain_id());
  std::fflush(stdout);
  if (hold) {
    std::printf("tn mission: holding it for late subscribers until Ctrl-C\n");
    std::fflush(stdout);
    while (!(*stop)->wait_for(0.2)) {
    }
  }
  return kExitOk;
}

int run_mission(int argc, char** argv) {
  if (int code = 0; tn::cli::subcommand_help(argc, argv, usage, code)) return code;
  const std::string sub = argv[1];
  std::set<std::string> flags, bools = {"help"};
  if (sub == "send") {
    flags = {"wait-s", "profile", "domain"};
    bools.insert("hold");
  } else if (sub != "check") {
    std::fprintf(stderr, "tn mission: unknown subcommand '%s' (try `tn mission --help`)\n", sub.c_str());
    return kExitBadInput;
  }
  auto args = tn::cli::Args::parse(argc - 1, argv + 1, flags, bools);
  if (!args) return bad_input(args.status());
  if (args->has("help")) {
    usage(stdout);
    return kExitOk;
  }
  if (args->positional().size() != 1)
    return bad_input(
        tn::InvalidArgument("tn mission ", sub, " takes exactly one FILE (got ", args->positional().size(), ")"));
  auto mission = tn::planner::load_mission(args->positional()[0]);
  if (!mission) return bad_input(mission.status());
  if (sub == "check") {
    std::printf("tn mission: %s: %s is valid\n", args->positional()[0].c_str(), summary(*mission).c_str());
    return kExitOk;
  }
  return send(*args, *mission);
}

}  // namespace

TN_COMMAND(mission, "check a mission file, or publish it on tn/mission for the running planner", run_mission);
