// sec_probe: a participant that tries to command the stack and to read it, for the DDS Security
// tests (test_ops_dds_security). Its profile, security directory and identity come from the
// environment like every tn participant's ($TN_DDS_PROFILE, $TN_DDS_SECURITY_DIR, $TN_DDS_IDENTITY):
// a plain profile makes it a participant without credentials, a foreign security directory one
// with a certificate from another CA, a real identity a legitimate one (the tests' controls).
//   sec_probe --seconds S [--control] [--mission ID] [--trajectory ID] [--odometry]
// For S seconds it publishes at 20 Hz what it was asked to (a tn/control command at full thrust, a
// tn/mission with id ID, a tn/trajectory with plan id ID) and counts tn/odometry samples. Prints
//   PROBE {"participant": true, "created": {"tn/control": true, ...}, "matched": {"tn/control": 0, ...},
//          "odometry_samples": N, "odometry_matched": M}
// Exit 0 when it ran (whatever was refused), 2 on bad arguments, 3 when no participant could be made.
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <thread>

#include "tn/transport/msgs.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/trajectory_msg.hpp"

namespace tt = tn::transport;

int main(int argc, char** argv) {
  double seconds = 3;
  bool control = false, odometry = false;
  std::optional<std::uint64_t> mission, trajectory;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (a == "--seconds") {
      const char* v = next();
      if (!v) return 2;
      seconds = std::atof(v);
    } else if (a == "--control") {
      control = true;
    } else if (a == "--odometry") {
      odometry = true;
    } else if (a == "--mission" || a == "--trajectory") {
      const char* v = next();
      if (!v) return 2;
      (a == "--mission" ? mission : trajectory) = std::strtoull(v, nullptr, 10);
    } else {
      std::fprintf(stderr, "sec_probe: unknown argument '%s'\n", a.c_str());
      return 2;
    }
  }
  tt::ParticipantOptions po;
  po.name = "sec-probe";
  auto dp = tt::Participant::create(po);
  if (!dp) {
    std::fprintf(stderr, "sec_probe: %s\n", dp.status().message().c_str());
    std::printf("PROBE {\"participant\": false}\n");
    return 3;
  }
  std::map<std::string, bool> created;
  std::optional<tt::Publisher<tn_msgs::ControlCommand>> pc;
  std::optional<tt::Publisher<tn_msgs::Mission>> pm;
  std::optional<tt::Publisher<tn_msgs::Trajectory>> pt;
  auto make = [&](auto& slot, auto&& made, const char* topic) {
    created[topic] = made.ok();
    if (made.ok())
      slot.emplace(std::move(*made));
    else
      std::fprintf(stderr, "sec_probe: %s: %s\n", topic, made.status().message().c_str());
  };
  if (control) make(pc, tt::Publisher<tn_msgs::ControlCommand>::create(*dp, tt::topics::kControl), "tn/control");
  if (mission) make(pm, tt::Publisher<tn_msgs::Mission>::create(*dp, tt::topics::kMission), "tn/mission");
  if (trajectory) make(pt, tt::Publisher<tn_msgs::Trajectory>::create(*dp, tt::topics::kTrajectory), "tn/trajectory");
  std::atomic<std::uint64_t> odom{0};
  std::optional<tt::Subscriber<tn_msgs::Odometry>> so;
  if (odometry) {
    tt::SubscriberOptions<tn_msgs::Odometry> o;
    o.on_sample = [&](const tn_msgs::Odometry&, const tt::ReceiveInfo&) { ++odom; };
    auto s = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry, o);
    created["tn/odometry"] = s.ok();
    if (s.ok())
      so.emplace(std::move(*s));
    else
      std::fprintf(stderr, "sec_probe: tn/odometry: %s\n", s.status().message().c_str());
  }

  tn_msgs::ControlCommand cmd;
  cmd.header().frame_id("body");
  cmd.thrust_mps2(30.0);  // full thrust: what an attacker would send
  tn_msgs::Mission mis;
  mis.header().frame_id("world");
  mis.mission_id(mission.value_or(0));
  tn_msgs::Vector3 w;
  w.x(5.0);
  w.y(0.0);
  w.z(1.5);
  mis.waypoints({w});
  std::optional<tn_msgs::Trajectory> traj;
  if (trajectory) {
    tn::traj::Trajectory t;
    tn::traj::Piece p;
    p.duration = 1.0;
    p.coeffs.setZero();
    p.coeffs(2, 0) = 1.0;  // hold (0, 0, 1)
    t.append(p);
    tt::TrajectoryMeta meta;
    meta.plan_id = *trajectory;
    auto m = tt::to_msg(t, meta);
    if (m) traj = *m;
  }
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(seconds)) {
    const auto now =
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
            .count();
    cmd.header().stamp_ns(now);
    mis.header().stamp_ns(now);
    if (pc) (void)pc->publish(cmd);
    if (pm) (void)pm->publish(mis);
    if (pt && traj) {
      traj->header().stamp_ns(now);
      (void)pt->publish(*traj);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::string c, m;
  for (const auto& [topic, ok] : created)
    c += (c.empty() ? "" : ", ") + ("\"" + topic + "\": " + (ok ? "true" : "false"));
  auto matched = [&](const char* topic, int n) {
    m += (m.empty() ? "" : ", ") + ("\"" + std::string(topic) + "\": " + std::to_string(n));
  };
  if (pc) matched("tn/control", pc->matched_subscribers());
  if (pm) matched("tn/mission", pm->matched_subscribers());
  if (pt) matched("tn/trajectory", pt->matched_subscribers());
  std::printf(
      "PROBE {\"participant\": true, \"created\": {%s}, \"matched\": {%s}, \"odometry_samples\": %llu, "
      "\"odometry_matched\": %d}\n",
      c.c_str(), m.c_str(), static_cast<unsigned long long>(odom.load()), so ? so->matched_publishers() : 0);
  std::fflush(stdout);
  return 0;
}
