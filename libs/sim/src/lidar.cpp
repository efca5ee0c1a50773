#include "tn/sim/lidar.hpp"

#include <cmath>

namespace tn::sim {

namespace {
constexpr double kDeg = M_PI / 180.0;
const double kGoldenAngle = M_PI * (3.0 - std::sqrt(5.0));  // 2π/φ²
// Per-scan lattice shifts: the R2 sequence (Roberts 2018, from the plastic number), low-discrepancy
// over the lattice's fundamental domain [0, 1/N) × [0, 2π) of (sin-elevation, azimuth) translations.
constexpr double kR2a = 0.7548776662466927;
constexpr double kR2b = 0.5698402909980532;
constexpr double kPhi = 0.6180339887498949;  // frac(golden ratio), for the partial-azimuth pattern
inline double frac(double x) { return x - std::floor(x); }
}  // namespace

Status LidarOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("horizontal_fov", horizontal_fov_deg, Range::OpenClosed(0, 360), "deg"));
  TN_RETURN_IF_ERROR(node.get("vertical_min", vertical_min_deg, Range::Closed(-90, 90), "deg"));
  TN_RETURN_IF_ERROR(node.get("vertical_max", vertical_max_deg, Range::Closed(-90, 90), "deg"));
  TN_RETURN_IF_ERROR(node.get("scan_rate", scan_rate_hz, Range::OpenClosed(0, 100), "Hz"));
  TN_RETURN_IF_ERROR(node.get("points_per_scan", points_per_scan, Range::Closed(1, 1e6)));
  TN_RETURN_IF_ERROR(node.get("range_min", range_min_m, Range::Closed(0, 500), "m"));
  TN_RETURN_IF_ERROR(node.get("range_max", range_max_m, Range::OpenClosed(0, 500), "m"));
  TN_RETURN_IF_ERROR(node.get("range_noise", range_noise_sigma_m, Range::Closed(0, 1), "m"));
  int seed_i = static_cast<int>(seed);
  TN_RETURN_IF_ERROR(node.get("seed", seed_i, Range::Closed(0, 2147483647)));
  seed = static_cast<std::uint64_t>(seed_i);
  TN_RETURN_IF_ERROR(node.get("extrinsic.translation", translation_m, Range::Closed(-10, 10), "m"));
  TN_RETURN_IF_ERROR(node.get("extrinsic.rpy", rpy_deg, Range::Closed(-360, 360), "deg"));
  return validate().with_context(node.where());
}

Status LidarOptions::validate() const {
  if (!(horizontal_fov_deg > 0 && horizontal_fov_deg <= 360))
    return InvalidArgument("lidar.horizontal_fov = ", horizontal_fov_deg, " is outside (0, 360] deg");
  if (!(vertical_min_deg >= -90 && vertical_max_deg <= 90 && vertical_min_deg < vertical_max_deg))
    return InvalidArgument("lidar: need -90 <= vertical_min < vertical_max <= 90 deg (got ", vertical_min_deg, ", ",
                           vertical_max_deg, ")");
  if (!(scan_rate_hz > 0 && scan_rate_hz <= 100))
    return InvalidArgument("lidar.scan_rate = ", scan_rate_hz, " is outside (0, 100] Hz");
  if (points_per_scan < 1 || points_per_scan > 1000000)
    return InvalidArgument("lidar.points_per_scan = ", points_per_scan, " is outside [1, 1e6]");
  if (!(range_max_m > 0 && range_max_m <= 500))
    return InvalidArgument("lidar.range_max = ", range_max_m, " is outside (0, 500] m");
  if (!(range_min_m >= 0 && range_min_m < range_max_m))
    return InvalidArgument("lidar.range_min = ", range_min_m, " must lie in [0, range_max)");
  if (!(range_noise_sigma_m >= 0 && range_noise_sigma_m <= 1))
    return InvalidArgument("lidar.range_noise = ", range_noise_sigma_m, " is outside [0, 1] m");
  if (!translation_m.allFinite() || !rpy_deg.allFinite()) return InvalidArgument("lidar.extrinsic: non-finite value");
  return Status::Ok();
}

Pose LidarOptions::extrinsic() const {
  return Pose{translation_m, quat_from_rpy(rpy_deg.x() * kDeg, rpy_deg.y() * kDeg, rpy_deg.z() * kDeg)};
}

