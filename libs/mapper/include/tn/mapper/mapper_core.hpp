#pragma once
// tn-mapper's logic, free of any transport (so it is unit-testable): an odometry pose buffer with
// interpolation, the LiDAR extrinsic, and the sliding tn::map::OccupancyMap.
//
// Extrinsic handling: scans arrive in the SENSOR frame (frame_id "lidar", FLU, as the simulator's
// Mid360-like LiDAR and a real sensor driver emit them). The sensor pose at the scan stamp is
//   T_world_sensor = T_world_body(stamp) · T_body_sensor,
// T_world_body interpolated from tn/odometry (linear in position, slerp in attitude) between the two
// samples that bracket the stamp, T_body_sensor from `lidar_extrinsic` in config/mapper.yaml, which
// must equal the driver's `lidar.extrinsic` (translation [m], roll/pitch/yaw [deg], sensor → body,
// R = Rz·Ry·Rx, the tn::sim::LidarOptions convention). Scans already in "world" are inserted as they
// are, cast from the sensor origin computed the same way.
// Motion distortion: the message carries no per-point times, so a scan is inserted at the pose of
// its stamp (no de-skew); the IMU is used as a freshness check of the sensor stream only.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <deque>
#include <optional>

#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/fields.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/occupancy.hpp"

namespace tn::mapper {

struct MapperOptions {
  /// The window and log-odds model; resolution / lrm_resolution default to the vehicle's h / r.
  map::OccupancyOptions occupancy;
  Eigen::Vector3d lidar_translation_m = Eigen::Vector3d::Zero();  ///< Sensor origin in the body frame [m].
  Eigen::Vector3d lidar_rpy_deg = Eigen::Vector3d::Zero();        ///< Sensor → body roll, pitch, yaw [deg].
  double odometry_buffer_s = 1.0;                                 ///< Odometry history kept [s], (0, 60].
  double max_odometry_gap_s = 0.05;  ///< Bracketing samples farther apart than this: no pose [s], (0, 1].
  double max_scan_wait_s = 0.2;      ///< A scan waits at most this for odometry past its stamp [s], [0, 5].
  double publish_rate_hz = 10.0;     ///< Snapshot rate on the tn clock [Hz], [5, 100].
  double imu_timeout_s = 0.2;        ///< IMU older than this marks the sensor stream stale [s], (0, 10].
  double heartbeat_period_s = 0.5;   ///< [s], (0, 10].
  Eigen::Vector3d window_offset_m = Eigen::Vector3d::Zero();  ///< Window centre − vehicle position [m].
  /// The vehicle starts in free space: with the first scan, unknown cells within this distance of the
  /// body centre become free (the LiDAR's vertical field of view leaves the space right below the
  /// sensor unseen, which would block the planner's start cell). 0 = off. [m], [0, 5].
  double start_free_radius_m = 0.0;
  /// Where the vehicle is, there is no obstacle: with every scan, unknown cells within this distance
  /// of the body centre at the scan's stamp become free (observed cells keep their state). Without
  /// it a vehicle that stops low, after a mapper restart, sits in unknown space it cannot see (the
  /// LiDAR's lower field of view ends at -7 deg) and no plan can start there. Keep it about the body
  /// radius: beyond, unseen surfaces near a gap would be freed. 0 = off. [m], [0, 1].
  double body_free_radius_m = 0.0;

