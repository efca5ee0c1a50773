#pragma once
// tn-driver's backend sim on the bus: the DriverSink that publishes what the simulator emits
// (one reused message per topic; samples written counted per topic for the DRIVER line), and the
// tn/control command converted for the core.
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include "tn/core/log.hpp"
#include "tn/sim/driver_core.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/sensor_msgs.hpp"

namespace tn::driver {

namespace tt = transport;

inline sim::DriverCommand::Mode to_mode(tn_msgs::ControlMode m) {
  switch (m) {
    case tn_msgs::CONTROL_MODE_DISARMED:
      return sim::DriverCommand::Mode::kDisarmed;
    case tn_msgs::CONTROL_MODE_IDLE:
      return sim::DriverCommand::Mode::kIdle;
    case tn_msgs::CONTROL_MODE_RATES:
      return sim::DriverCommand::Mode::kRates;
    case tn_msgs::CONTROL_MODE_EMERGENCY:
      return sim::DriverCommand::Mode::kEmergency;
  }
  return sim::DriverCommand::Mode::kEmergency;
}

/// Samples written per topic (for the DRIVER line: what a recording of the flight must hold).
struct PublishCounts {
  std::map<std::string, std::uint64_t> n;
  void count(std::string_view topic, const Status& s) {
    if (s.ok()) ++n[std::string(topic)];
  }
  std::string json() const {
    std::string out = "{";
    for (const auto& [t, c] : n) out += str(out.size() > 1 ? ", " : "", "\"", t, "\": ", c);
    return out + "}";
  }
};

/// Publishes what the simulator emits, reusing one message per topic.
class Publishers final : public sim::DriverSink {
 public:
  /// Creates every writer; the first failure.
  Status create(const tt::Participant& dp) {
    auto i = tt::Publisher<tn_msgs::Imu>::create(dp, tt::topics::kImu);
    auto o = tt::Publisher<tn_msgs::Odometry>::create(dp, tt::topics::kOdometry);
    auto g = tt::Publisher<tn_msgs::Odometry>::create(dp, tt::topics::kGroundTruth);
    auto l = tt::Publisher<tn_msgs::PointCloud>::create(dp, tt::topics::kLidarPoints);
    auto c = tt::Publisher<tn_msgs::SimClock>::create(dp, tt::topics::kClock);
    auto k = tt::Publisher<tn_msgs::SimContact>::create(dp, tt::topics::kSimContact);
    for (const Status* s : {&i.status(), &o.status(), &g.status(), &l.status(), &c.status(), &k.status()})
      if (!s->ok()) return *s;
    imu.emplace(std::move(*i));
    odom.emplace(std::move(*o));
    truth.emplace(std::move(*g));
    lidar.emplace(std::move(*l));
    clock.emplace(std::move(*c));
    contact.emplace(std::move(*k));
    return Status();
  }

  std::optional<tt::Publisher<tn_msgs::Imu>> imu;
  std::optional<tt::Publisher<tn_msgs::Odometry>> odom, truth;
  std::optional<tt::Publisher<tn_msgs::PointCloud>> lidar;
  std::optional<tt::Publisher<tn_msgs::SimClock>> clock;
  std::optional<tt::Publisher<tn_msgs::SimContact>> contact;
  std::uint64_t contacts = 0;
  std::uint64_t publish_errors = 0;
  PublishCounts counts;

  void on_imu(const sim::ImuSample& s) override {
    tt::fill_imu(s.stamp, s.angular_velocity, s.linear_acceleration, nullptr, imu_msg_);
    check(tt::topics::kImu, imu->publish(imu_msg_));
  }
  void on_odometry(const sim::OdometrySample& s) override {
    const tt::OdometryFields f{s.stamp,         s.position,      s.orientation, s.linear_velocity, s.angular_velocity,
                               s.pose_variance, s.twist_variance};
    tt::fill_odometry(f, "world", "body", odom_msg_);
    check(tt::topics::kOdometry, odom->publish(odom_msg_));
  }
  void on_lidar(const sim::LidarScan& scan) override {
    static_assert(sizeof(sim::LidarPoint) == 4 * sizeof(float), "LidarPoint must be 4 packed floats");
    tt::fill_point_cloud(scan.stamp, "lidar", reinterpret_cast<const float*>(scan.points.data()),
                         static_cast<std::uint32_t>(scan.points.size()), 4, cloud_msg_);
    check(tt::topics::kLidarPoints, lidar->publish(cloud_msg_));
  }
  void on_ground_truth(TimeNs t, const sim::QuadState& s) override { publish_truth(t, s, false); }
  void on_contact(const sim::ContactEvent& e) override {
    ++contacts;
    log::warn("CONTACT #", contacts, " at t = ", ns_to_s(e.begin_ns), " s: body at (", e.position.x(), ", ",
              e.position.y(), ", ", e.position.z(), ") m, mesh point (", e.point.x(), ", ", e.point.y(), ", ",
              e.point.z(), ") m, speed ", e.velocity.norm(), " m/s, triangle ", e.triangle);
    contact_msg_.header().stamp_ns(e.begin_ns);
    contact_msg_.header().frame_id("world");
    contact_msg_.index(contacts);
    contact_msg_.position(tt::to_msg(e.position));
    contact_msg_.mesh_point(tt::to_msg(e.point));
    contact_msg_.velocity(tt::to_msg(e.velocity));
    contact_msg_.triangle(e.triangle);
    check(tt::topics::kSimContact, contact->publish(contact_msg_));
  }
  void on_clock(TimeNs t) override { publish_clock(t, rate_factor); }

  void publish_clock(TimeNs t, double rate) {
    tt::fill_clock(t, rate, clock_msg_);
    check(tt::topics::kClock, clock->publish(clock_msg_));
  }
  /// Ground truth (and, while paused, the same state on tn/odometry).
  void publish_truth(TimeNs t, const sim::QuadState& s, bool also_odometry) {
    tt::fill_odometry({t, s.p, s.q, s.v, s.w, {}, {}}, "world", "body", truth_msg_);
    check(tt::topics::kGroundTruth, truth->publish(truth_msg_));
    if (also_odometry) check(tt::topics::kOdometry, odom->publish(truth_msg_));
  }

  double rate_factor = 1.0;

 private:
  void check(std::string_view topic, const Status& s) {
    counts.count(topic, s);
    if (s.ok()) return;
    if (publish_errors++ % 1000 == 0) log::warn(s.message());
  }
  tn_msgs::Imu imu_msg_;
  tn_msgs::Odometry odom_msg_, truth_msg_;
  tn_msgs::PointCloud cloud_msg_;
  tn_msgs::SimClock clock_msg_;
  tn_msgs::SimContact contact_msg_;
};

}  // namespace tn::driver
