#pragma once
// `tn fly`'s view of the bus: its own DDS participant (tn::transport) subscribed to the clock,
// ground truth, LiDAR, plans, maps, planner status and heartbeats, filling one Observation.
#include <memory>
#include <mutex>
#include <optional>

#include "tn/core/status.hpp"
#include "tn/map/world.hpp"
#include "tn/sitl/observation.hpp"

namespace tn::sitl {

struct ObserverOptions {
  int domain_id = 0;                    ///< DDS domain of the flight.
  std::optional<map::WorldInfo> world;  ///< World YAML: its box (seen space) and gaps (first wall).
  /// The LiDAR mount T_body_sensor (clouds are in the sensor frame): the driver's
  /// sim.lidar.extrinsic; translation [m] and roll, pitch, yaw [deg] (R = Rz·Ry·Rx).
  Eigen::Vector3d lidar_translation_m = Eigen::Vector3d(0.0, 0.0, 0.05);
  Eigen::Vector3d lidar_rpy_deg = Eigen::Vector3d::Zero();
};

class BusObserver {
 public:
  /// Joins the domain (participant "tn-fly", DDS Security identity tn-spy) and subscribes.
  static Expected<std::unique_ptr<BusObserver>> create(const ObserverOptions& options);
  ~BusObserver();
  BusObserver(const BusObserver&) = delete;
  BusObserver& operator=(const BusObserver&) = delete;

  /// Calls f(observation) under the lock the DDS threads take.
  template <typename F>
  decltype(auto) locked(F&& f) {
    std::lock_guard<std::mutex> lock(mu_);
    return f(obs_);
  }
  /// Unsubscribes (no callback runs after it) and hands over what was observed.
  Observation finish();

 private:
  struct Subscriptions;
  explicit BusObserver(const ObserverOptions& options);
  Status subscribe();
  void on_cloud(TimeNs stamp, const std::vector<float>& points);
  std::size_t first_wall_hits(const TruthSample& pose, const std::vector<float>& points) const;

  ObserverOptions options_;
  std::optional<map::Gap> wall1_;  ///< The wall nearest the start (first-wall scan), if gaps are known.
  Eigen::Matrix3d lidar_R_ = Eigen::Matrix3d::Identity();
  std::mutex mu_;
  Observation obs_;
  // Clouds waiting for the ground truth of their stamp (first-wall detection only).
  std::vector<std::pair<TimeNs, std::vector<float>>> pending_clouds_;
  std::map<TimeNs, std::size_t> truth_by_stamp_;
  std::unique_ptr<Subscriptions> subs_;
};

}  // namespace tn::sitl