  /// The one list of its keys (tn/core/fields.hpp): load(), validate() and `tn config show mapper`;
  /// `occupancy` is read by load() with OccupancyOptions' own loader.
  template <typename Fields>
  void fields(Fields& f) {
    f.note({"occupancy.*", "", "", "", "OccupancyOptions::load (tn/map/occupancy.hpp)",
            "the sliding log-odds map; resolution and lrm_resolution default to the vehicle's h and r"});
    f("lidar_extrinsic.translation", lidar_translation_m, Range::Closed(-10, 10), "m",
      "LiDAR origin in the body frame FLU (= the driver's lidar.extrinsic)");
    f("lidar_extrinsic.rpy", lidar_rpy_deg, Range::Closed(-360, 360), "deg",
      "sensor -> body roll, pitch, yaw (R = Rz Ry Rx; = the driver's)");
    f("odometry_buffer", odometry_buffer_s, Range::OpenClosed(0, 60), "s", "odometry history kept");
    f("max_odometry_gap", max_odometry_gap_s, Range::OpenClosed(0, 1), "s",
      "bracketing odometry samples farther apart: no pose (the scan is dropped)");
    f("max_scan_wait", max_scan_wait_s, Range::Closed(0, 5), "s",
      "a scan waits at most this for odometry past its stamp");
    f("publish_rate", publish_rate_hz, Range::Closed(5, 100), "Hz", "tn/map snapshots (tn clock)");
    f("imu_timeout", imu_timeout_s, Range::OpenClosed(0, 10), "s",
      "IMU / odometry older than this: heartbeat DEGRADED");
    f("heartbeat_period", heartbeat_period_s, Range::OpenClosed(0, 10), "s", "heartbeat period (tn clock)");
    f("window_offset", window_offset_m, Range::Closed(-100, 100), "m", "window centre - vehicle position");
    f("start_free_radius", start_free_radius_m, Range::Closed(0, 5), "m",
      "with the first scan, unknown cells this near the body centre become free; 0: off");
    f("body_free_radius", body_free_radius_m, Range::Closed(0, 1), "m",
      "with every scan, unknown cells this near the body centre become free; 0: off");
  }
  /// Reads the keys present (absent: defaults; `vehicle` gives the default resolutions).
  Status load(const ConfigNode& node, const VehicleConfig& vehicle);
  /// Every bound of the field list and the occupancy's (values set in code).
  Status validate() const;
  Eigen::Quaterniond lidar_rotation() const;  ///< Sensor → body.
};

struct StampedPose {
  TimeNs stamp = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
};

/// A short time-ordered odometry history with interpolation.
class PoseBuffer {
 public:
  enum class Lookup { kOk, kWait, kMissing };
  explicit PoseBuffer(double horizon_s = 1.0) : horizon_ns_(s_to_ns(horizon_s)) {}
  /// Appends a sample; older-than-newest or non-finite samples are refused (returns false).
  bool push(const StampedPose& s);
  /// Pose at `t`: kWait if t is newer than every sample, kMissing if older than the history or if
  /// the bracketing samples are more than `max_gap_s` apart.
  Lookup at(TimeNs t, double max_gap_s, StampedPose& out) const;
  std::size_t size() const { return buf_.size(); }
  std::optional<StampedPose> newest() const;

 private:
  TimeNs horizon_ns_;
  std::deque<StampedPose> buf_;
};

struct MapperCounters {
  std::uint64_t scans_inserted = 0;
  std::uint64_t scans_no_pose = 0;     ///< Dropped: no odometry bracketing the stamp.
  std::uint64_t scans_failed = 0;      ///< Dropped: the map refused them (non-finite origin, ...).
  std::uint64_t odometry_refused = 0;  ///< Out of order or non-finite.
  std::uint64_t points_ignored = 0;    ///< Non-finite or too near points inside inserted scans.
};

class MapperCore {
 public:
  enum class Insert { kInserted, kWait, kDropped };

  static Expected<MapperCore> create(const MapperOptions& options);
  void add_odometry(const StampedPose& pose);
  /// Inserts a scan stamped `stamp` whose points are in the sensor frame (`world_frame` false) or
  /// the world. kWait: odometry has not reached the stamp yet (call again later).
  Insert insert(TimeNs stamp, const map::PointCloud& points, bool world_frame);
  /// The window moves with the vehicle (centre = its position at the newest scan's stamp + window_offset).
  const map::OccupancyMap& map() const { return map_; }
  std::uint64_t map_seq() const { return seq_; }  ///< Scans integrated so far.
  Eigen::Vector3d window_center() const { return center_; }
  const MapperCounters& counters() const { return counters_; }
  const MapperOptions& options() const { return opt_; }
  const PoseBuffer& poses() const { return poses_; }

 private:
  MapperCore(const MapperOptions& o, map::OccupancyMap m) : opt_(o), map_(std::move(m)), poses_(o.odometry_buffer_s) {}
  MapperOptions opt_;
  map::OccupancyMap map_;
  PoseBuffer poses_;
  std::uint64_t seq_ = 0;
  bool start_freed_ = false;
  Eigen::Vector3d center_ = Eigen::Vector3d::Zero();
  MapperCounters counters_;
};

}  // namespace tn::mapper
