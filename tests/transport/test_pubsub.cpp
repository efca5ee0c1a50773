// In-process publish/subscribe over shared memory (test profile, test domain): typed round trip,
// validator drops, take-latest, late joiner on a transient-local topic, MiB-sized samples, type
// mismatches, and the registered TypeObjects a spy needs.
#include <fastrtps/types/DynamicType.h>
#include <fastrtps/types/DynamicTypeBuilderFactory.h>
#include <fastrtps/types/DynamicTypeMember.h>
#include <fastrtps/types/TypeObjectFactory.h>
#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <vector>

#include "test_support.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/trajectory_msg.hpp"

namespace tn::transport {
namespace {

constexpr double kWaitS = 10.0;  // generous bound; the tests assert outcomes, not speed

Participant make_participant(int offset) {
  ParticipantOptions opts;
  opts.profile_file = testing::repo_path(kShmProfileFile);
  opts.domain_id = testing::test_domain(offset);
  opts.name = "tn-test";
  auto p = Participant::create(opts);
  EXPECT_TRUE(p.ok()) << p.status().to_string();
  return std::move(*p);
}

tn_msgs::Trajectory sample(std::uint64_t plan_id) {
  traj::Piece piece;
  piece.duration = 1.5;
  piece.kind = traj::PieceKind::kSE3;
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < traj::kNumCoeffs; ++k) piece.coeffs(a, k) = 0.1 * (a + 1) + 0.01 * k + 1e-3 * plan_id;
  TrajectoryMeta meta;
  meta.plan_id = plan_id;
  meta.stamp_ns = 1000 + static_cast<TimeNs>(plan_id);
  return *to_msg(traj::Trajectory({piece, piece}), meta);
}

TEST(PubSub, CallbackRoundTripAndValidatorDrops) {
  Participant participant = make_participant(1);
  std::mutex mu;
  std::vector<tn_msgs::Trajectory> got;
  SubscriberOptions<tn_msgs::Trajectory> opts;
  opts.validator = [](const tn_msgs::Trajectory& t) { return validate_trajectory(t); };
  opts.on_sample = [&](const tn_msgs::Trajectory& t, const ReceiveInfo& info) {
    EXPECT_GT(info.receive_ns, 0);
    std::lock_guard<std::mutex> lock(mu);
    got.push_back(t);
  };
  auto sub = Subscriber<tn_msgs::Trajectory>::create(participant, topics::kTrajectory, opts);
  ASSERT_TRUE(sub.ok()) << sub.status().to_string();
  auto pub = Publisher<tn_msgs::Trajectory>::create(participant, topics::kTrajectory);
  ASSERT_TRUE(pub.ok()) << pub.status().to_string();
  ASSERT_TRUE(pub->wait_for_subscribers(1, kWaitS));
  EXPECT_EQ(pub->topic(), "tn/trajectory");

  ASSERT_TRUE(pub->publish(sample(1)).ok());
  ASSERT_TRUE(sub->wait(kWaitS));
  ASSERT_TRUE(pub->wait_for_acknowledgments(kWaitS).ok());

  tn_msgs::Trajectory bad = sample(2);
  bad.pieces()[1].duration_s(-1.0);  // the validator must drop it
  ASSERT_TRUE(pub->publish(bad).ok());
  ASSERT_TRUE(pub->wait_for_acknowledgments(kWaitS).ok());
  ASSERT_TRUE(pub->publish(sample(3)).ok());
  ASSERT_TRUE(sub->wait(kWaitS));

  std::lock_guard<std::mutex> lock(mu);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_TRUE(got[0] == sample(1));  // generated operator== compares every field
  EXPECT_TRUE(got[1] == sample(3));
  const SubscriberStats stats = sub->stats();
  EXPECT_EQ(stats.received, 3u);
  EXPECT_EQ(stats.invalid, 1u);
  EXPECT_NE(sub->last_invalid().message().find("pieces[1].duration_s"), std::string::npos)
      << sub->last_invalid().message();
}

TEST(PubSub, LateJoinerGetsTheLatestStateSample) {
  Participant participant = make_participant(2);
  auto pub = Publisher<tn_msgs::Trajectory>::create(participant, topics::kTrajectory);
  ASSERT_TRUE(pub.ok());
  ASSERT_TRUE(pub->publish(sample(10)).ok());
  ASSERT_TRUE(pub->publish(sample(11)).ok());  // keep last 1: only this one is kept
  // Subscriber created after the samples were written (take-latest mode).
  auto sub = Subscriber<tn_msgs::Trajectory>::create(participant, topics::kTrajectory);
  ASSERT_TRUE(sub.ok());
  ASSERT_TRUE(sub->wait(kWaitS));
  auto latest = sub->take_latest();
  ASSERT_TRUE(latest.has_value());
  EXPECT_EQ(latest->plan_id(), 11u);
  EXPECT_FALSE(sub->take_latest().has_value()) << "taken once";
}

TEST(PubSub, MebibyteCloudArrivesIntact) {
  Participant participant = make_participant(3);
  auto sub = Subscriber<tn_msgs::PointCloud>::create(participant, topics::kLidarPoints);
  auto pub = Publisher<tn_msgs::PointCloud>::create(participant, topics::kLidarPoints);
  ASSERT_TRUE(sub.ok() && pub.ok());
  ASSERT_TRUE(pub->wait_for_subscribers(1, kWaitS));
  ASSERT_TRUE(sub->wait_for_publishers(1, kWaitS));
  tn_msgs::PointCloud cloud;
  cloud.header().frame_id("lidar");
  cloud.point_count(65536);
  cloud.point_stride(4);
  cloud.data().resize(65536 * 4);  // 1 MiB of float32
  for (std::size_t i = 0; i < cloud.data().size(); ++i) cloud.data()[i] = static_cast<float>(i) * 0.25f;
  // Best effort: retry a few times in case a sample is dropped while matching settles.
  std::optional<tn_msgs::PointCloud> got;
  for (int attempt = 0; attempt < 5 && !got; ++attempt) {
    ASSERT_TRUE(pub->publish(cloud).ok());
    if (sub->wait(2.0)) got = sub->take_latest();
  }
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->point_count(), 65536u);
  ASSERT_EQ(got->data().size(), cloud.data().size());
  EXPECT_TRUE(got->data() == cloud.data());
}

