// Profile loading: missing and malformed files give a clear Status naming the file; the test
// profile file defines every expected profile with the configured QoS.
#include <gtest/gtest.h>

#include <cstdlib>

#include "../common/options_yaml.hpp"
#include "test_support.hpp"
#include "tn/transport/participant.hpp"

namespace tn::transport {
namespace {

/// A Fast DDS profiles document holding the XML elements `profiles`.
std::string profiles_document(const std::string& profiles) {
  return "<?xml version=\"1.0\"?>\n<dds xmlns=\"http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles\"><profiles>\n" +
         profiles + "</profiles></dds>\n";
}

/// A participant on the profile file `path` fails to start (no defaults instead), naming the file.
void expect_participant_fails_naming(const std::string& path) {
  ParticipantOptions opts;
  opts.profile_file = path;
  opts.domain_id = testing::test_domain();
  auto p = Participant::create(opts);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find(path), std::string::npos) << p.status().message();
}

TEST(Profiles, MissingFileIsNotFoundNamingTheFile) {
  const std::string path = "/nonexistent/dir/tn-profiles.xml";
  Status s = load_profile_file(path);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();

  expect_participant_fails_naming(path);
}

TEST(Profiles, SyntaxErrorIsInvalidArgumentNamingTheFile) {
  // Unclosed elements: not XML at all.
  const std::string path = testing::write_temp_file(
      "broken.xml",
      "<?xml version=\"1.0\"?>\n<dds><profiles>\n<participant profile_name=\"tn_broken\"><rtps><name>x</rtps>\n");
  Status s = load_profile_file(path);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("malformed"), std::string::npos) << s.message();

  // A participant on it fails the same way instead of starting with defaults.
  expect_participant_fails_naming(path);
}

TEST(Profiles, InvalidQosValueIsRejectedNamingTheFile) {
  // Well-formed XML with a reliability kind Fast DDS does not know.
  const std::string path = testing::write_temp_file(
      "bad_value.xml", profiles_document("<data_writer profile_name=\"tn_badvalue_writer\"><qos><reliability>"
                                         "<kind>VERY_RELIABLE</kind></reliability></qos></data_writer>\n"));
  Status s = load_profile_file(path);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
}

TEST(Profiles, FileWithoutOurProfilesNamesTheMissingProfile) {
  const std::string path = testing::write_temp_file(
      "foreign.xml", profiles_document("<participant profile_name=\"tn_foreign_participant\"><rtps><name>foreign</name>"
                                       "</rtps></participant>\n"));
  Status s = load_profile_file(path);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("tn_participant"), std::string::npos) << s.message();
}

TEST(Profiles, TestProfileFileDefinesEveryProfileAsConfigured) {
  const std::string file = testing::repo_path(kShmProfileFile);
  Status s = load_profile_file(file);
  ASSERT_TRUE(s.ok()) << s.to_string();
  EXPECT_TRUE(load_profile_file(file).ok()) << "loading twice is idempotent";
  testing::expect_profiles_as_configured();

  // The trajectory topic: reliable, transient local, keep last 1 on both ends.
  const auto info = find_topic(topics::kTrajectory);
  ASSERT_TRUE(info.has_value());
  EXPECT_EQ(info->qos, QosClass::kState);
  for (auto q : {writer_profile_qos(info->qos), reader_profile_qos(info->qos)}) {
    ASSERT_TRUE(q.ok());
    EXPECT_TRUE(q->reliable);
    EXPECT_TRUE(q->transient_local);
    EXPECT_FALSE(q->keep_all);
    EXPECT_EQ(q->history_depth, 1);
  }
}

TEST(Profiles, EveryTopicHasAClassAndAUniqueName) {
  for (std::size_t i = 0; i < kTopics.size(); ++i) {
    EXPECT_EQ(kTopics[i].name.rfind("tn/", 0), 0u) << kTopics[i].name;
    EXPECT_EQ(kTopics[i].type_name.rfind("tn_msgs::", 0), 0u) << kTopics[i].type_name;
    for (std::size_t j = i + 1; j < kTopics.size(); ++j) EXPECT_NE(kTopics[i].name, kTopics[j].name);
    auto found = find_topic(kTopics[i].name);
    ASSERT_TRUE(found.has_value());
    EXPECT_EQ(found->type_name, kTopics[i].type_name);
  }
  EXPECT_FALSE(find_topic("tn/nope").has_value());
  EXPECT_EQ(find_topic(topics::kMap)->qos, QosClass::kState);
  EXPECT_EQ(find_topic(topics::kMission)->qos, QosClass::kState);
  EXPECT_EQ(find_topic(topics::kImu)->qos, QosClass::kSensor);
  EXPECT_EQ(find_topic(topics::kLidarPoints)->qos, QosClass::kSensor);
}

TEST(Profiles, DomainIdFromOptionsOrEnvironment) {
  EXPECT_EQ(*resolve_domain_id(5), 5);
  EXPECT_FALSE(resolve_domain_id(233).ok());
  EXPECT_FALSE(resolve_domain_id(-2).ok());
  ::setenv(kDomainEnv, "42", 1);
  EXPECT_EQ(*resolve_domain_id(-1), 42);
  EXPECT_EQ(*resolve_domain_id(3), 3) << "an explicit id wins over the environment";
  ::setenv(kDomainEnv, "4x2", 1);
  auto bad = resolve_domain_id(-1);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find(kDomainEnv), std::string::npos) << bad.status().message();
  ::unsetenv(kDomainEnv);
  EXPECT_EQ(*resolve_domain_id(-1), kDefaultDomainId) << "not 0: the default of every Fast DDS / ROS 2 process";
}

TEST(Profiles, OptionsLoadFromYaml) {
  const auto o = tn::test::load_yaml<ParticipantOptions>("domain_id: 17\nprofile_file: /tmp/x.xml\nname: tn-test\n");
  EXPECT_EQ(o.domain_id, 17);
  EXPECT_EQ(o.profile_file, "/tmp/x.xml");
  EXPECT_EQ(o.name, "tn-test");
  const Status s = tn::test::load_yaml_status<ParticipantOptions>("domain_id: 300\n");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("domain_id"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace tn::transport
