// tn-driver: the sensor/actuator shim of the stack. Backend `replay` plays the driver's topics of an
// MCAP recording (`tn record`, `tn fly --record`) paced by their sim stamps at rate_factor. Backend
// `sim`: runs tn::sim::DriverCore —
// the quadrotor, its LiDAR, IMU and odometry in the world mesh — on the sim clock, paced against the steady clock at
// `rate_factor` (1 real time, 0.5 half speed).
//
//   tn-driver --config config/driver.yaml [--world FILE.stl] [--vehicle config/vehicle.yaml]
//             [--profile FILE.xml] [--domain N] [--start x,y,z] [--rate-factor F] [--log-level L]
//             [--replay FILE.mcap]
//
// Subscribes tn/control (ControlCommand; validated; zero-order hold; failsafe in driver_core.hpp).
// Publishes tn/imu (200 Hz), tn/odometry (100 Hz), tn/ground_truth (100 Hz), tn/lidar/points
// (10 Hz, float32 x y z intensity in frame "lidar" at the pose of the odometry sample with the same
// stamp), tn/clock (200 Hz of sim time; rate_factor 0 while paused), tn/sim/contact (when a
// contact of the body with the mesh begins) and tn/heartbeat (node "tn-driver", detail
// "sim_t=… contacts=… cmd=…"). With `wait_for_first_command` the clock stays
// paused at the start and the start state is published (ground truth on tn/odometry and
// tn/ground_truth, 50 Hz wall) until the first command arrives, so the tracker can start later.
// Contacts of the body ellipsoid with the mesh are logged as they begin and counted; at exit the
// driver prints them and one machine-readable line on stdout:
//   DRIVER {"sim_time_s": 12.3, "contacts": 0, "commands": 1234, "stale_episodes": 0, ...,
//           "published": {"tn/clock": N, ...}}   (every sample written per topic, paused phase included)
// SIGINT/SIGTERM end it cleanly (DDS entities deleted, /dev/shm released). Exit 0 ok, 1 failure,
// 2 bad input.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "args.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/log.hpp"
#include "tn/core/log_journal.hpp"
#include "tn/core/realtime.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/mesh.hpp"
#include "tn/node/daemon.hpp"
#include "tn/record/reader.hpp"
#include "tn/sim/driver_core.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/raw.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn/transport/topics.hpp"
#include "tn/transport/validate.hpp"