TEST(PubSub, WrongTypeOrUnknownTopicIsAnError) {
  Participant participant = make_participant(4);
  auto wrong = Publisher<tn_msgs::Imu>::create(participant, topics::kTrajectory);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("tn/trajectory"), std::string::npos) << wrong.status().message();
  EXPECT_NE(wrong.status().message().find("tn_msgs::Imu"), std::string::npos) << wrong.status().message();

  auto unknown = Subscriber<tn_msgs::Imu>::create(participant, "tn/not_ours");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("tn/not_ours"), std::string::npos);
  // With an explicit class any name works.
  auto custom = Publisher<tn_msgs::Imu>::create(participant, "tn/test/imu_custom", QosClass::kSensor);
  EXPECT_TRUE(custom.ok()) << custom.status().to_string();
  // Ground truth shares the Odometry type on its own topic.
  EXPECT_TRUE(Publisher<tn_msgs::Odometry>::create(participant, topics::kGroundTruth).ok());
  EXPECT_TRUE(Publisher<tn_msgs::Odometry>::create(participant, topics::kOdometry).ok());
}

TEST(PubSub, EveryTopicTypeHasARegisteredTypeObject) {
  Participant participant = make_participant(5);  // registers the TypeObjects
  using namespace eprosima::fastrtps::types;
  auto* factory = TypeObjectFactory::get_instance();
  for (const auto& t : kTopics) {
    SCOPED_TRACE(std::string(t.type_name));
    const std::string name(t.type_name);
    const TypeIdentifier* id = factory->get_type_identifier(name, true);
    ASSERT_NE(id, nullptr);
    const TypeObject* obj = factory->get_type_object(name, true);
    ASSERT_NE(obj, nullptr);
    // A spy builds a DynamicType from it and reads member names.
    DynamicType_ptr type = factory->build_dynamic_type(name, id, obj);
    ASSERT_TRUE(type != nullptr);
    std::map<std::string, DynamicTypeMember*> members;
    type->get_all_members_by_name(members);
    EXPECT_GT(members.size(), 0u);
    if (name == "tn_msgs::Trajectory") {
      EXPECT_TRUE(members.count("plan_id"));
      EXPECT_TRUE(members.count("pieces"));
      EXPECT_TRUE(members.count("start_time_ns"));
    }
  }
}

TEST(PubSub, EntitiesOutliveTheParticipantHandle) {
  std::optional<Publisher<tn_msgs::Heartbeat>> pub;
  {
    Participant participant = make_participant(6);
    auto p = Publisher<tn_msgs::Heartbeat>::create(participant, topics::kHeartbeat);
    ASSERT_TRUE(p.ok());
    pub.emplace(std::move(*p));
  }  // the handle is gone; the publisher keeps the DDS participant alive
  tn_msgs::Heartbeat hb;
  hb.node_name("tn-test");
  hb.seq(1);
  EXPECT_TRUE(pub->publish(hb).ok());
  pub.reset();  // deletes the writer, then the participant
}

TEST(PubSub, MoveAssignedSubscriberKeepsReceiving) {
  Participant participant = make_participant(7);
  auto a = Subscriber<tn_msgs::Heartbeat>::create(participant, topics::kHeartbeat);
  auto b = Subscriber<tn_msgs::Heartbeat>::create(participant, topics::kHeartbeat);
  auto pub = Publisher<tn_msgs::Heartbeat>::create(participant, topics::kHeartbeat);
  ASSERT_TRUE(a.ok() && b.ok() && pub.ok());
  *a = std::move(*b);  // a's old reader is deleted first, then it takes over b's
  ASSERT_TRUE(pub->wait_for_subscribers(1, kWaitS));
  tn_msgs::Heartbeat hb;
  hb.node_name("tn-test");
  hb.seq(7);
  hb.state(tn_msgs::NODE_STATE_RUNNING);
  ASSERT_TRUE(pub->publish(hb).ok());
  ASSERT_TRUE(a->wait(kWaitS));
  auto got = a->take_latest();
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->seq(), 7u);
  EXPECT_EQ(got->node_name(), "tn-test");
}

}  // namespace
}  // namespace tn::transport
