// tn-mapper: LiDAR scans + odometry → sliding occupancy map → tn/map snapshots (see mapper_core.hpp).
//
//   tn-mapper --config config/mapper.yaml [--vehicle config/vehicle.yaml]
//
// Reads tn/lidar/points, tn/odometry, tn/imu (stream freshness), tn/clock (SITL time when
// `clock: sim`); publishes tn/map (complete window, both resolutions, state QoS) at publish_rate on
// the tn clock whenever scans were integrated, and tn/heartbeat. Bad messages are dropped by the
// validators and counted (heartbeat detail). Exit codes: 0 after SIGINT/SIGTERM, 1 runtime failure,
// 2 bad input. The loop is tn::mapper::MapperNode; the process around it tn::node::App.
#include <string>

#include "tn/core/log.hpp"
#include "tn/core/realtime.hpp"
#include "tn/mapper/mapper_node.hpp"
#include "tn/node/app.hpp"
#include "tn/transport/map_msgs.hpp"
#include "tn/transport/validate.hpp"

namespace tt = tn::transport;

int main(int argc, char** argv) {
  tn::node::App app({"tn-mapper",
                     "usage: tn-mapper --config config/mapper.yaml [--vehicle config/vehicle.yaml] [--check-config]\n",
                     "config/mapper.yaml",
                     {},
                     {}});
  if (auto rc = app.parse(argc, argv)) return *rc;
  if (auto rc = app.load_vehicle()) return *rc;
  tn::mapper::MapperNodeOptions opt;
  tt::ParticipantOptions dds;  // its name: the daemon's unless `dds.name` says otherwise
  if (auto s = app.load_config([&](const tn::ConfigNode& root) { return opt.load(root, app.vehicle()); }, dds); !s.ok())
    return app.fail(2, s);
  auto node = tn::mapper::MapperNode::create(opt.mapper);
  if (!node) return app.fail(2, node.status());
  tn::mapper::MapperNode& mapper = **node;
  if (app.check_only()) return 0;  // `tn config check`: the config read and checked

  if (auto rc = app.start(dds)) return *rc;
  // Our thread only after the participant exists (its DDS threads keep SCHED_OTHER).
  tn::apply_realtime(opt.realtime, "tn-mapper main");
  if (auto rc = app.use_clock(opt.clock == "sim")) return *rc;
  const tn::Clock& clock = app.clock();

  tt::SubscriberOptions<tn_msgs::Odometry> oo;
  tt::OdometryGate odom_gate;  // NaN / jumps / old stamps: dropped and counted (invalid odom)
  oo.validator = [&odom_gate](const tn_msgs::Odometry& m) { return odom_gate.check(m); };
  oo.on_sample = [&](const tn_msgs::Odometry& m, const tt::ReceiveInfo&) {
    tn::mapper::StampedPose sp;
    sp.stamp = m.header().stamp_ns();
    tt::to_pose(m, sp.p, sp.q);
    mapper.push_odometry(sp);
  };
  tt::SubscriberOptions<tn_msgs::Imu> oi;
  oi.validator = [](const tn_msgs::Imu& m) { return tt::validate(m); };
  oi.on_sample = [&](const tn_msgs::Imu& m, const tt::ReceiveInfo&) { mapper.note_imu(m.header().stamp_ns()); };
  tt::SubscriberOptions<tn_msgs::PointCloud> op;
  op.validator = [](const tn_msgs::PointCloud& m) { return tt::validate(m); };
  op.on_sample = [&](const tn_msgs::PointCloud& m, const tt::ReceiveInfo&) {
    tn::map::PointCloud points;
    if (!tt::to_points(m, points).ok()) return;  // the validator already refused inconsistent sizes
    mapper.push_scan(m.header().stamp_ns(), m.header().frame_id() == "world", std::move(points), clock.now());
  };
  auto sub_odom = tt::Subscriber<tn_msgs::Odometry>::create(app.participant(), tt::topics::kOdometry, oo);
  auto sub_imu = tt::Subscriber<tn_msgs::Imu>::create(app.participant(), tt::topics::kImu, oi);
  auto sub_pts = tt::Subscriber<tn_msgs::PointCloud>::create(app.participant(), tt::topics::kLidarPoints, op);
  auto pub_map = tt::Publisher<tn_msgs::OccupancyMap>::create(app.participant(), tt::topics::kMap);
  if (auto rc = app.check({&sub_odom.status(), &sub_imu.status(), &sub_pts.status(), &pub_map.status()})) return *rc;

  app.ready();
  const auto& occ = opt.mapper.occupancy;
  tn::log::info("tn-mapper: window ", occ.window_size_m.transpose(), " m, h = ", occ.resolution_m,
                " m, r = ", occ.lrm_resolution_m, " m, clock ", opt.clock, ", publishing ", tt::topics::kMap, " at ",
                opt.mapper.publish_rate_hz, " Hz");

  tn::map::OccupancySnapshot snap;
  tn_msgs::OccupancyMap map_msg;
  while (!app.wait_for(0.002)) {
    app.tick();
    const tn::TimeNs now = clock.now();
    mapper.step(now);
    if (mapper.map_due()) {
      const tn::Stopwatch sw;
      mapper.core().map().snapshot(snap);
      tn::Status s = tt::to_msg(snap, mapper.core().map_seq(), mapper.core().window_center(), map_msg);
      if (s.ok()) s = pub_map->publish(map_msg);
      if (!s.ok()) tn::log::warn("tn-mapper: ", s.message());
      mapper.map_published(s.ok(), sw.elapsed_s());
    }
    if (app.have_clock() && mapper.heartbeat_due(now)) {
      const tn::mapper::DroppedInputs dropped{sub_pts->stats().invalid, sub_odom->stats().invalid,
                                              sub_imu->stats().invalid};
      app.heartbeat(now, mapper.health(now), mapper.heartbeat_detail(now, dropped));
    }
  }
  app.stop(clock.now());
  tn::log::info("tn-mapper: stopping after ", mapper.published(), " maps, ", mapper.core().counters().scans_inserted,
                " scans");
  return 0;
}