namespace {

namespace tt = tn::transport;
using SteadyTime = std::chrono::steady_clock::time_point;
constexpr const char* kNode = "tn-driver";

int fail(int code, const tn::Status& s) { return tn::node::fail("tn-driver", code, s); }

void usage(FILE* out) {
  std::fprintf(out,
               "usage: tn-driver --config config/driver.yaml [options]\n"
               "  --world FILE.stl      world mesh (overrides `world`; empty world if neither)\n"
               "  --vehicle FILE.yaml   vehicle (default $TN_VEHICLE or config/vehicle.yaml)\n"
               "  --start x,y,z         start position [m] (overrides start.position)\n"
               "  --rate-factor F       sim seconds per wall second, (0, 10] (overrides rate_factor)\n"
               "  --profile FILE.xml    DDS profiles (default $TN_DDS_PROFILE or config/dds/threadneedle.xml)\n"
               "  --domain N            DDS domain (default $TN_DDS_DOMAIN, else the profile's <domainId>, else 73)\n"
               "  --log-level L         debug|info|warn|error (info)\n"
               "  --replay FILE.mcap    backend replay of this recording (overrides backend and replay.file)\n"
               "  --check-config        read and check the config and vehicle files, then exit (0: valid)\n"
               "Recording: `tn record FILE.mcap` (every topic on the bus) or `tn fly --record FILE.mcap`.\n");
}

using tn::node::resolve_path;

/// The last command received on tn/control (written on a DDS thread).
struct CommandSlot {
  std::mutex mu;
  tn::sim::DriverCommand cmd;
  tn::TimeNs stamp_ns = 0;  ///< The command's header stamp (the tracker's tn clock = sim time).
  std::uint64_t seq = 0;
};

tn::sim::DriverCommand::Mode to_mode(tn_msgs::ControlMode m) {
  switch (m) {
    case tn_msgs::CONTROL_MODE_DISARMED:
      return tn::sim::DriverCommand::Mode::kDisarmed;
    case tn_msgs::CONTROL_MODE_IDLE:
      return tn::sim::DriverCommand::Mode::kIdle;
    case tn_msgs::CONTROL_MODE_RATES:
      return tn::sim::DriverCommand::Mode::kRates;
    case tn_msgs::CONTROL_MODE_EMERGENCY:
      return tn::sim::DriverCommand::Mode::kEmergency;
  }
  return tn::sim::DriverCommand::Mode::kEmergency;
}

/// Samples written per topic (for the DRIVER line: what a recording of the flight must hold).
struct PublishCounts {
  std::map<std::string, std::uint64_t> n;
  void count(std::string_view topic, const tn::Status& s) {
    if (s.ok()) ++n[std::string(topic)];
  }
  std::string json() const {
    std::string out = "{";
    for (const auto& [t, c] : n) out += tn::str(out.size() > 1 ? ", " : "", "\"", t, "\": ", c);
    return out + "}";
  }
};

/// Publishes what the simulator emits, reusing one message per topic.
class Publishers final : public tn::sim::DriverSink {
 public:
  std::optional<tt::Publisher<tn_msgs::Imu>> imu;
  std::optional<tt::Publisher<tn_msgs::Odometry>> odom, truth;
  std::optional<tt::Publisher<tn_msgs::PointCloud>> lidar;
  std::optional<tt::Publisher<tn_msgs::SimClock>> clock;
  std::optional<tt::Publisher<tn_msgs::SimContact>> contact;
  std::uint64_t contacts = 0;
  std::uint64_t publish_errors = 0;
  PublishCounts counts;

  void on_imu(const tn::sim::ImuSample& s) override {
    tt::fill_imu(s.stamp, s.angular_velocity, s.linear_acceleration, nullptr, imu_msg_);
    check(tt::topics::kImu, imu->publish(imu_msg_));
  }
  void on_odometry(const tn::sim::OdometrySample& s) override {
    tt::OdometryFields f;
    f.stamp_ns = s.stamp;
    f.position = s.position;
    f.orientation = s.orientation;
    f.linear_velocity = s.linear_velocity;
    f.angular_velocity = s.angular_velocity;
    f.pose_variance = s.pose_variance;
    f.twist_variance = s.twist_variance;
    tt::fill_odometry(f, "world", "body", odom_msg_);
    check(tt::topics::kOdometry, odom->publish(odom_msg_));
  }
  void on_lidar(const tn::sim::LidarScan& scan) override {
    static_assert(sizeof(tn::sim::LidarPoint) == 4 * sizeof(float), "LidarPoint must be 4 packed floats");
    tt::fill_point_cloud(scan.stamp, "lidar", reinterpret_cast<const float*>(scan.points.data()),
                         static_cast<std::uint32_t>(scan.points.size()), 4, cloud_msg_);
    check(tt::topics::kLidarPoints, lidar->publish(cloud_msg_));
  }
  void on_ground_truth(tn::TimeNs t, const tn::sim::QuadState& s) override { publish_truth(t, s, false); }
  void on_contact(const tn::sim::ContactEvent& e) override {
    ++contacts;
    tn::log::warn("CONTACT #", contacts, " at t = ", tn::ns_to_s(e.begin_ns), " s: body at (", e.position.x(), ", ",
                  e.position.y(), ", ", e.position.z(), ") m, mesh point (", e.point.x(), ", ", e.point.y(), ", ",
                  e.point.z(), ") m, speed ", e.velocity.norm(), " m/s, triangle ", e.triangle);
    contact_msg_.header().stamp_ns(e.begin_ns);
    contact_msg_.header().frame_id("world");
    contact_msg_.index(contacts);
    contact_msg_.position(tt::to_msg(e.position));
    contact_msg_.mesh_point(tt::to_msg(e.point));
    contact_msg_.velocity(tt::to_msg(e.velocity));
    contact_msg_.triangle(e.triangle);
    check(tt::topics::kSimContact, contact->publish(contact_msg_));
  }
  void on_clock(tn::TimeNs t) override { publish_clock(t, rate_factor); }

