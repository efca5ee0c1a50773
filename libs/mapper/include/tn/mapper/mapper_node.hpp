#pragma once
// tn-mapper's loop around MapperCore, without transport: the inboxes the subscriber callbacks fill
// (any thread), one step of the main loop (odometry in, scans inserted or held for their
// odometry), when the window is due on tn/map, and the heartbeat's health and detail.
//
//   callbacks:  node.push_odometry(pose); node.push_scan(stamp, world, std::move(points), now);
//               node.note_imu(stamp);
//   main loop:  node.step(now);
//               if (node.map_due()) { snapshot node.core().map(), publish; node.map_published(ok, s); }
//               if (node.heartbeat_due(now)) publish node.health(now), node.heartbeat_detail(now, ...);
#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>

#include "tn/core/health.hpp"
#include "tn/core/realtime.hpp"
#include "tn/mapper/mapper_core.hpp"

namespace tn::mapper {

/// config/mapper.yaml but its `dds` section (the daemon reads that one with tn::transport).
struct MapperNodeOptions {
  MapperOptions mapper;
  std::string clock = "sim";  ///< "sim": the tn clock is tn/clock; "system": the system clock.
  RealtimeOptions realtime;   ///< Priority 50 by default (the lowest of the daemons).
  MapperNodeOptions() { realtime.priority = 50; }
  /// The keys of config/mapper.yaml (tn/core/fields.hpp): the MapperOptions keys at the top level,
  /// clock; realtime (RealtimeOptions' own loader) and dds (the daemon's) noted.
  template <typename Fields>
  void fields(Fields& f) {
    mapper.fields(f);
    node_fields(f);
  }
  /// The keys beside MapperOptions'.
  template <typename Fields>
  void node_fields(Fields& f) {
    f("clock", clock, {"sim", "system"}, "sim: the tn clock is tn/clock (SITL); system: the system clock");
    f.note({"realtime.*", "", "", "", "RealtimeOptions::load (tn/core/realtime.hpp)",
            "SCHED_FIFO for the mapper thread (priority 50 by default)"});
    f.note({"dds.*", "", "", "", "ParticipantOptions::load (tn/transport/participant.hpp)", "the DDS participant"});
  }
  /// Every key but `dds`.
  Status load(const ConfigNode& root, const VehicleConfig& vehicle);
};

/// Invalid samples the subscribers dropped (for the heartbeat).
struct DroppedInputs {
  std::uint64_t points = 0, odometry = 0, imu = 0;
};

class MapperNode {
 public:
  static Expected<std::unique_ptr<MapperNode>> create(const MapperOptions& options);

  // --- inboxes (any thread)
  void push_odometry(const StampedPose& pose);
  /// A scan received at tn time `arrived`; the oldest pending one is dropped beyond 4.
  void push_scan(TimeNs stamp, bool world_frame, map::PointCloud&& points, TimeNs arrived);
  void note_imu(TimeNs stamp);

  // --- the main loop
  /// Feeds the odometry received, inserts pending scans (a scan waits for odometry past its stamp
  /// at most max_scan_wait_s of tn time).
  void step(TimeNs now);
  /// Scans were integrated since the last published window and a publish period passed (scan time).
  bool map_due() const;
  /// After publishing (ok) or failing to publish the window; `snapshot_s` the time it took.
  void map_published(bool ok, double snapshot_s);
  bool heartbeat_due(TimeNs now) { return heartbeat_.due(now); }
  Health health(TimeNs now) const;
  std::string heartbeat_detail(TimeNs now, const DroppedInputs& dropped) const;

  const MapperCore& core() const { return core_; }
  std::uint64_t published() const { return published_; }

 private:
  struct PendingScan {
    TimeNs stamp = 0;
    bool world = false;
    map::PointCloud points;
    TimeNs arrived = 0;  // tn clock
  };
  explicit MapperNode(MapperCore core);
  bool imu_fresh(TimeNs now) const;
  bool odometry_fresh(TimeNs now) const;

  MapperCore core_;
  PeriodGate heartbeat_;
  mutable std::mutex mu_;  // the inboxes
  std::deque<StampedPose> odom_inbox_;
  std::deque<PendingScan> scan_inbox_;
  std::uint64_t scans_overflow_ = 0;
  std::atomic<TimeNs> last_imu_{0};
  std::atomic<bool> have_imu_{false};
  // main loop only
  std::deque<PendingScan> pending_;
  std::deque<StampedPose> odom_batch_;
  std::uint64_t published_ = 0, published_seq_ = 0;
  bool published_once_ = false;
  TimeNs last_pub_stamp_ = 0;
  double snapshot_s_ = 0;
};

}  // namespace tn::mapper
