#pragma once
// A Livox-Mid360-like LiDAR ray-cast against the world's exact mesh.
//
// Pattern: each scan fires `points_per_scan` rays on a spherical Fibonacci (golden-angle) lattice
// over the band of elevations [vertical_min, vertical_max], uniform in solid angle (uniform in
// sin(elevation)). Ray i of scan k has
//   sin(el) = sin(el_min) + (sin(el_max) − sin(el_min))·frac((i + ½ + δ_k) / N),
//   az      = i·(golden angle) + 2π·β_k,
// where (δ_k, β_k) = frac(k·(α₁, α₂)) is the R2 low-discrepancy sequence (Roberts 2018): it spreads
// the per-scan translations of the lattice evenly over the lattice's fundamental domain, so
// successive scans fill each other's gaps (coverage keeps improving over time, like the real
// sensor's non-repetitive pattern, though not its rosette). A horizontal FOV < 360° uses the
// golden-ratio sequence across the azimuth span instead of the golden angle.
// Ray i is fired at stamp + i/N · scan period (its time offset).
//
// Returns: points (x, y, z, intensity) as float32 in the SENSOR frame (FLU, sensor mounted on the
// body by the extrinsic T_body_sensor), range noise N(0, σ²) along the ray (seeded), returns
// beyond range_max or closer than range_min dropped. Intensity = 100·|cos(incidence)| (0..100).
//
// Motion distortion: scan(pose_at, stamp) casts ray i from the body pose pose_at(stamp + t_i) and
// expresses it in the sensor frame at that same time (as the real sensor does: the points are not
// de-skewed); scan(pose, stamp) uses one pose for the whole scan (no distortion).

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "tn/core/clock.hpp"
#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/sim/pose.hpp"
#include "tn/sim/raycast.hpp"

namespace tn::sim {

struct LidarPoint {
  float x, y, z;    ///< [m] sensor frame FLU.
  float intensity;  ///< [0, 100]: 100·|cos(incidence angle)|.
};

struct LidarScan {
  TimeNs stamp = 0;                           ///< [ns] time of the scan's first ray.
  std::vector<LidarPoint> points;             ///< Returns, in firing order.
  std::vector<std::uint32_t> time_offset_ns;  ///< Per point: firing time − stamp [ns].
  std::uint64_t scan_index = 0;               ///< k: the pattern's scan counter.
  std::uint32_t rays_fired = 0;               ///< N (returns + misses).
};

struct LidarOptions {
  double horizontal_fov_deg = 360.0;                        ///< Azimuth span centred on sensor +x [deg], (0, 360].
  double vertical_min_deg = -7.0;                           ///< Lowest elevation [deg], [-90, vertical_max).
  double vertical_max_deg = 52.0;                           ///< Highest elevation [deg], (vertical_min, 90].
  double scan_rate_hz = 10.0;                               ///< Scans per second [Hz], (0, 100].
  int points_per_scan = 20000;                              ///< Rays per scan, [1, 1e6].
  double range_min_m = 0.1;                                 ///< Blind zone [m], [0, range_max).
  double range_max_m = 40.0;                                ///< Range cap [m], (0, 500].
  double range_noise_sigma_m = 0.02;                        ///< σ of the Gaussian range noise [m], [0, 1].
  std::uint64_t seed = 1;                                   ///< Noise seed (YAML: int ≥ 0).
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();  ///< Sensor origin in the body frame [m].
  Eigen::Vector3d rpy_deg = Eigen::Vector3d::Zero();        ///< Sensor → body rotation, roll/pitch/yaw [deg].

  /// Keys: horizontal_fov [deg], vertical_min [deg], vertical_max [deg], scan_rate [Hz],
  /// points_per_scan, range_min [m], range_max [m], range_noise [m], seed, extrinsic.translation [m],
  /// extrinsic.rpy [deg].
  Status load(const ConfigNode& node);
  Status validate() const;
  Pose extrinsic() const;  ///< T_body_sensor.
  TimeNs period_ns() const;
};

class Lidar {
 public:
  explicit Lidar(const LidarOptions& options = {});
  static Expected<Lidar> create(const LidarOptions& options);

  /// One scan from a fixed body pose (no motion distortion). Advances the scan counter and the noise.
  LidarScan scan(const MeshBvh& world, const Pose& body_pose, TimeNs stamp);
  /// One motion-distorted scan: ray i from `body_pose_at(stamp + t_i)`.
  LidarScan scan(const MeshBvh& world, const std::function<Pose(TimeNs)>& body_pose_at, TimeNs stamp);
  /// The same, into a reused scan (no allocation once its vectors have grown).
  void scan_into(const MeshBvh& world, const Pose& body_pose, TimeNs stamp, LidarScan& out);

  /// Unit direction of ray i of scan k in the sensor frame, and its time offset [ns].
  Eigen::Vector3d ray_direction(std::uint64_t k, int i) const;
  std::uint32_t ray_time_offset_ns(int i) const;

  const LidarOptions& options() const { return opt_; }
  std::uint64_t next_scan_index() const { return k_; }

 private:
  template <typename PoseAt>
  void scan_impl(const MeshBvh& world, PoseAt&& pose_at, TimeNs stamp, LidarScan& out);

  LidarOptions opt_;
  Pose extrinsic_;
  Rng rng_;
  std::uint64_t k_ = 0;
};

}  // namespace tn::sim