  void publish_clock(tn::TimeNs t, double rate) {
    tt::fill_clock(t, rate, clock_msg_);
    check(tt::topics::kClock, clock->publish(clock_msg_));
  }
  /// Ground truth (and, while paused, the same state on tn/odometry).
  void publish_truth(tn::TimeNs t, const tn::sim::QuadState& s, bool also_odometry) {
    tt::OdometryFields f;
    f.stamp_ns = t;
    f.position = s.p;
    f.orientation = s.q;
    f.linear_velocity = s.v;
    f.angular_velocity = s.w;
    tt::fill_odometry(f, "world", "body", truth_msg_);
    check(tt::topics::kGroundTruth, truth->publish(truth_msg_));
    if (also_odometry) check(tt::topics::kOdometry, odom->publish(truth_msg_));
  }

  double rate_factor = 1.0;

 private:
  void check(std::string_view topic, const tn::Status& s) {
    counts.count(topic, s);
    if (s.ok()) return;
    if (publish_errors++ % 1000 == 0) tn::log::warn(s.message());
  }
  tn_msgs::Imu imu_msg_;
  tn_msgs::Odometry odom_msg_, truth_msg_;
  tn_msgs::PointCloud cloud_msg_;
  tn_msgs::SimClock clock_msg_;
  tn_msgs::SimContact contact_msg_;
};

/// The topics the replay backend plays (what the sim backend publishes, heartbeats aside).
constexpr std::string_view kReplayTopics[] = {tt::topics::kClock,       tt::topics::kImu,
                                              tt::topics::kOdometry,    tt::topics::kGroundTruth,
                                              tt::topics::kLidarPoints, tt::topics::kSimContact};

/// The sim stamp of a recorded sample of one of kReplayTopics (its header's, or SimClock's own).
tn::Expected<tn::TimeNs> sim_stamp(std::string_view topic, const std::uint8_t* data, std::size_t size) {
  auto decode = [&](auto& msg) -> tn::Status { return tt::from_cdr(data, size, msg); };
  if (topic == tt::topics::kClock) {
    tn_msgs::SimClock m;
    TN_RETURN_IF_ERROR(decode(m));
    return static_cast<tn::TimeNs>(m.stamp_ns());
  }
  if (topic == tt::topics::kImu) {
    tn_msgs::Imu m;
    TN_RETURN_IF_ERROR(decode(m));
    return static_cast<tn::TimeNs>(m.header().stamp_ns());
  }
  if (topic == tt::topics::kOdometry || topic == tt::topics::kGroundTruth) {
    tn_msgs::Odometry m;
    TN_RETURN_IF_ERROR(decode(m));
    return static_cast<tn::TimeNs>(m.header().stamp_ns());
  }
  if (topic == tt::topics::kLidarPoints) {
    tn_msgs::PointCloud m;
    TN_RETURN_IF_ERROR(decode(m));
    return static_cast<tn::TimeNs>(m.header().stamp_ns());
  }
  tn_msgs::SimContact m;
  TN_RETURN_IF_ERROR(decode(m));
  return static_cast<tn::TimeNs>(m.header().stamp_ns());
}

/// Backend replay: publishes the driver's topics of an MCAP recording in file order, paced by their
/// sim stamps at rate_factor (tn/clock re-stamped with the replay's rate; every other sample's bytes
/// exactly as recorded), then exits 0. Streaming: one chunk in memory at a time.
int run_replay(const tn::sim::DriverOptions& opt, const tn::cli::Args& args) {
  const std::string file = resolve_path(opt.replay_file);
  auto reader = tn::record::Reader::open(file);
  if (!reader) return fail(2, reader.status());
  auto summary = (*reader)->read_summary();
  if (!summary)
    return fail(2, tn::Error(summary.status().code(), summary.status().message(),
                             " (replay.file must be a finished recording; `tn record repair` finishes a cut one)"));
  std::map<std::uint16_t, std::string_view> channel_topic;  // channels to play
  std::map<std::string_view, std::uint64_t> in_file;
  for (const auto& [id, c] : summary->channels)
    for (std::string_view t : kReplayTopics)
      if (c.topic == t) {
        if (c.message_encoding != "cdr")
          return fail(2, tn::InvalidArgument(file, ": channel ", c.topic, " has message encoding '", c.message_encoding,
                                             "', not cdr"));
        const auto md = c.metadata.find("dds.type");
        const auto known = tt::find_topic(t);
        if (md != c.metadata.end() && known && md->second != known->type_name)
          return fail(
              2, tn::InvalidArgument(file, ": channel ", c.topic, " carries ", md->second, ", not ", known->type_name));
        channel_topic[id] = t;
        in_file[t] = summary->statistics ? summary->statistics->channel_message_counts[id] : 0;
      }
  std::uint64_t total = 0;
  for (const auto& [t, n] : in_file) total += n;
  if (total == 0)
    return fail(2, tn::InvalidArgument(file, ": holds no samples of the driver's topics (tn/clock, tn/imu, ",
                                       "tn/odometry, tn/ground_truth, tn/lidar/points, tn/sim/contact)"));
  auto stop = tt::ShutdownFlag::install();
  if (!stop) return fail(1, stop.status());
  tt::ParticipantOptions popt;
  popt.profile_file = args.get("profile");
  auto domain = args.integer("domain", -1);
  if (!domain) return fail(2, domain.status());
  popt.domain_id = *domain;
  popt.name = kNode;
  auto dp = tt::Participant::create(popt);
  if (!dp) return fail(2, dp.status());
  auto clock = tt::Publisher<tn_msgs::SimClock>::create(*dp, tt::topics::kClock);
  auto hb_pub = tt::Publisher<tn_msgs::Heartbeat>::create(*dp, tt::topics::kHeartbeat);
  if (!clock) return fail(1, clock.status());
  if (!hb_pub) return fail(1, hb_pub.status());
  std::map<std::string_view, tt::RawPublisher> raw;
  for (std::string_view t : kReplayTopics) {
    if (t == tt::topics::kClock || !in_file.count(t)) continue;
    const auto known = tt::find_topic(t);
    auto p = tt::RawPublisher::create(*dp, std::string(t), std::string(known->type_name), known->qos);
    if (!p) return fail(1, p.status());
    raw.emplace(t, std::move(*p));
  }
  std::string listing;
  for (const auto& [t, n] : in_file) listing += tn::str(listing.empty() ? "" : ", ", t, " ", n);
  tn::log::info("backend replay: '", file, "': ", total, " samples (", listing, "), rate_factor ", opt.rate_factor,
                ", first sample after ", opt.replay_start_delay_s, " s");
  tn::node::notify("READY=1");
  tn_msgs::Heartbeat hb;
  std::uint64_t hb_seq = 0, published = 0, errors = 0;
  std::map<std::string_view, std::uint64_t> sent;
  tn::TimeNs now_stamp = 0;
  auto heartbeat = [&](tn_msgs::NodeState state) {
    tt::fill_heartbeat(now_stamp, kNode, state, hb_seq++, tn::str("replay ", published, "/", total), hb);
    (void)hb_pub->publish(hb);
    tn::node::notify("WATCHDOG=1");
  };
  const auto dur = [](double s) {
    return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
  };
  SteadyTime next_hb = std::chrono::steady_clock::now();
  const SteadyTime wall_start = std::chrono::steady_clock::now() + dur(opt.replay_start_delay_s);
  while (!(*stop)->requested() && std::chrono::steady_clock::now() < wall_start) {
    if (std::chrono::steady_clock::now() >= next_hb) {
      heartbeat(tn_msgs::NODE_STATE_STARTING);
      next_hb += dur(opt.heartbeat_period_s);
    }
    (*stop)->wait_for(0.01);
  }
  bool have_t0 = false;
  tn::TimeNs t0 = 0;
  tn_msgs::SimClock clock_msg;
  tn::record::MessageView m;
  tn::Status bad;
  tn::node::install_stall_hook();
  while (!(*stop)->requested()) {
    auto more = (*reader)->next(m);
    if (!more) {
      bad = more.status();
      break;
    }
    if (!*more) break;
    const auto ct = channel_topic.find(m.channel_id);
    if (ct == channel_topic.end()) continue;
    const std::string_view topic = ct->second;
    auto stamp = sim_stamp(topic, m.data, m.size);
    if (!stamp) {
      bad = tn::InvalidArgument(file, ": ", topic, " message at log time ", m.log_time, ": ", stamp.status().message());
      break;
    }
    if (!have_t0) {
      have_t0 = true;
      t0 = *stamp;
    }
    now_stamp = std::max(now_stamp, *stamp);  // pacing never goes back
    tn::node::maybe_stall(kNode);
    std::this_thread::sleep_until(wall_start +
                                  dur(tn::ns_to_s(std::max<tn::TimeNs>(0, now_stamp - t0)) / opt.rate_factor));
    tn::Status s;
    if (topic == tt::topics::kClock) {
      s = tt::from_cdr(m.data, m.size, clock_msg);
      if (s.ok()) {
        clock_msg.rate_factor(clock_msg.rate_factor() > 0 ? opt.rate_factor : 0.0);
        s = clock->publish(clock_msg);
      }
    } else {
      s = raw.at(topic).publish(m.data, m.size);
    }
    if (s.ok()) {
      ++published;
      ++sent[topic];
    } else if (errors++ % 1000 == 0) {
      tn::log::warn(s.message());
    }
    if (std::chrono::steady_clock::now() >= next_hb) {
      heartbeat(tn_msgs::NODE_STATE_RUNNING);
      next_hb = std::max(next_hb + dur(opt.heartbeat_period_s), std::chrono::steady_clock::now());
    }
  }
  tn::node::notify("STOPPING=1");
  heartbeat(tn_msgs::NODE_STATE_STOPPING);
  (void)hb_pub->wait_for_acknowledgments(0.5);
  for (auto& [t, p] : raw) (void)p.wait_for_acknowledgments(0.5);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let best-effort readers drain
  if (!bad.ok()) tn::log::error(bad.message());
  tn::log::info("replay ", (*stop)->requested() ? "stopped" : (bad.ok() ? "finished" : "failed"), ": ", published,
                " of ", total, " samples published (", errors, " publish errors)");
  std::string per_topic = "{";
  for (const auto& [t, n] : sent) per_topic += tn::str(per_topic.size() > 1 ? ", " : "", "\"", t, "\": ", n);
  per_topic += "}";
  std::printf("REPLAY {\"samples\": %llu, \"published\": %llu, \"lidar\": %llu, \"odometry\": %llu, \"topics\": %s}\n",
              static_cast<unsigned long long>(total), static_cast<unsigned long long>(published),
              static_cast<unsigned long long>(sent[tt::topics::kLidarPoints]),
              static_cast<unsigned long long>(sent[tt::topics::kOdometry]), per_topic.c_str());
  std::fflush(stdout);
  if (!bad.ok()) return published == 0 ? 2 : 1;
  return errors == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  tn::log::set_name(kNode);
  auto args = tn::cli::Args::parse(
      argc, argv, {"config", "world", "vehicle", "profile", "domain", "start", "rate-factor", "log-level", "replay"},
      {"help", "check-config"});
  if (!args) return fail(2, args.status());
  if (args->has("help")) {
    usage(stdout);
    return 0;
  }
  if (!args->positional().empty())
    return fail(2, tn::InvalidArgument("unexpected argument '", args->positional()[0], "'"));
  if (args->has("log-level")) {
    auto lvl = tn::log::parse_level(args->get("log-level"));
    if (!lvl) return fail(2, lvl.status());
    tn::log::set_level(*lvl);
  }

  // --- configuration
  const std::string vehicle_path = args->has("vehicle") ? args->get("vehicle") : tn::default_vehicle_config_path();
  auto vehicle = tn::load_vehicle_config(vehicle_path);
  if (!vehicle) return fail(2, vehicle.status());
  tn::sim::DriverOptions opt;
  const std::string config_path = resolve_path(args->get("config", "config/driver.yaml"));
  {
    auto root = tn::ConfigNode::load_file(config_path);
    if (!root) return fail(2, root.status());
    if (auto s = opt.load(*root); !s.ok()) return fail(2, s);
    if (auto s = root->finish(); !s.ok()) return fail(2, s);
  }
  if (args->has("world")) opt.world_file = args->get("world");
  if (args->has("start")) {
    auto p = args->vec3("start");
    if (!p) return fail(2, p.status());
    opt.start_position = *p;
  }
  if (args->has("rate-factor")) {
    auto r = args->number("rate-factor", opt.rate_factor);
    if (!r) return fail(2, r.status());
    if (!(*r > 0 && *r <= 10)) return fail(2, tn::InvalidArgument("--rate-factor = ", *r, " is outside (0, 10]"));
    opt.rate_factor = *r;
  }
  if (!opt.record_file.empty())
    return fail(2, tn::InvalidArgument(config_path, ": record: the driver no longer writes recordings (its TNREC01 ",
                                       "format is gone): run `tn record FILE.mcap` beside it, or `tn fly --record "
                                       "FILE.mcap`; replay those with backend: replay"));
  if (args->has("replay")) {
    opt.backend = "replay";
    opt.replay_file = args->get("replay");
  }
  if (args->has("check-config")) return 0;  // `tn config check`: the config read and checked
  if (opt.backend == "replay") return run_replay(opt, *args);
  tn::map::TriangleMesh world;
  if (!opt.world_file.empty()) {
    auto mesh = tn::map::load_stl(resolve_path(opt.world_file));
    if (!mesh) return fail(2, mesh.status());
    world = std::move(*mesh);
  }
  auto core = tn::sim::DriverCore::create(*vehicle, opt, world);
  if (!core) return fail(2, core.status());
  tn::log::info("backend sim: world '", opt.world_file.empty() ? std::string("(empty)") : opt.world_file, "' (",
                world.triangles.size(), " triangles), start (", opt.start_position.x(), ", ", opt.start_position.y(),
                ", ", opt.start_position.z(), ") m, rate_factor ", opt.rate_factor, ", physics ",
                1e9 / static_cast<double>(core->step_ns()), " Hz");

  // --- DDS
  auto stop = tt::ShutdownFlag::install();
  if (!stop) return fail(1, stop.status());
  tt::ParticipantOptions popt;
  popt.profile_file = args->get("profile");
  auto domain = args->integer("domain", -1);
  if (!domain) return fail(2, domain.status());
  popt.domain_id = *domain;
  popt.name = kNode;
  auto dp = tt::Participant::create(popt);
  if (!dp) return fail(2, dp.status());

  Publishers pubs;
  pubs.rate_factor = opt.rate_factor;
  {
    auto imu = tt::Publisher<tn_msgs::Imu>::create(*dp, tt::topics::kImu);
    auto odom = tt::Publisher<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry);
    auto truth = tt::Publisher<tn_msgs::Odometry>::create(*dp, tt::topics::kGroundTruth);
    auto lidar = tt::Publisher<tn_msgs::PointCloud>::create(*dp, tt::topics::kLidarPoints);
    auto clock = tt::Publisher<tn_msgs::SimClock>::create(*dp, tt::topics::kClock);
    auto contact = tt::Publisher<tn_msgs::SimContact>::create(*dp, tt::topics::kSimContact);
    for (const tn::Status* s :
         {&imu.status(), &odom.status(), &truth.status(), &lidar.status(), &clock.status(), &contact.status()})
      if (!s->ok()) return fail(1, *s);
    pubs.imu.emplace(std::move(*imu));
    pubs.odom.emplace(std::move(*odom));
    pubs.truth.emplace(std::move(*truth));
    pubs.lidar.emplace(std::move(*lidar));
    pubs.clock.emplace(std::move(*clock));
    pubs.contact.emplace(std::move(*contact));
  }
  auto hb_pub = tt::Publisher<tn_msgs::Heartbeat>::create(*dp, tt::topics::kHeartbeat);
  if (!hb_pub) return fail(1, hb_pub.status());

