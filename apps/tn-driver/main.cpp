// tn-driver: the sensor/actuator shim of the stack. Backend `replay` plays a recording (`record:` /
// --record of the sim backend, format in recording.hpp) paced at rate_factor. Backend `sim`: runs tn::sim::DriverCore —
// the quadrotor, its LiDAR, IMU and odometry in the world mesh — on the sim clock, paced against the steady clock at
// `rate_factor` (1 real time, 0.5 half speed).
//
//   tn-driver --config config/driver.yaml [--world FILE.stl] [--vehicle config/vehicle.yaml]
//             [--profile FILE.xml] [--domain N] [--start x,y,z] [--rate-factor F] [--log-level L]
//
// Subscribes tn/control (ControlCommand; validated; zero-order hold; failsafe in driver_core.hpp).
// Publishes tn/imu (200 Hz), tn/odometry (100 Hz), tn/ground_truth (100 Hz), tn/lidar/points
// (10 Hz, float32 x y z intensity in frame "lidar" at the pose of the odometry sample with the same
// stamp), tn/clock (200 Hz of sim time; rate_factor 0 while paused) and tn/heartbeat (node
// "tn-driver", detail "sim_t=… contacts=… cmd=…"). With `wait_for_first_command` the clock stays
// paused at the start and the start state is published (ground truth on tn/odometry and
// tn/ground_truth, 50 Hz wall) until the first command arrives, so the tracker can start later.
// Contacts of the body ellipsoid with the mesh are logged as they begin and counted; at exit the
// driver prints them and one machine-readable line on stdout:
//   DRIVER {"sim_time_s": 12.3, "contacts": 0, "commands": 1234, "stale_episodes": 0, ...}
// SIGINT/SIGTERM end it cleanly (DDS entities deleted, /dev/shm released). Exit 0 ok, 1 failure,
// 2 bad input.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "args.hpp"
#include "daemon_hooks.hpp"
#include "recording.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/log.hpp"
#include "tn/core/realtime.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/mesh.hpp"
#include "tn/sim/driver_core.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn/transport/topics.hpp"
#include "tn/transport/validate.hpp"

namespace {

namespace tt = tn::transport;
using SteadyTime = std::chrono::steady_clock::time_point;
constexpr const char* kNode = "tn-driver";

int fail(int code, const tn::Status& s) {
  std::fprintf(stderr, "tn-driver: %s\n", s.message().c_str());
  return code;
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: tn-driver --config config/driver.yaml [options]\n"
               "  --world FILE.stl      world mesh (overrides `world`; empty world if neither)\n"
               "  --vehicle FILE.yaml   vehicle (default $TN_VEHICLE or config/vehicle.yaml)\n"
               "  --start x,y,z         start position [m] (overrides start.position)\n"
               "  --rate-factor F       sim seconds per wall second, (0, 10] (overrides rate_factor)\n"
               "  --profile FILE.xml    DDS profiles (default $TN_DDS_PROFILE or config/dds/threadneedle.xml)\n"
               "  --domain N            DDS domain (default $TN_DDS_DOMAIN or 0)\n"
               "  --log-level L         debug|info|warn|error (info)\n"
               "  --record FILE         also write every published sensor sample to FILE (see recording.hpp)\n");
}

std::string resolve_path(const std::string& p) {
  if (p.empty() || std::filesystem::exists(p)) return p;
  const std::string found = tn::find_repo_file(p);
  return found.empty() ? p : found;
}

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

/// Publishes what the simulator emits, reusing one message per topic.
class Publishers final : public tn::sim::DriverSink {
 public:
  std::optional<tt::Publisher<tn_msgs::Imu>> imu;
  std::optional<tt::Publisher<tn_msgs::Odometry>> odom, truth;
  std::optional<tt::Publisher<tn_msgs::PointCloud>> lidar;
  std::optional<tt::Publisher<tn_msgs::SimClock>> clock;
  std::uint64_t contacts = 0;
  std::uint64_t publish_errors = 0;
  tn::driver::RecordWriter* recorder = nullptr;  ///< Set: every published sensor sample is also written.

