#include "tn/mapper/mapper_node.hpp"

#include <utility>

#include "tn/core/log.hpp"

namespace tn::mapper {

Status MapperNodeOptions::load(const ConfigNode& root, const VehicleConfig& vehicle) {
  TN_RETURN_IF_ERROR(mapper.load(root, vehicle));
  fields::Loader own(root);
  node_fields(own);
  TN_RETURN_IF_ERROR(own.status());
  auto rt = root.child("realtime");
  if (!rt) return rt.status();
  return realtime.load(*rt);
}

Expected<std::unique_ptr<MapperNode>> MapperNode::create(const MapperOptions& options) {
  auto core = MapperCore::create(options);
  if (!core) return core.status();
  return std::unique_ptr<MapperNode>(new MapperNode(std::move(*core)));
}

MapperNode::MapperNode(MapperCore core)
    : core_(std::move(core)), heartbeat_(s_to_ns(core_.options().heartbeat_period_s)) {}

void MapperNode::push_odometry(const StampedPose& pose) {
  std::lock_guard<std::mutex> lock(mu_);
  odom_inbox_.push_back(pose);
}

void MapperNode::push_scan(TimeNs stamp, bool world_frame, map::PointCloud&& points, TimeNs arrived) {
  PendingScan s{stamp, world_frame, std::move(points), arrived};
  std::lock_guard<std::mutex> lock(mu_);
  scan_inbox_.push_back(std::move(s));
  while (scan_inbox_.size() > 4) {  // the mapper fell behind: drop the oldest
    scan_inbox_.pop_front();
    ++scans_overflow_;
  }
}

void MapperNode::note_imu(TimeNs stamp) {
  last_imu_ = stamp;
  have_imu_ = true;
}

void MapperNode::step(TimeNs now) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    odom_batch_.swap(odom_inbox_);
    while (!scan_inbox_.empty()) {
      pending_.push_back(std::move(scan_inbox_.front()));
      scan_inbox_.pop_front();
    }
  }
  for (const auto& o : odom_batch_) core_.add_odometry(o);
  odom_batch_.clear();
  while (!pending_.empty()) {
    PendingScan& s = pending_.front();
    const auto r = core_.insert(s.stamp, s.points, s.world);
    if (r == MapperCore::Insert::kWait && ns_to_s(now - s.arrived) < core_.options().max_scan_wait_s)
      break;  // odometry for its stamp not here yet
    pending_.pop_front();
  }
}

bool MapperNode::map_due() const {
  const TimeNs period = s_to_ns(1.0 / core_.options().publish_rate_hz);
  return core_.map_seq() != published_seq_ &&
         (!published_once_ || core_.map().stamp() - last_pub_stamp_ >= period - period / 10);
}

void MapperNode::map_published(bool ok, double snapshot_s) {
  snapshot_s_ = snapshot_s;
  if (!ok) return;
  ++published_;
  published_seq_ = core_.map_seq();
  last_pub_stamp_ = core_.map().stamp();
  published_once_ = true;
}

bool MapperNode::imu_fresh(TimeNs now) const {
  return have_imu_ && ns_to_s(now - last_imu_.load()) <= core_.options().imu_timeout_s;
}

bool MapperNode::odometry_fresh(TimeNs now) const {
  const auto newest = core_.poses().newest();
  return newest && ns_to_s(now - newest->stamp) <= core_.options().imu_timeout_s;
}

Health MapperNode::health(TimeNs now) const {
  if (core_.counters().scans_inserted == 0) return Health::kStarting;
  return imu_fresh(now) && odometry_fresh(now) ? Health::kRunning : Health::kDegraded;
}

std::string MapperNode::heartbeat_detail(TimeNs now, const DroppedInputs& dropped) const {
  const auto& c = core_.counters();
  std::uint64_t overflow;
  {
    std::lock_guard<std::mutex> lock(mu_);
    overflow = scans_overflow_;
  }
  return str("maps ", published_, " seq ", core_.map_seq(), " scans ", c.scans_inserted, " no_pose ", c.scans_no_pose,
             " failed ", c.scans_failed, " overflow ", overflow, " invalid pts/odom/imu ", dropped.points, "/",
             dropped.odometry, "/", dropped.imu, " snapshot_ms ", snapshot_s_ * 1e3, imu_fresh(now) ? "" : " imu stale",
             odometry_fresh(now) ? "" : " odometry stale");
}

}  // namespace tn::mapper