TimeNs LidarOptions::period_ns() const { return s_to_ns(1.0 / scan_rate_hz); }

Lidar::Lidar(const LidarOptions& options) : opt_(options), extrinsic_(options.extrinsic()), rng_(options.seed) {}

Expected<Lidar> Lidar::create(const LidarOptions& options) {
  TN_RETURN_IF_ERROR(options.validate());
  return Lidar(options);
}

Eigen::Vector3d Lidar::ray_direction(std::uint64_t k, int i) const {
  const double n = opt_.points_per_scan;
  const double s0 = std::sin(opt_.vertical_min_deg * kDeg), s1 = std::sin(opt_.vertical_max_deg * kDeg);
  const double kk = static_cast<double>(k % 1000003);
  const double delta = frac(kk * kR2a);
  const double sz = s0 + (s1 - s0) * frac((i + 0.5 + delta) / n);
  const double cz = std::sqrt(std::max(0.0, 1.0 - sz * sz));
  double az;
  const double az_offset = 2.0 * M_PI * frac(kk * kR2b);
  if (opt_.horizontal_fov_deg >= 360.0) {
    az = i * kGoldenAngle + az_offset;
  } else {
    // Golden-ratio sequence over the azimuth span centred on +x.
    const double span = opt_.horizontal_fov_deg * kDeg;
    az = (frac(i * kPhi + az_offset / (2.0 * M_PI)) - 0.5) * span;
  }
  return {cz * std::cos(az), cz * std::sin(az), sz};
}

std::uint32_t Lidar::ray_time_offset_ns(int i) const {
  return static_cast<std::uint32_t>(static_cast<double>(opt_.period_ns()) * i / opt_.points_per_scan);
}

template <typename PoseAt>
void Lidar::scan_impl(const MeshBvh& world, PoseAt&& pose_at, TimeNs stamp, LidarScan& out) {
  out.stamp = stamp;
  out.scan_index = k_;
  out.rays_fired = static_cast<std::uint32_t>(opt_.points_per_scan);
  out.points.clear();
  out.time_offset_ns.clear();
  for (int i = 0; i < opt_.points_per_scan; ++i) {
    const std::uint32_t dt = ray_time_offset_ns(i);
    const Pose sensor = pose_at(stamp + dt) * extrinsic_;
    const Eigen::Vector3d ds = ray_direction(k_, i);
    const Eigen::Vector3d dw = sensor.q * ds;
    const auto hit = world.raycast(sensor.p, dw, opt_.range_max_m);
    // One normal draw per ray, hit or not, so the noise sequence does not depend on the geometry.
    const double noise = opt_.range_noise_sigma_m > 0 ? opt_.range_noise_sigma_m * rng_.normal() : 0.0;
    if (!hit) continue;
    const double r = hit->distance + noise;
    if (r < opt_.range_min_m || r > opt_.range_max_m) continue;
    const double cos_inc = std::abs(hit->normal.dot(dw));
    const Eigen::Vector3d ps = ds * r;
    out.points.push_back(LidarPoint{static_cast<float>(ps.x()), static_cast<float>(ps.y()), static_cast<float>(ps.z()),
                                    static_cast<float>(100.0 * cos_inc)});
    out.time_offset_ns.push_back(dt);
  }
  ++k_;
}

void Lidar::scan_into(const MeshBvh& world, const Pose& body_pose, TimeNs stamp, LidarScan& out) {
  scan_impl(
      world, [&](TimeNs) -> const Pose& { return body_pose; }, stamp, out);
}

LidarScan Lidar::scan(const MeshBvh& world, const Pose& body_pose, TimeNs stamp) {
  LidarScan s;
  s.points.reserve(opt_.points_per_scan);
  s.time_offset_ns.reserve(opt_.points_per_scan);
  scan_into(world, body_pose, stamp, s);
  return s;
}

LidarScan Lidar::scan(const MeshBvh& world, const std::function<Pose(TimeNs)>& body_pose_at, TimeNs stamp) {
  LidarScan s;
  s.points.reserve(opt_.points_per_scan);
  s.time_offset_ns.reserve(opt_.points_per_scan);
  scan_impl(world, body_pose_at, stamp, s);
  return s;
}

}  // namespace tn::sim