  CommandSlot slot;
  tt::SubscriberOptions<tn_msgs::ControlCommand> copt;
  copt.validator = [](const tn_msgs::ControlCommand& m) { return tt::validate(m); };
  copt.on_sample = [&slot](const tn_msgs::ControlCommand& m, const tt::ReceiveInfo&) {
    std::lock_guard<std::mutex> lock(slot.mu);
    slot.cmd.mode = to_mode(m.mode());
    slot.cmd.thrust_mps2 = m.thrust_mps2();
    slot.cmd.body_rates_radps = tt::from_msg(m.body_rates());
    slot.stamp_ns = m.header().stamp_ns();
    ++slot.seq;
  };
  auto control_sub = tt::Subscriber<tn_msgs::ControlCommand>::create(*dp, tt::topics::kControl, copt);
  if (!control_sub) return fail(1, control_sub.status());

  // Real-time priority for this (the sim) thread only, after the DDS threads exist.
  tn::apply_realtime(opt.realtime, "tn-driver sim loop");

  std::uint64_t seen_seq = 0;
  double latency_sum_s = 0, latency_max_s = 0;
  std::uint64_t latency_n = 0;
  auto take_command = [&]() -> bool {
    std::lock_guard<std::mutex> lock(slot.mu);
    if (slot.seq == seen_seq) return false;
    seen_seq = slot.seq;
    core->command(slot.cmd);
    // Sim time from the tracker's cycle to the command taking effect here (both run on the sim clock).
    const double latency_s = tn::ns_to_s(core->now() - slot.stamp_ns);
    if (latency_s >= 0 && latency_s < 10) {
      latency_sum_s += latency_s;
      latency_max_s = std::max(latency_max_s, latency_s);
      ++latency_n;
    }
    return true;
  };

