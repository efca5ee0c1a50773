#include "tn/sitl/observer.hpp"

#include <cmath>

#include "tn/transport/map_msgs.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/topics.hpp"
#include "tn/transport/trajectory_msg.hpp"

namespace tn::sitl {
namespace tt = tn::transport;

/// The participant first: it outlives the readers.
struct BusObserver::Subscriptions {
  std::optional<tt::Participant> participant;
  std::optional<tt::Subscriber<tn_msgs::SimClock>> clock;
  std::optional<tt::Subscriber<tn_msgs::Odometry>> truth;
  std::optional<tt::Subscriber<tn_msgs::PointCloud>> cloud;
  std::optional<tt::Subscriber<tn_msgs::Trajectory>> traj;
  std::optional<tt::Subscriber<tn_msgs::PlannerStatus>> status;
  std::optional<tt::Subscriber<tn_msgs::Heartbeat>> heartbeat;
  std::optional<tt::Subscriber<tn_msgs::OccupancyMap>> map;

  template <typename T, typename F>
  Status add(std::optional<tt::Subscriber<T>>& slot, std::string_view topic, F on_sample) {
    tt::SubscriberOptions<T> o;
    o.on_sample = [f = std::move(on_sample)](const T& m, const tt::ReceiveInfo&) { f(m); };
    auto s = tt::Subscriber<T>::create(*participant, topic, std::move(o));
    if (!s) return s.status();
    slot.emplace(std::move(*s));
    return Status::Ok();
  }
};

namespace {

StatusRow status_row(const tn_msgs::PlannerStatus& m) {
  StatusRow r;
  r.plan_id = m.plan_id();
  r.state = static_cast<int>(m.state());
  r.lqmt = m.time_lqmt_s();
  r.search = m.time_search_s();
  r.corridor = m.time_corridor_s();
  r.se3 = m.time_se3_s();
  r.r3 = m.time_r3_s();
  r.verify = m.time_verify_s();
  r.refine = m.time_refine_s();
  r.total = m.time_total_s();
  r.segments = static_cast<int>(m.segment_decisions().size());
  for (auto d : m.segment_decisions()) r.se3_segments += d == tn_msgs::SEGMENT_DECISION_SE3;
  r.stamp = m.header().stamp_ns();
  r.reason = m.reason();
  r.recovery = m.recovery();
  return r;
}

}  // namespace

BusObserver::BusObserver(const ObserverOptions& options) : options_(options), subs_(std::make_unique<Subscriptions>()) {
  const Eigen::Vector3d rpy = options_.lidar_rpy_deg * (M_PI / 180.0);
  lidar_R_ =
      (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  wall1_ = first_wall(options_.world);
}

BusObserver::~BusObserver() = default;

Expected<std::unique_ptr<BusObserver>> BusObserver::create(const ObserverOptions& options) {
  std::unique_ptr<BusObserver> o(new BusObserver(options));
  tt::ParticipantOptions po;
  po.domain_id = options.domain_id;
  po.name = "tn-fly";
  po.identity = "tn-spy";  // DDS Security: it only watches the bus
  auto dp = tt::Participant::create(po);
  if (!dp) return dp.status();
  o->subs_->participant.emplace(std::move(*dp));
  TN_RETURN_IF_ERROR(o->subscribe());
  return o;
}

Status BusObserver::subscribe() {
  Subscriptions& s = *subs_;
  TN_RETURN_IF_ERROR(s.add(s.clock, tt::topics::kClock, [this](const tn_msgs::SimClock& m) {
    std::lock_guard<std::mutex> lock(mu_);
    obs_.on_clock(m.stamp_ns(), m.rate_factor());
  }));
  TN_RETURN_IF_ERROR(s.add(s.truth, tt::topics::kGroundTruth, [this](const tn_msgs::Odometry& m) {
    const tt::OdometryFields f = tt::odometry_from_msg(m);
    std::lock_guard<std::mutex> lock(mu_);
    if (obs_.on_truth({f.stamp_ns, f.position, f.linear_velocity, f.orientation}) && wall1_ && !obs_.first_wall_scan_ns)
      truth_by_stamp_[f.stamp_ns] = obs_.truth.size() - 1;
  }));
  TN_RETURN_IF_ERROR(s.add(s.cloud, tt::topics::kLidarPoints, [this](const tn_msgs::PointCloud& m) {
    std::lock_guard<std::mutex> lock(mu_);
    if (m.point_stride() == 4) on_cloud(m.header().stamp_ns(), m.data());
  }));
  TN_RETURN_IF_ERROR(s.add(s.traj, tt::topics::kTrajectory, [this](const tn_msgs::Trajectory& m) {
    tt::TrajectoryMeta meta;
    auto tr = tt::from_msg(m, &meta);
    if (!tr) return;
    std::lock_guard<std::mutex> lock(mu_);
    obs_.on_plan(meta.plan_id, meta.start_time_ns, std::move(*tr));
  }));
  TN_RETURN_IF_ERROR(s.add(s.map, tt::topics::kMap, [this](const tn_msgs::OccupancyMap& m) {
    auto snap = tt::from_msg(m);
    if (!snap) return;
    auto keep = std::make_shared<const map::OccupancySnapshot>(std::move(*snap));
    std::lock_guard<std::mutex> lock(mu_);
    obs_.on_map(std::move(keep), options_.world ? options_.world->bounds : map::Aabb{});
  }));
  TN_RETURN_IF_ERROR(s.add(s.status, tt::topics::kPlannerStatus, [this](const tn_msgs::PlannerStatus& m) {
    StatusRow r = status_row(m);
    std::lock_guard<std::mutex> lock(mu_);
    obs_.on_status(std::move(r), m.state() == tn_msgs::PLANNER_STATE_GOAL_REACHED);
  }));
  return s.add(s.heartbeat, tt::topics::kHeartbeat, [this](const tn_msgs::Heartbeat& m) {
    std::lock_guard<std::mutex> lock(mu_);
    obs_.on_heartbeat(m.node_name(), static_cast<int>(m.state()), m.state() == tn_msgs::NODE_STATE_STOPPING,
                      m.detail());
  });
}

void BusObserver::on_cloud(TimeNs stamp, const std::vector<float>& points) {
  if (!wall1_ || obs_.first_wall_scan_ns) return;
  pending_clouds_.emplace_back(stamp, points);
  // Clouds wait for the ground truth of their stamp (a few ms); checked in stamp order.
  while (!pending_clouds_.empty() && !obs_.first_wall_scan_ns) {
    const auto& [t, pts] = pending_clouds_.front();
    const auto it = truth_by_stamp_.find(t);
    if (it == truth_by_stamp_.end() && pending_clouds_.size() < 4) break;
    if (it != truth_by_stamp_.end()) {  // else: no pose for it, skipped
      const std::size_t n = first_wall_hits(obs_.truth[it->second], pts);
      if (n >= 3) {
        obs_.first_wall_scan_ns = t;
        obs_.first_wall_points = n;
      }
    }
    pending_clouds_.erase(pending_clouds_.begin());
  }
  if (obs_.first_wall_scan_ns) {
    pending_clouds_.clear();
    truth_by_stamp_.clear();
  }
}

std::size_t BusObserver::first_wall_hits(const TruthSample& pose, const std::vector<float>& pts) const {
  std::size_t n = 0;
  const map::Aabb inner = options_.world->bounds.expanded(-0.2);
  const Eigen::Matrix3d R = pose.q.toRotationMatrix();
  for (std::size_t i = 0; i + 3 < pts.size(); i += 4) {
    const Eigen::Vector3d q =
        pose.p + R * (options_.lidar_translation_m + lidar_R_ * Eigen::Vector3d(pts[i], pts[i + 1], pts[i + 2]));
    if (std::abs((q - wall1_->center).dot(wall1_->normal)) < 0.5 * wall1_->thickness + 0.15 && inner.contains(q)) ++n;
  }
  return n;
}

Observation BusObserver::finish() {
  Subscriptions& s = *subs_;
  s.map.reset();
  s.heartbeat.reset();
  s.status.reset();
  s.traj.reset();
  s.cloud.reset();
  s.truth.reset();
  s.clock.reset();
  std::lock_guard<std::mutex> lock(mu_);
  return std::move(obs_);
}

}  // namespace tn::sitl
