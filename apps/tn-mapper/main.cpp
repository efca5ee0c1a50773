// tn-mapper: LiDAR scans + odometry → sliding occupancy map → tn/map snapshots (see mapper_core.hpp).
//
//   tn-mapper --config config/mapper.yaml [--vehicle config/vehicle.yaml]
//
// Reads tn/lidar/points, tn/odometry, tn/imu (stream freshness), tn/clock (SITL time when
// `clock: sim`); publishes tn/map (complete window, both resolutions, state QoS) at publish_rate on
// the tn clock whenever scans were integrated, and tn/heartbeat. Bad messages are dropped by the
// validators and counted (heartbeat detail). Exit codes: 0 after SIGINT/SIGTERM, 1 runtime failure,
// 2 bad input.
#include <atomic>
#include <cstdio>
#include <deque>
#include <limits>
#include <mutex>
#include <string>

#include "args.hpp"
#include "tn/core/log.hpp"
#include "tn/core/log_journal.hpp"
#include "tn/core/realtime.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/mapper/mapper_core.hpp"
#include "tn/node/daemon.hpp"
#include "tn/transport/map_msgs.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn/transport/validate.hpp"

namespace tt = tn::transport;

namespace {

int fail(int code, const tn::Status& s) { return tn::node::fail("tn-mapper", code, s); }

struct NodeConfig {
  tn::mapper::MapperOptions mapper;
  std::string clock = "sim";
  tn::RealtimeOptions realtime;
  tt::ParticipantOptions dds;
};

tn::Expected<NodeConfig> load_config(const std::string& path, const tn::VehicleConfig& vehicle) {
  auto root = tn::ConfigNode::load_file(path);
  if (!root) return root.status();
  NodeConfig c;
  c.realtime.priority = 50;  // mapper: lowest of the daemons (tracker 80 > driver 70 > planner 60 > mapper 50)
  c.dds.name = "tn-mapper";
  TN_RETURN_IF_ERROR(c.mapper.load(*root, vehicle));
  TN_RETURN_IF_ERROR(root->get("clock", c.clock, {"sim", "system"}));
  auto rt = root->child("realtime");
  if (!rt) return rt.status();
  TN_RETURN_IF_ERROR(c.realtime.load(*rt));
  auto dds = root->child("dds");
  if (!dds) return dds.status();
  TN_RETURN_IF_ERROR(c.dds.load(*dds));
  TN_RETURN_IF_ERROR(root->finish());
  return c;
}

struct PendingScan {
  tn::TimeNs stamp = 0;
  bool world = false;
  tn::map::PointCloud points;
  tn::TimeNs arrived = 0;  // tn clock
};

}  // namespace