  void on_imu(const tn::sim::ImuSample& s) override {
    tt::fill_imu(s.stamp, s.angular_velocity, s.linear_acceleration, nullptr, imu_msg_);
    check(imu->publish(imu_msg_));
    if (recorder) {
      const double d[6] = {s.angular_velocity.x(),    s.angular_velocity.y(),    s.angular_velocity.z(),
                           s.linear_acceleration.x(), s.linear_acceleration.y(), s.linear_acceleration.z()};
      recorder->write(tn::driver::RecTopic::kImu, s.stamp, d, 6);
    }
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
    check(odom->publish(odom_msg_));
    record_odometry(tn::driver::RecTopic::kOdometry, f);
  }
  void on_lidar(const tn::sim::LidarScan& scan) override {
    static_assert(sizeof(tn::sim::LidarPoint) == 4 * sizeof(float), "LidarPoint must be 4 packed floats");
    tt::fill_point_cloud(scan.stamp, "lidar", reinterpret_cast<const float*>(scan.points.data()),
                         static_cast<std::uint32_t>(scan.points.size()), 4, cloud_msg_);
    check(lidar->publish(cloud_msg_));
    if (recorder)
      recorder->write_lidar(scan.stamp, reinterpret_cast<const float*>(scan.points.data()),
                            static_cast<std::uint32_t>(scan.points.size()), 4);
  }
  void on_ground_truth(tn::TimeNs t, const tn::sim::QuadState& s) override { publish_truth(t, s, false); }
  void on_contact(const tn::sim::ContactEvent& e) override {
    ++contacts;
    tn::log::warn("CONTACT #", contacts, " at t = ", tn::ns_to_s(e.begin_ns), " s: body at (", e.position.x(), ", ",
                  e.position.y(), ", ", e.position.z(), ") m, mesh point (", e.point.x(), ", ", e.point.y(), ", ",
                  e.point.z(), ") m, speed ", e.velocity.norm(), " m/s, triangle ", e.triangle);
  }
  void on_clock(tn::TimeNs t) override { publish_clock(t, rate_factor); }

  void publish_clock(tn::TimeNs t, double rate) {
    tt::fill_clock(t, rate, clock_msg_);
    check(clock->publish(clock_msg_));
    if (recorder) recorder->write(tn::driver::RecTopic::kClock, t, &rate, 1);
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
    check(truth->publish(truth_msg_));
    record_odometry(tn::driver::RecTopic::kGroundTruth, f);
    if (also_odometry) {
      check(odom->publish(truth_msg_));
      record_odometry(tn::driver::RecTopic::kOdometry, f);
    }
  }
  void record_odometry(tn::driver::RecTopic topic, const tt::OdometryFields& f) {
    if (!recorder) return;
    double d[25] = {f.position.x(),        f.position.y(),        f.position.z(),         f.orientation.w(),
                    f.orientation.x(),     f.orientation.y(),     f.orientation.z(),      f.linear_velocity.x(),
                    f.linear_velocity.y(), f.linear_velocity.z(), f.angular_velocity.x(), f.angular_velocity.y(),
                    f.angular_velocity.z()};
    for (int i = 0; i < 6; ++i) {
      d[13 + i] = f.pose_variance[i];
      d[19 + i] = f.twist_variance[i];
    }
    recorder->write(topic, f.stamp_ns, d, 25);
  }

  double rate_factor = 1.0;

 private:
  void check(const tn::Status& s) {
    if (s.ok()) return;
    if (publish_errors++ % 1000 == 0) tn::log::warn(s.message());
  }
  tn_msgs::Imu imu_msg_;
  tn_msgs::Odometry odom_msg_, truth_msg_;
  tn_msgs::PointCloud cloud_msg_;
  tn_msgs::SimClock clock_msg_;
};

tt::OdometryFields odometry_of(const tn::driver::Record& r) {
  const auto& d = r.f64;
  tt::OdometryFields f;
  f.stamp_ns = r.stamp;
  f.position = {d[0], d[1], d[2]};
  f.orientation = Eigen::Quaterniond(d[3], d[4], d[5], d[6]);
  f.linear_velocity = {d[7], d[8], d[9]};
  f.angular_velocity = {d[10], d[11], d[12]};
  for (int i = 0; i < 6; ++i) {
    f.pose_variance[i] = d[13 + i];
    f.twist_variance[i] = d[19 + i];
  }
  return f;
}

