#include "tn/mapper/mapper_core.hpp"

#include <algorithm>
#include <cmath>

namespace tn::mapper {

Status MapperOptions::load(const ConfigNode& n, const VehicleConfig& vehicle) {
  occupancy.resolution_m = vehicle.half_height_m;
  occupancy.lrm_resolution_m = vehicle.radius_m;
  auto occ = n.child("occupancy");
  if (!occ) return occ.status();
  TN_RETURN_IF_ERROR(occupancy.load(*occ));
  TN_RETURN_IF_ERROR(fields::load(*this, n));
  return occupancy.validate();
}

Status MapperOptions::validate() const {
  TN_RETURN_IF_ERROR(fields::check(*this, "mapper"));
  return occupancy.validate();
}

Eigen::Quaterniond MapperOptions::lidar_rotation() const {
  const Eigen::Vector3d r = lidar_rpy_deg * (M_PI / 180.0);
  return Eigen::Quaterniond(Eigen::AngleAxisd(r.z(), Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(r.y(), Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(r.x(), Eigen::Vector3d::UnitX()));
}

bool PoseBuffer::push(const StampedPose& s) {
  if (!s.p.allFinite() || !s.q.coeffs().allFinite() || s.q.norm() < 0.5) return false;
  if (!buf_.empty() && s.stamp <= buf_.back().stamp) return false;
  StampedPose c = s;
  c.q.normalize();
  buf_.push_back(c);
  while (buf_.size() > 2 && buf_.back().stamp - buf_.front().stamp > horizon_ns_) buf_.pop_front();
  return true;
}

std::optional<StampedPose> PoseBuffer::newest() const {
  if (buf_.empty()) return std::nullopt;
  return buf_.back();
}

PoseBuffer::Lookup PoseBuffer::at(TimeNs t, double max_gap_s, StampedPose& out) const {
  if (buf_.empty() || t > buf_.back().stamp) return Lookup::kWait;
  if (t < buf_.front().stamp) return Lookup::kMissing;
  auto it = std::lower_bound(buf_.begin(), buf_.end(), t,
                             [](const StampedPose& a, TimeNs tt) { return a.stamp < tt; });  // first ≥ t
  if (it->stamp == t) {
    out = *it;
    return Lookup::kOk;
  }
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  if (ns_to_s(b.stamp - a.stamp) > max_gap_s) return Lookup::kMissing;
  const double u = static_cast<double>(t - a.stamp) / static_cast<double>(b.stamp - a.stamp);
  out.stamp = t;
  out.p = (1 - u) * a.p + u * b.p;
  out.q = a.q.slerp(u, b.q);
  return Lookup::kOk;
}

Expected<MapperCore> MapperCore::create(const MapperOptions& options) {
  auto m = map::OccupancyMap::create(options.occupancy);
  if (!m) return m.status();
  return MapperCore(options, std::move(*m));
}

void MapperCore::add_odometry(const StampedPose& pose) {
  if (!poses_.push(pose)) ++counters_.odometry_refused;
}

MapperCore::Insert MapperCore::insert(TimeNs stamp, const map::PointCloud& points, bool world_frame) {
  StampedPose body;
  const auto look = poses_.at(stamp, opt_.max_odometry_gap_s, body);
  if (look == PoseBuffer::Lookup::kWait) {
    const auto newest = poses_.newest();
    // Wait for odometry unless it is clearly not coming (newest sample already far past? no: older).
    if (newest && ns_to_s(stamp - newest->stamp) > opt_.max_scan_wait_s + opt_.max_odometry_gap_s) {
      ++counters_.scans_no_pose;
      return Insert::kDropped;
    }
    return Insert::kWait;
  }
  if (look == PoseBuffer::Lookup::kMissing) {
    ++counters_.scans_no_pose;
    return Insert::kDropped;
  }
  const Eigen::Quaterniond q_ws = body.q * opt_.lidar_rotation();
  const Eigen::Vector3d t_ws = body.q * opt_.lidar_translation_m + body.p;
  // The window follows the pose at the scan's stamp (not the newest odometry sample, which depends on
  // when the scan arrived): the same scans and odometry give the same maps, live or replayed.
  {
    center_ = body.p + opt_.window_offset_m;
    auto moved = map_.slide_to(center_);
    if (!moved) {
      ++counters_.scans_failed;
      return Insert::kDropped;
    }
  }
  auto st = world_frame ? map_.insert_scan(t_ws, points, stamp) : map_.insert_scan(t_ws, q_ws, points, stamp);
  if (!st) {
    ++counters_.scans_failed;
    return Insert::kDropped;
  }
  if (!start_freed_ && opt_.start_free_radius_m > 0) {
    map_.free_unknown_ball(body.p, opt_.start_free_radius_m);
    start_freed_ = true;
  }
  if (opt_.body_free_radius_m > 0) map_.free_unknown_ball(body.p, opt_.body_free_radius_m);
  counters_.points_ignored += st->ignored;
  ++counters_.scans_inserted;
  ++seq_;
  return Insert::kInserted;
}

}  // namespace tn::mapper