int main(int argc, char** argv) {
  tn::log::set_name("tn-mapper");
  auto args = tn::cli::Args::parse(argc, argv, {"config", "vehicle"}, {"help", "check-config"});
  if (!args) return fail(2, args.status());
  if (args->has("help")) {
    std::printf("usage: tn-mapper --config config/mapper.yaml [--vehicle config/vehicle.yaml] [--check-config]\n");
    return 0;
  }
  const std::string config_path = args->get("config", tn::find_repo_file("config/mapper.yaml"));
  auto vehicle = tn::load_vehicle_config(args->get("vehicle", tn::default_vehicle_config_path()));
  if (!vehicle) return fail(2, vehicle.status());
  auto cfg = load_config(config_path, *vehicle);
  if (!cfg) return fail(2, cfg.status());
  auto core = tn::mapper::MapperCore::create(cfg->mapper);
  if (!core) return fail(2, core.status());
  if (args->has("check-config")) return 0;  // `tn config check`: the config read and checked

  auto stop = tt::ShutdownFlag::install();
  if (!stop) return fail(1, stop.status());
  auto dp = tt::Participant::create(cfg->dds);
  if (!dp) return fail(2, dp.status());
  // Our thread only after the participant exists (its DDS threads keep SCHED_OTHER).
  tn::apply_realtime(cfg->realtime, "tn-mapper main");

  const bool sim_clock = cfg->clock == "sim";
  tn::ManualClock manual_clock;
  tn::SystemClock system_clock;
  const tn::Clock& clock = sim_clock ? static_cast<const tn::Clock&>(manual_clock) : system_clock;
  std::atomic<bool> have_clock{!sim_clock};

  std::mutex mu;
  std::deque<tn::mapper::StampedPose> odom_inbox;
  std::deque<PendingScan> scan_inbox;
  std::uint64_t scans_overflow = 0;
  std::atomic<tn::TimeNs> last_imu{0};
  std::atomic<bool> have_imu{false};

  tt::SubscriberOptions<tn_msgs::SimClock> oc;
  oc.validator = [](const tn_msgs::SimClock& m) { return tt::validate(m); };
  oc.on_sample = [&](const tn_msgs::SimClock& m, const tt::ReceiveInfo&) {
    manual_clock.set(m.stamp_ns());
    have_clock = true;
  };
  tt::SubscriberOptions<tn_msgs::Odometry> oo;
  tt::OdometryGate odom_gate;  // NaN / jumps / old stamps: dropped and counted (invalid odom)
  oo.validator = [&odom_gate](const tn_msgs::Odometry& m) { return odom_gate.check(m); };
  oo.on_sample = [&](const tn_msgs::Odometry& m, const tt::ReceiveInfo&) {
    tn::mapper::StampedPose sp;
    sp.stamp = m.header().stamp_ns();
    tt::to_pose(m, sp.p, sp.q);
    std::lock_guard<std::mutex> lock(mu);
    odom_inbox.push_back(sp);
  };
  tt::SubscriberOptions<tn_msgs::Imu> oi;
  oi.validator = [](const tn_msgs::Imu& m) { return tt::validate(m); };
  oi.on_sample = [&](const tn_msgs::Imu& m, const tt::ReceiveInfo&) {
    last_imu = m.header().stamp_ns();
    have_imu = true;
  };
  tt::SubscriberOptions<tn_msgs::PointCloud> op;
  op.validator = [](const tn_msgs::PointCloud& m) { return tt::validate(m); };
  op.on_sample = [&](const tn_msgs::PointCloud& m, const tt::ReceiveInfo&) {
    PendingScan s;
    s.stamp = m.header().stamp_ns();
    s.world = m.header().frame_id() == "world";
    s.arrived = clock.now();
    if (!tt::to_points(m, s.points).ok()) return;  // the validator already refused inconsistent sizes
    std::lock_guard<std::mutex> lock(mu);
    scan_inbox.push_back(std::move(s));
    while (scan_inbox.size() > 4) {  // the mapper fell behind: drop the oldest
      scan_inbox.pop_front();
      ++scans_overflow;
    }
  };
  auto sub_clock = tt::Subscriber<tn_msgs::SimClock>::create(*dp, tt::topics::kClock, oc);
  auto sub_odom = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry, oo);
  auto sub_imu = tt::Subscriber<tn_msgs::Imu>::create(*dp, tt::topics::kImu, oi);
  auto sub_pts = tt::Subscriber<tn_msgs::PointCloud>::create(*dp, tt::topics::kLidarPoints, op);
  auto pub_map = tt::Publisher<tn_msgs::OccupancyMap>::create(*dp, tt::topics::kMap);
  auto pub_hb = tt::Publisher<tn_msgs::Heartbeat>::create(*dp, tt::topics::kHeartbeat);
  for (const tn::Status& s :
       {sub_clock.status(), sub_odom.status(), sub_imu.status(), sub_pts.status(), pub_map.status(), pub_hb.status()})
    if (!s.ok()) return fail(1, s);

  tn::node::install_stall_hook();
  tn::node::Watchdog watchdog;
  tn::node::notify("READY=1");
  tn::log::info("tn-mapper: window ", cfg->mapper.occupancy.window_size_m.transpose(),
                " m, h = ", cfg->mapper.occupancy.resolution_m, " m, r = ", cfg->mapper.occupancy.lrm_resolution_m,
                " m, clock ", cfg->clock, ", publishing ", tt::topics::kMap, " at ", cfg->mapper.publish_rate_hz,
                " Hz");

  tn::map::OccupancySnapshot snap;
  tn_msgs::OccupancyMap map_msg;
  tn_msgs::Heartbeat hb;
  std::uint64_t hb_seq = 0, published = 0, published_seq = 0;
  bool published_once = false, hb_once = false;
  tn::TimeNs last_pub_stamp = 0, last_hb = 0;
  std::deque<PendingScan> pending;
  std::deque<tn::mapper::StampedPose> odom_batch;
  double snapshot_s = 0;
  const tn::TimeNs pub_period = tn::s_to_ns(1.0 / cfg->mapper.publish_rate_hz);
  const tn::TimeNs hb_period = tn::s_to_ns(cfg->mapper.heartbeat_period_s);

  while (!(*stop)->wait_for(0.002)) {
    tn::node::maybe_stall("tn-mapper");
    watchdog.feed();
    {
      std::lock_guard<std::mutex> lock(mu);
      odom_batch.swap(odom_inbox);
      while (!scan_inbox.empty()) {
        pending.push_back(std::move(scan_inbox.front()));
        scan_inbox.pop_front();
      }
    }
    for (const auto& o : odom_batch) core->add_odometry(o);
    odom_batch.clear();
    const tn::TimeNs now = clock.now();
    while (!pending.empty()) {
      PendingScan& s = pending.front();
      const auto r = core->insert(s.stamp, s.points, s.world);
      if (r == tn::mapper::MapperCore::Insert::kWait && tn::ns_to_s(now - s.arrived) < cfg->mapper.max_scan_wait_s)
        break;  // odometry for its stamp not here yet
      pending.pop_front();
    }
    // Publish the complete window when scans were integrated and a period passed (scan time).
    if (core->map_seq() != published_seq &&
        (!published_once || core->map().stamp() - last_pub_stamp >= pub_period - pub_period / 10)) {
      const tn::Stopwatch sw;
      core->map().snapshot(snap);
      tn::Status s = tt::to_msg(snap, core->map_seq(), core->window_center(), map_msg);
      if (s.ok()) s = pub_map->publish(map_msg);
      snapshot_s = sw.elapsed_s();
      if (!s.ok()) {
        tn::log::warn("tn-mapper: ", s.message());
      } else {
        ++published;
        published_seq = core->map_seq();
        last_pub_stamp = core->map().stamp();
        published_once = true;
      }
    }
    if (have_clock && (!hb_once || now - last_hb >= hb_period || now < last_hb)) {
      last_hb = now;
      hb_once = true;
      const auto& c = core->counters();
      const bool imu_fresh = have_imu && tn::ns_to_s(now - last_imu.load()) <= cfg->mapper.imu_timeout_s;
      const bool odom_fresh =
          core->poses().newest() && tn::ns_to_s(now - core->poses().newest()->stamp) <= cfg->mapper.imu_timeout_s;
      std::uint64_t overflow;
      {
        std::lock_guard<std::mutex> lock(mu);
        overflow = scans_overflow;
      }
      const auto inv_pts = sub_pts->stats().invalid, inv_odom = sub_odom->stats().invalid,
                 inv_imu = sub_imu->stats().invalid;
      const std::string detail =
          tn::str("maps ", published, " seq ", core->map_seq(), " scans ", c.scans_inserted, " no_pose ",
                  c.scans_no_pose, " failed ", c.scans_failed, " overflow ", overflow, " invalid pts/odom/imu ",
                  inv_pts, "/", inv_odom, "/", inv_imu, " snapshot_ms ", snapshot_s * 1e3,
                  imu_fresh ? "" : " imu stale", odom_fresh ? "" : " odometry stale");
      const auto state = c.scans_inserted == 0       ? tn_msgs::NODE_STATE_STARTING
                         : (imu_fresh && odom_fresh) ? tn_msgs::NODE_STATE_RUNNING
                                                     : tn_msgs::NODE_STATE_DEGRADED;
      tt::fill_node_heartbeat(now, "tn-mapper", state, ++hb_seq, detail, hb);
      (void)pub_hb->publish(hb);
    }
  }
  tn::node::notify("STOPPING=1");
  tt::fill_node_heartbeat(clock.now(), "tn-mapper", tn_msgs::NODE_STATE_STOPPING, ++hb_seq, "shutdown", hb);
  (void)pub_hb->publish(hb);
  (void)pub_hb->wait_for_acknowledgments(0.5);
  tn::log::info("tn-mapper: stopping after ", published, " maps, ", core->counters().scans_inserted, " scans");
  return 0;
}
