#pragma once
// A flight along a generated world's route as tn-mapper sees it, for the map tests and benchmarks:
// the simulator's Mid-360-like LiDAR (config/driver.yaml: 20 000 rays per scan at 10 Hz, −7..52°,
// 40 m, 2 cm range noise, pitched 15° nose-down, 5 cm above the body centre) ray-cast against the
// exact mesh, each scan inserted into an OccupancyMap with tn-mapper's settings (config/mapper.yaml:
// 24 × 24 × 5 m window, 20 m range cap, 0.3 m minimum range, re-centred when the vehicle is 0.5 m
// off centre; h = 0.08 m, r = 0.25 m from config/vehicle.yaml) after sliding the window to the
// vehicle, as MapperCore::insert does. The vehicle flies the route (start, then each gap's approach,
// centre and exit, then the goal) at a constant speed, level, facing along the route.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "tn/core/status.hpp"
#include "tn/map/occupancy.hpp"
#include "tn/map/world.hpp"
#include "tn/sim/lidar.hpp"
#include "tn/sim/raycast.hpp"

namespace tn::maptest {

struct FlightOptions {
  std::string world = "forest";                         ///< "forest" or "maze".
  std::uint64_t seed = 1;                               ///< World seed.
  double speed_mps = 2.0;                               ///< Along the route [m/s].
  double start_along_m = 0.0;                           ///< Route distance of the first scan [m].
  int points_per_scan = 20000;                          ///< LiDAR rays per scan.
  Eigen::Vector3d window_size_m{24.0, 24.0, 5.0};       ///< Mapper window [m].
  double resolution_m = 0.08, lrm_resolution_m = 0.25;  ///< h, r [m].
  double range_cap_m = 20.0;                            ///< Mapper range cap [m].
  double recenter_distance_m = 0.5;                     ///< Mapper re-centring distance [m].
};

class Flight {
 public:
  static Expected<Flight> create(const FlightOptions& o) {
    Flight f;
    f.opt_ = o;
    auto w = o.world == "maze" ? map::make_maze(o.seed) : map::make_forest(o.seed);
    if (!w) return w.status();
    f.world_ = std::move(*w);
    auto bvh = sim::MeshBvh::build(f.world_.mesh);
    if (!bvh) return bvh.status();
    f.bvh_ = std::move(*bvh);
    sim::LidarOptions lo;
    lo.points_per_scan = o.points_per_scan;
    lo.translation_m = Eigen::Vector3d(0, 0, 0.05);
    lo.rpy_deg = Eigen::Vector3d(0, 15, 0);
    auto lidar = sim::Lidar::create(lo);
    if (!lidar) return lidar.status();
    f.lidar_ = std::move(*lidar);
    f.route_.push_back(f.world_.start);
    for (const map::Gap& g : f.world_.gaps) {
      f.route_.push_back(g.center - 1.5 * g.normal);
      f.route_.push_back(g.center);
      f.route_.push_back(g.center + 1.0 * g.normal);
    }
    f.route_.push_back(f.world_.goal);
    map::OccupancyOptions mo;
    mo.window_size_m = o.window_size_m;
    mo.resolution_m = o.resolution_m;
    mo.lrm_resolution_m = o.lrm_resolution_m;
    mo.range_cap_m = o.range_cap_m;
    mo.min_range_m = 0.3;
    mo.recenter_distance_m = o.recenter_distance_m;
    f.along_ = o.start_along_m;
    auto m = map::OccupancyMap::create(mo, f.position(f.along_));
    if (!m) return m.status();
    f.map_ = std::move(*m);
    return f;
  }

  /// One scan as the mapper receives it: the sensor pose and the returns in the sensor frame.
  struct Scan {
    TimeNs stamp = 0;
    Eigen::Vector3d body_position = Eigen::Vector3d::Zero();  ///< [m] the window follows it.
    sim::Pose sensor;                                         ///< T_world_sensor.
    map::PointCloud points;                                   ///< Sensor frame [m].
  };

  /// The next LiDAR period's scan (the vehicle moves on); nothing is inserted.
  Scan next_scan() {
    const Eigen::Vector3d p = position(along_);
    const Eigen::Vector3d d = position(along_ + 0.1) - p;
    const double yaw = d.head<2>().norm() > 1e-6 ? std::atan2(d.y(), d.x()) : 0.0;
    const sim::Pose body{p, Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()))};
    Scan s;
    s.stamp = static_cast<TimeNs>(scans_) * 100'000'000;
    s.body_position = p;
    lidar_.scan_into(bvh_, body, s.stamp, lidar_scan_);
    s.sensor = body * lidar_.options().extrinsic();
    s.points.reserve(lidar_scan_.points.size());
    for (const auto& q : lidar_scan_.points) s.points.emplace_back(q.x, q.y, q.z);
    ++scans_;
    along_ += opt_.speed_mps * 0.1;
    return s;
  }
  /// As MapperCore::insert: slide the window to the vehicle, insert the scan.
  Status insert(const Scan& s) {
    auto moved = map_->slide_to(s.body_position);
    if (!moved) return moved.status();
    auto st = map_->insert_scan(s.sensor.p, s.sensor.q, s.points, s.stamp);
    return st ? Status::Ok() : st.status();
  }
  /// One LiDAR period: the next scan, inserted.
  Status step() { return insert(next_scan()); }

  map::OccupancyMap& map() { return *map_; }
  const map::World& world() const { return world_; }
  int scans() const { return scans_; }

  /// The point `s` metres along the route (clamped to its ends).
  Eigen::Vector3d position(double s) const {
    for (std::size_t i = 0; i + 1 < route_.size(); ++i) {
      const double len = (route_[i + 1] - route_[i]).norm();
      if (s <= len) return route_[i] + (route_[i + 1] - route_[i]) * (len > 0 ? std::max(0.0, s) / len : 0.0);
      s -= len;
    }
    return route_.back();
  }

 private:
  Flight() = default;
  FlightOptions opt_;
  map::World world_;
  sim::MeshBvh bvh_;
  sim::Lidar lidar_;
  std::vector<Eigen::Vector3d> route_;
  std::optional<map::OccupancyMap> map_;
  sim::LidarScan lidar_scan_;
  double along_ = 0.0;
  int scans_ = 0;
};

/// Counts the HRM cells whose state changed from `before` to `after` (same window placement) by
/// what they became: turned[0] occupied, [1] free, [2] unknown.
inline void count_turned(const map::OccupancySnapshot& before, const map::OccupancySnapshot& after,
                         std::array<std::size_t, 3>& turned) {
  for (int z = 0; z < after.dims.z(); ++z)
    for (int y = 0; y < after.dims.y(); ++y)
      for (int x = 0; x < after.dims.x(); ++x) {
        const map::CellState was = before.state({x, y, z}), is = after.state({x, y, z});
        if (was != is) ++turned[is == map::CellState::kOccupied ? 0 : is == map::CellState::kFree ? 1 : 2];
      }
}

}  // namespace tn::maptest