/// Backend replay: publishes a recording's samples in order, paced by their stamps at
/// rate_factor (tn/clock re-stamped with the replay's rate), then exits 0.
int run_replay(const tn::sim::DriverOptions& opt, const tn::cli::Args& args) {
  auto recs = tn::driver::read_recording(resolve_path(opt.replay_file));
  if (!recs) return fail(2, recs.status());
  if (recs->empty()) return fail(2, tn::InvalidArgument(opt.replay_file, ": the recording holds no samples"));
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
  auto imu = tt::Publisher<tn_msgs::Imu>::create(*dp, tt::topics::kImu);
  auto odom = tt::Publisher<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry);
  auto truth = tt::Publisher<tn_msgs::Odometry>::create(*dp, tt::topics::kGroundTruth);
  auto lidar = tt::Publisher<tn_msgs::PointCloud>::create(*dp, tt::topics::kLidarPoints);
  auto clock = tt::Publisher<tn_msgs::SimClock>::create(*dp, tt::topics::kClock);
  auto hb_pub = tt::Publisher<tn_msgs::Heartbeat>::create(*dp, tt::topics::kHeartbeat);
  for (const tn::Status* s :
       {&imu.status(), &odom.status(), &truth.status(), &lidar.status(), &clock.status(), &hb_pub.status()})
    if (!s->ok()) return fail(1, *s);
  std::size_t counts[6] = {};
  for (const auto& r : *recs) ++counts[static_cast<int>(r.topic)];
  tn::log::info("backend replay: '", opt.replay_file, "': ", recs->size(), " samples (clock ", counts[1], ", imu ",
                counts[2], ", odometry ", counts[3], ", ground truth ", counts[4], ", lidar ", counts[5],
                "), rate_factor ", opt.rate_factor, ", first sample after ", opt.replay_start_delay_s, " s");
  tn::daemon::notify("READY=1");
  tn_msgs::Heartbeat hb;
  std::uint64_t hb_seq = 0, published = 0, errors = 0;
  auto heartbeat = [&](tn_msgs::NodeState state, tn::TimeNs t) {
    tt::fill_heartbeat(t, kNode, state, hb_seq++, tn::str("replay ", published, "/", recs->size()), hb);
    (void)hb_pub->publish(hb);
    tn::daemon::notify("WATCHDOG=1");
  };
  const auto dur = [](double s) {
    return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
  };
  SteadyTime next_hb = std::chrono::steady_clock::now();
  const SteadyTime wall_start = std::chrono::steady_clock::now() + dur(opt.replay_start_delay_s);
  while (!(*stop)->requested() && std::chrono::steady_clock::now() < wall_start) {
    if (std::chrono::steady_clock::now() >= next_hb) {
      heartbeat(tn_msgs::NODE_STATE_STARTING, recs->front().stamp);
      next_hb += dur(opt.heartbeat_period_s);
    }
    (*stop)->wait_for(0.01);
  }
  const tn::TimeNs t0 = recs->front().stamp;
  tn_msgs::Imu imu_msg;
  tn_msgs::Odometry odom_msg;
  tn_msgs::PointCloud cloud_msg;
  tn_msgs::SimClock clock_msg;
  tn::daemon::install_stall_hook();
  for (const auto& r : *recs) {
    if ((*stop)->requested()) break;
    tn::daemon::maybe_stall(kNode);
    std::this_thread::sleep_until(wall_start +
                                  dur(tn::ns_to_s(std::max<tn::TimeNs>(0, r.stamp - t0)) / opt.rate_factor));
    tn::Status s;
    switch (r.topic) {
      case tn::driver::RecTopic::kClock:
        tt::fill_clock(r.stamp, r.f64[0] > 0 ? opt.rate_factor : 0.0, clock_msg);
        s = clock->publish(clock_msg);
        break;
      case tn::driver::RecTopic::kImu:
        tt::fill_imu(r.stamp, {r.f64[0], r.f64[1], r.f64[2]}, {r.f64[3], r.f64[4], r.f64[5]}, nullptr, imu_msg);
        s = imu->publish(imu_msg);
        break;
      case tn::driver::RecTopic::kOdometry:
      case tn::driver::RecTopic::kGroundTruth:
        tt::fill_odometry(odometry_of(r), "world", "body", odom_msg);
        s = r.topic == tn::driver::RecTopic::kOdometry ? odom->publish(odom_msg) : truth->publish(odom_msg);
        break;
      case tn::driver::RecTopic::kLidar:
        tt::fill_point_cloud(r.stamp, "lidar", r.f32.data(), r.point_count, r.point_stride, cloud_msg);
        s = lidar->publish(cloud_msg);
        break;
    }
    if (s.ok()) {
      ++published;
    } else if (errors++ % 1000 == 0) {
      tn::log::warn(s.message());
    }
    if (std::chrono::steady_clock::now() >= next_hb) {
      heartbeat(tn_msgs::NODE_STATE_RUNNING, r.stamp);
      next_hb = std::max(next_hb + dur(opt.heartbeat_period_s), std::chrono::steady_clock::now());
    }
  }
  tn::daemon::notify("STOPPING=1");
  heartbeat(tn_msgs::NODE_STATE_STOPPING, recs->back().stamp);
  (void)hb_pub->wait_for_acknowledgments(0.5);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let best-effort readers drain
  tn::log::info("replay ", (*stop)->requested() ? "stopped" : "finished", ": ", published, " of ", recs->size(),
                " samples published (", errors, " publish errors)");
  std::printf("REPLAY {\"samples\": %zu, \"published\": %llu, \"lidar\": %zu, \"odometry\": %zu}\n", recs->size(),
              static_cast<unsigned long long>(published), counts[5], counts[3]);
  std::fflush(stdout);
  return errors == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  tn::log::set_name(kNode);
  auto args = tn::cli::Args::parse(
      argc, argv, {"config", "world", "vehicle", "profile", "domain", "start", "rate-factor", "log-level", "record"},
      {"help"});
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
  if (args->has("record")) opt.record_file = args->get("record");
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
  std::optional<tn::driver::RecordWriter> recorder;
  if (!opt.record_file.empty()) {
    auto w = tn::driver::RecordWriter::open(opt.record_file);
    if (!w) return fail(2, w.status());
    recorder.emplace(std::move(*w));
    pubs.recorder = &*recorder;
    tn::log::info("recording the sensor topics to '", opt.record_file, "'");
  }
  {
    auto imu = tt::Publisher<tn_msgs::Imu>::create(*dp, tt::topics::kImu);
    auto odom = tt::Publisher<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry);
    auto truth = tt::Publisher<tn_msgs::Odometry>::create(*dp, tt::topics::kGroundTruth);
    auto lidar = tt::Publisher<tn_msgs::PointCloud>::create(*dp, tt::topics::kLidarPoints);
    auto clock = tt::Publisher<tn_msgs::SimClock>::create(*dp, tt::topics::kClock);
    for (const tn::Status* s : {&imu.status(), &odom.status(), &truth.status(), &lidar.status(), &clock.status()})
      if (!s->ok()) return fail(1, *s);
    pubs.imu.emplace(std::move(*imu));
    pubs.odom.emplace(std::move(*odom));
    pubs.truth.emplace(std::move(*truth));
    pubs.lidar.emplace(std::move(*lidar));
    pubs.clock.emplace(std::move(*clock));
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
    tn::daemon::notify("WATCHDOG=1");
  };
  const auto hb_period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(opt.heartbeat_period_s));
  SteadyTime next_hb = std::chrono::steady_clock::now();

  tn::daemon::notify("READY=1");

  // --- paused until the first command
  if (opt.wait_for_first_command) {
    tn::log::info("sim clock paused at t = ", tn::ns_to_s(core->now()), " s until the first command on ",
                  tt::topics::kControl);
    tn::daemon::install_stall_hook();
    while (!(*stop)->requested() && !take_command()) {
      tn::daemon::maybe_stall(kNode);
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
  tn::daemon::install_stall_hook();
  while (!(*stop)->requested()) {
    if (tn::daemon::maybe_stall(kNode)) {  // debug hook (SIGUSR2): the sim then slows down, as when behind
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
  tn::daemon::notify("STOPPING=1");
  heartbeat(tn_msgs::NODE_STATE_STOPPING);

  if (recorder) {
    pubs.recorder = nullptr;
    const std::uint64_t n = recorder->records();
    if (auto s = recorder->close(); !s.ok())
      tn::log::error(s.message());
    else
      tn::log::info("recorded ", n, " samples to '", opt.record_file, "'");
  }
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
      "\"command_latency_max_ms\": %.2f}\n",
      sim_s, wall_s, contacts.size(), static_cast<unsigned long long>(st.commands),
      static_cast<unsigned long long>(control_sub->stats().invalid), static_cast<unsigned long long>(st.stale_episodes),
      static_cast<unsigned long long>(lag_resets), static_cast<unsigned long long>(st.imu),
      static_cast<unsigned long long>(st.odometry), static_cast<unsigned long long>(st.lidar),
      static_cast<unsigned long long>(st.ground_truth),
      latency_n ? 1e3 * latency_sum_s / static_cast<double>(latency_n) : 0.0, 1e3 * latency_max_s);
  std::fflush(stdout);
  return 0;
}
