// tn-driver: the sensor/actuator shim of the stack. Backend `sim` runs tn::sim::DriverCore — the
// quadrotor, its LiDAR, IMU and odometry in the world mesh — on the sim clock, paced against the
// steady clock at `rate_factor` (tn::sim::DriverLoop); backend `replay` plays the driver's topics of
// an MCAP recording (replay.hpp). The process around them: tn::node::App.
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
// "sim_t=… contacts=… cmd=…"). With `wait_for_first_command` the clock stays paused at the start
// and the start state is published (ground truth on tn/odometry and tn/ground_truth, 50 Hz wall)
// until the first command arrives. Contacts are logged as they begin and counted; at exit the
// driver prints them and one machine-readable line on stdout:
//   DRIVER {"sim_time_s": 12.3, "contacts": 0, "commands": 1234, "stale_episodes": 0, ...,
//           "published": {"tn/clock": N, ...}}   (every sample written per topic, paused phase included)
// SIGINT/SIGTERM end it cleanly (DDS entities deleted, /dev/shm released). Exit 0 ok, 1 failure,
// 2 bad input.
#include <cstdio>
#include <thread>

#include "publishers.hpp"
#include "replay.hpp"
#include "tn/core/realtime.hpp"
#include "tn/map/mesh.hpp"
#include "tn/sim/driver_loop.hpp"
#include "tn/transport/validate.hpp"

namespace tt = tn::transport;

constexpr const char* kUsage =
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
    "Recording: `tn record FILE.mcap` (every topic on the bus) or `tn fly --record FILE.mcap`.\n";

int main(int argc, char** argv) {
  tn::node::App app({"tn-driver",
                     kUsage,
                     "config/driver.yaml",
                     {"world", "profile", "domain", "start", "rate-factor", "log-level", "replay"},
                     {}});
  if (auto rc = app.parse(argc, argv)) return *rc;
  if (auto rc = app.load_vehicle()) return *rc;
  tn::sim::DriverOptions opt;
  if (auto s = app.load_config([&](const tn::ConfigNode& root) { return opt.load(root); }); !s.ok())
    return app.fail(2, s);
  if (auto s = tn::sim::apply_overrides(app.args(), app.config_path(), opt); !s.ok()) return app.fail(2, s);
  if (app.check_only()) return 0;  // `tn config check`: the config read and checked
  if (opt.backend == "replay") return tn::driver::run_replay(app, opt);
  tn::Expected<tn::map::TriangleMesh> world = tn::map::TriangleMesh{};
  if (!opt.world_file.empty()) world = tn::map::load_stl(tn::node::resolve_path(opt.world_file));
  if (!world) return app.fail(2, world.status());
  auto core = tn::sim::DriverCore::create(app.vehicle(), opt, *world);
  if (!core) return app.fail(2, core.status());
  tn::log::info("backend sim: world '", opt.world_file.empty() ? std::string("(empty)") : opt.world_file, "' (",
                world->triangles.size(), " triangles), start (", opt.start_position.x(), ", ", opt.start_position.y(),
                ", ", opt.start_position.z(), ") m, rate_factor ", opt.rate_factor, ", physics ",
                1e9 / static_cast<double>(core->step_ns()), " Hz");

  if (auto rc = app.start()) return *rc;
  tn::driver::Publishers pubs;
  pubs.rate_factor = opt.rate_factor;
  if (auto s = pubs.create(app.participant()); !s.ok()) return app.fail(1, s);
  tn::sim::DriverLoop loop(*core);
  tt::SubscriberOptions<tn_msgs::ControlCommand> copt;
  copt.validator = [](const tn_msgs::ControlCommand& m) { return tt::validate(m); };
  copt.on_sample = [&loop](const tn_msgs::ControlCommand& m, const tt::ReceiveInfo&) {
    loop.push_command({tn::driver::to_mode(m.mode()), m.thrust_mps2(), tt::from_msg(m.body_rates())},
                      m.header().stamp_ns());
  };
  auto control_sub = tt::Subscriber<tn_msgs::ControlCommand>::create(app.participant(), tt::topics::kControl, copt);
  if (auto rc = app.check({&control_sub.status()})) return *rc;

  // Real-time priority for this (the sim) thread only, after the DDS threads exist.
  tn::apply_realtime(opt.realtime, "tn-driver sim loop");
  auto heartbeat = [&] { app.heartbeat(core->now(), loop.health(), loop.heartbeat_detail(pubs.contacts)); };
  app.ready();
  if (opt.wait_for_first_command) {  // paused until the first command
    tn::log::info("sim clock paused at t = ", tn::ns_to_s(core->now()), " s until the first command on ",
                  tt::topics::kControl);
    while (!app.stopping() && !loop.take_command()) {
      app.tick();
      pubs.publish_truth(core->now(), core->simulator().state(), true);
      pubs.publish_clock(core->now(), 0.0);
      if (loop.heartbeat_due()) heartbeat();
      app.wait_for(0.02);
    }
    if (!app.stopping()) tn::log::info("first command received: sim clock running");
  }
  loop.start_pacing();
  while (!app.stopping()) {
    if (app.tick()) loop.restart_pacing();  // debug hook (SIGUSR2): the sim then slows down, as when behind
    const auto until = loop.advance(pubs);
    if (!until) continue;
    if (loop.heartbeat_due()) heartbeat();
    std::this_thread::sleep_until(*until);
  }
  app.stop(core->now(), loop.heartbeat_detail(pubs.contacts));
  loop.log_summary(app.shutdown().signal(), control_sub->stats().invalid);
  std::printf("DRIVER %s\n", loop.summary_json(control_sub->stats().invalid, pubs.counts.json()).c_str());
  std::fflush(stdout);
  return 0;
}
