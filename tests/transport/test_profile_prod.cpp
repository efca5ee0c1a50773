// The production profile file (config/dds/threadneedle.xml) defines every expected profile with
// the configured QoS. Its own process: Fast DDS profile names are process-wide.
#include <gtest/gtest.h>

#include "test_support.hpp"
#include "tn/transport/participant.hpp"

namespace tn::transport {
namespace {

TEST(ProductionProfile, DefinesEveryProfileAsConfigured) {
  const std::string file = testing::repo_path(kDefaultProfileFile);
  ASSERT_TRUE(load_profile_file(file).ok()) << load_profile_file(file).to_string();
  testing::expect_profiles_as_configured();
  auto traj = writer_profile_qos(find_topic(topics::kTrajectory)->qos);
  ASSERT_TRUE(traj.ok());
  EXPECT_TRUE(traj->reliable);
  EXPECT_TRUE(traj->transient_local);
  EXPECT_EQ(traj->history_depth, 1);
}

TEST(ProductionProfile, ParticipantStarts) {
  ParticipantOptions opts;
  opts.profile_file = testing::repo_path(kDefaultProfileFile);
  opts.domain_id = testing::test_domain(7);
  auto p = Participant::create(opts);
  ASSERT_TRUE(p.ok()) << p.status().to_string();
  EXPECT_EQ(p->domain_id(), opts.domain_id);
}

}  // namespace
}  // namespace tn::transport
