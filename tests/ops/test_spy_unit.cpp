// tn::transport::spy pieces without processes: rate statistics and the topic summary of a graph.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "tn/transport/spy.hpp"

namespace tn::transport::spy {
namespace {

TEST(RateStats, PeriodicArrivalsWithKnownJitter) {
  // 50 Hz with alternating ±2 ms offsets: periods 20 ms ± 4 ms alternately → mean 20 ms, std 4 ms
  // (except at the ends).
  std::vector<TimeNs> t;
  std::vector<std::size_t> b;
  for (int i = 0; i <= 100; ++i) {
    t.push_back(s_to_ns(0.02 * i) + (i % 2 ? s_to_ns(0.002) : -s_to_ns(0.002)) + s_to_ns(1.0));
    b.push_back(100 + static_cast<std::size_t>(i % 3));
  }
  const RateStats s = rate_stats(t, b, 2.0);
  EXPECT_EQ(s.samples, 101);
  EXPECT_NEAR(s.mean_period_s, 0.02, 1e-9);
  EXPECT_NEAR(s.rate_hz, 50.0, 1e-6);
  EXPECT_NEAR(s.jitter_s, 0.004, 1e-6);
  EXPECT_NEAR(s.min_period_s, 0.016, 1e-9);
  EXPECT_NEAR(s.max_period_s, 0.024, 1e-9);
  double bytes = 0;
  for (auto x : b) bytes += static_cast<double>(x);
  EXPECT_NEAR(s.bandwidth_Bps, bytes / 2.0, 1e-9);
  EXPECT_NEAR(s.mean_bytes, bytes / 101.0, 1e-9);
}

TEST(RateStats, TooFewSamplesGiveNoRate) {
  EXPECT_EQ(rate_stats({}, {}, 1.0).rate_hz, 0.0);
  const RateStats one = rate_stats({5}, {64}, 1.0);
  EXPECT_EQ(one.samples, 1);
  EXPECT_EQ(one.rate_hz, 0.0);
  EXPECT_EQ(one.jitter_s, 0.0);
  EXPECT_EQ(one.bandwidth_Bps, 64.0);
}

EndpointInfo ep(const std::string& topic, const std::string& type, bool writer, bool reliable, bool transient) {
  EndpointInfo e;
  e.topic = topic;
  e.type = type;
  e.writer = writer;
  e.reliable = reliable;
  e.transient_local = transient;
  return e;
}

TEST(Graph, TopicsCountEndpointsAndSummariseQos) {
  Graph g;
  g.endpoints = {ep("tn/odometry", "tn_msgs::Odometry", true, false, false),
                 ep("tn/odometry", "tn_msgs::Odometry", false, false, false),
                 ep("tn/odometry", "tn_msgs::Odometry", false, true, false),
                 ep("tn/map", "tn_msgs::OccupancyMap", true, true, true),
                 ep("tn/x", "A", true, true, false),
                 ep("tn/x", "B", true, true, false)};
  const auto ts = g.topics();
  ASSERT_EQ(ts.size(), 3u);
  EXPECT_EQ(ts[0].name, "tn/map");  // name order
  EXPECT_EQ(ts[0].writer_qos, "reliable transient-local");
  EXPECT_EQ(ts[0].readers, 0);
  EXPECT_EQ(ts[1].name, "tn/odometry");
  EXPECT_EQ(ts[1].writers, 1);
  EXPECT_EQ(ts[1].readers, 2);
  EXPECT_EQ(ts[1].writer_qos, "best-effort volatile");
  EXPECT_EQ(ts[1].reader_qos, "mixed");
  EXPECT_EQ(ts[2].types.size(), 2u);
  const std::string text = g.to_text();
  EXPECT_NE(text.find("TYPE CONFLICT"), std::string::npos) << text;
  EXPECT_NE(text.find("topics: 3"), std::string::npos) << text;
}

}  // namespace
}  // namespace tn::transport::spy