  tn_msgs::Heartbeat hb;
  std::uint64_t hb_seq = 0;
  char detail[256];
  auto heartbeat = [&](tn_msgs::NodeState state) {
    std::snprintf(detail, sizeof(detail), "sim_t=%.3f contacts=%llu cmd=%s commands=%llu", tn::ns_to_s(core->now()),
                  static_cast<unsigned long long>(pubs.contacts), tn::sim::to_string(core->command_state()),
                  static_cast<unsigned long long>(core->stats().commands));
    tt::fill_heartbeat(core->now(), kNode, state, hb_seq++, detail, hb);
    (void)hb_pub->publish(hb);
    tn::node::notify("WATCHDOG=1");
  };
  const auto hb_period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(opt.heartbeat_period_s));
  SteadyTime next_hb = std::chrono::steady_clock::now();

  tn::node::notify("READY=1");

  // --- paused until the first command
  if (opt.wait_for_first_command) {
    tn::log::info("sim clock paused at t = ", tn::ns_to_s(core->now()), " s until the first command on ",
                  tt::topics::kControl);
    tn::node::install_stall_hook();
    while (!(*stop)->requested() && !take_command()) {
      tn::node::maybe_stall(kNode);
      pubs.publish_truth(core->now(), core->simulator().state(), true);
      pubs.publish_clock(core->now(), 0.0);
      if (std::chrono::steady_clock::now() >= next_hb) {
        heartbeat(tn_msgs::NODE_STATE_STARTING);
        next_hb += hb_period;
      }
      (*stop)->wait_for(0.02);
    }
    if (!(*stop)->requested()) tn::log::info("first command received: sim clock running");
  }

  // --- paced simulation
  const double rate = opt.rate_factor;
  const tn::TimeNs h = core->step_ns();
  SteadyTime wall0 = std::chrono::steady_clock::now();
  tn::TimeNs sim0 = core->now();
  const tn::TimeNs t_begin = sim0;
  const SteadyTime wall_begin = wall0;
  std::uint64_t lag_resets = 0;
  tn::sim::CommandState last_cs = core->command_state();
  auto wall_of = [&](tn::TimeNs t) {
    return wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(tn::ns_to_s(t - sim0) / rate));
  };
  tn::node::install_stall_hook();
  while (!(*stop)->requested()) {
    if (tn::node::maybe_stall(kNode)) {  // debug hook (SIGUSR2): the sim then slows down, as when behind
      wall0 = std::chrono::steady_clock::now();
      sim0 = core->now();
    }
    const SteadyTime wall_now = std::chrono::steady_clock::now();
    const tn::TimeNs target = sim0 + tn::s_to_ns(std::chrono::duration<double>(wall_now - wall0).count() * rate);
    if (tn::ns_to_s(target - core->now()) > opt.max_lag_s * rate) {
      // Too far behind (a loaded machine): slow the sim down instead of bursting to catch up.
      wall0 = wall_now;
      sim0 = core->now();
      if (lag_resets++ % 20 == 0)
        tn::log::warn("simulation behind schedule (", lag_resets, " times so far): slowing down");
      continue;
    }
    while (core->now() + h <= target) {
      take_command();
      core->step(pubs);
    }
    if (core->command_state() != last_cs) {
      tn::log::info("command ", tn::sim::to_string(last_cs), " -> ", tn::sim::to_string(core->command_state()),
                    " at t = ", tn::ns_to_s(core->now()), " s");
      last_cs = core->command_state();
    }
    if (wall_now >= next_hb) {
      const bool stale = core->command_state() != tn::sim::CommandState::kLive;
      heartbeat(stale ? tn_msgs::NODE_STATE_DEGRADED : tn_msgs::NODE_STATE_RUNNING);
      next_hb = std::max(next_hb + hb_period, wall_now);
    }
    std::this_thread::sleep_until(std::min(wall_of(core->now() + h), wall_now + std::chrono::milliseconds(20)));
  }
  tn::node::notify("STOPPING=1");
  heartbeat(tn_msgs::NODE_STATE_STOPPING);

  // --- summary
  const double sim_s = tn::ns_to_s(core->now() - t_begin);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count();
  const auto& st = core->stats();
  const auto& contacts = core->simulator().contacts();
  tn::log::info("stopping (signal ", (*stop)->signal(), "): ", sim_s, " s simulated in ", wall_s, " s wall (rate ",
                wall_s > 0 ? sim_s / wall_s : 0.0, " of ", rate, " requested, ", lag_resets, " slow-downs), ", st.steps,
                " steps, ", st.commands, " commands (", control_sub->stats().invalid, " invalid), ", st.stale_episodes,
                " stale episodes");
  tn::log::info("contacts: ", contacts.size());
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const auto& c = contacts[i];
    tn::log::info("  contact ", i + 1, ": t = ", tn::ns_to_s(c.begin_ns), " .. ",
                  c.end_ns < 0 ? std::string("(ongoing)") : std::to_string(tn::ns_to_s(c.end_ns)), " s, ", c.steps,
                  " steps, max penetration ", c.max_penetration_m, " m, at (", c.position.x(), ", ", c.position.y(),
                  ", ", c.position.z(), ")");
  }
  std::printf(
      "DRIVER {\"sim_time_s\": %.3f, \"wall_time_s\": %.3f, \"contacts\": %zu, \"commands\": %llu, "
      "\"invalid_commands\": %llu, \"stale_episodes\": %llu, \"slowdowns\": %llu, \"imu\": %llu, \"odometry\": %llu, "
      "\"lidar\": %llu, \"ground_truth\": %llu, \"command_latency_mean_ms\": %.2f, "
      "\"command_latency_max_ms\": %.2f, \"published\": %s}\n",
      sim_s, wall_s, contacts.size(), static_cast<unsigned long long>(st.commands),
      static_cast<unsigned long long>(control_sub->stats().invalid), static_cast<unsigned long long>(st.stale_episodes),
      static_cast<unsigned long long>(lag_resets), static_cast<unsigned long long>(st.imu),
      static_cast<unsigned long long>(st.odometry), static_cast<unsigned long long>(st.lidar),
      static_cast<unsigned long long>(st.ground_truth),
      latency_n ? 1e3 * latency_sum_s / static_cast<double>(latency_n) : 0.0, 1e3 * latency_max_s,
      pubs.counts.json().c_str());
  std::fflush(stdout);
  return 0;
}
