// fault_inject: publishes bad input onto a running stack's topics, for the fault tests.
//   fault_inject [--inject LIST] [--each-s S (1.5)] [--profile FILE] [--domain D]
// LIST (comma-separated, in order, each for S wall seconds; default all, in the order below):
//   nan-odom           tn/odometry at 100 Hz: the newest real sample with position.x = NaN
//   jump-odom          tn/odometry at 100 Hz: the newest real sample moved 20 m along x, stamp + 1 us
//   stale-odom         tn/odometry at 100 Hz: a real sample from 1 s ago, re-stamped 0.5 s back, moved 0.3 m
//   flood-odom         every real tn/odometry sample re-published 9 more times (10x the rate)
//   flood-imu          every real tn/imu sample re-published 9 more times (10x the rate)
//   truncated-cloud    tn/lidar/points at 10 Hz: point_count 20000, stride 4, but only 100 floats
//   truncated-map      tn/map once: 64x64x16 cells declared, 10 words of bits
//   oversized-mission  tn/mission once: kMaxMissionWaypoints + 1 waypoints
//   oversized-cloud    tn/lidar/points at 2 Hz: kMaxCloudPoints + 1 points (6.3 MB)
// Prints one line per kind: `INJECTED {"kind": "...", "samples": N}`. Exit 0; 1 when no real
// odometry was seen within 10 s (the stack is not running); 2 on bad input.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../common/flag_pairs.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn/transport/validate.hpp"

namespace tt = tn::transport;

namespace {

int bad(const std::string& msg) {
  std::fprintf(stderr, "fault_inject: %s\n", msg.c_str());
  return 2;
}

const std::vector<std::string> kKinds = {"nan-odom",      "jump-odom",         "stale-odom",
                                         "flood-odom",    "flood-imu",         "truncated-cloud",
                                         "truncated-map", "oversized-mission", "oversized-cloud"};

}  // namespace

int main(int argc, char** argv) {
  std::string list;
  double each_s = 1.5;
  tt::ParticipantOptions po;
  po.name = "fault-inject";
  const std::string flags = tn::test::parse_flag_pairs(argc, argv, po, [&](const std::string& a, const std::string& v) {
    if (a == "--inject")
      list = v;
    else if (a == "--each-s")
      each_s = std::atof(v.c_str());
    else
      return false;
    return true;
  });
  if (!flags.empty()) return bad(flags);
  if (!(each_s > 0 && each_s <= 60)) return bad("--each-s must be in (0, 60]");
  std::vector<std::string> kinds;
  if (list.empty()) {
    kinds = kKinds;
  } else {
    std::stringstream ss(list);
    std::string k;
    while (std::getline(ss, k, ',')) {
      bool known = false;
      for (const auto& kk : kKinds) known |= kk == k;
      if (!known) return bad("unknown --inject kind '" + k + "'");
      kinds.push_back(k);
    }
  }

  auto stop = tt::ShutdownFlag::install();
  if (!stop) return bad(stop.status().message());
  auto dp = tt::Participant::create(po);
  if (!dp) return bad(dp.status().message());
  auto pub_odom = tt::Publisher<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry);
  auto pub_imu = tt::Publisher<tn_msgs::Imu>::create(*dp, tt::topics::kImu);
  auto pub_cloud = tt::Publisher<tn_msgs::PointCloud>::create(*dp, tt::topics::kLidarPoints);
  auto pub_map = tt::Publisher<tn_msgs::OccupancyMap>::create(*dp, tt::topics::kMap);
  auto pub_mission = tt::Publisher<tn_msgs::Mission>::create(*dp, tt::topics::kMission);
  for (const tn::Status* s :
       {&pub_odom.status(), &pub_imu.status(), &pub_cloud.status(), &pub_map.status(), &pub_mission.status()})
    if (!s->ok()) return bad(s->message());

  // The callbacks only store (publishing from inside a callback would deliver to our own reader
  // synchronously, on the thread that holds it: a deadlock); the main loop does the writing.
  std::mutex mu;
  std::deque<tn_msgs::Odometry> history;  // the last ~1 s of real odometry (newest last)
  std::uint64_t odom_seq = 0, imu_seq = 0;
  tn_msgs::Imu last_imu;
  tt::SubscriberOptions<tn_msgs::Odometry> oo;
  oo.on_sample = [&](const tn_msgs::Odometry& m, const tt::ReceiveInfo&) {
    if (m.child_frame_id() == "fault") return;  // our own
    std::lock_guard<std::mutex> lock(mu);
    if (!history.empty() && m.header().stamp_ns() <= history.back().header().stamp_ns()) return;  // echoes
    history.push_back(m);
    while (history.size() > 100) history.pop_front();
    ++odom_seq;
  };
  tt::SubscriberOptions<tn_msgs::Imu> oi;
  oi.on_sample = [&](const tn_msgs::Imu& m, const tt::ReceiveInfo&) {
    std::lock_guard<std::mutex> lock(mu);
    if (imu_seq > 0 && m.header().stamp_ns() <= last_imu.header().stamp_ns()) return;  // echoes
    last_imu = m;
    ++imu_seq;
  };
  auto sub_odom = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry, oo);
  auto sub_imu = tt::Subscriber<tn_msgs::Imu>::create(*dp, tt::topics::kImu, oi);
  if (!sub_odom) return bad(sub_odom.status().message());
  if (!sub_imu) return bad(sub_imu.status().message());

  auto newest = [&](int back = 0) -> std::optional<tn_msgs::Odometry> {
    std::lock_guard<std::mutex> lock(mu);
    if (static_cast<int>(history.size()) <= back) return std::nullopt;
    return history[history.size() - 1 - back];
  };
  for (int i = 0; i < 1000 && !newest(); ++i) {
    if ((*stop)->wait_for(0.01)) return 0;
  }
  if (!newest()) {
    std::fprintf(stderr, "fault_inject: no odometry on %s within 10 s\n", std::string(tt::topics::kOdometry).c_str());
    return 1;
  }

  for (const std::string& kind : kinds) {
    if ((*stop)->requested()) break;
    std::uint64_t n = 0;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(each_s);
    auto running = [&] { return std::chrono::steady_clock::now() < end && !(*stop)->requested(); };
    if (kind == "nan-odom" || kind == "jump-odom" || kind == "stale-odom") {
      while (running()) {
        auto m = newest(kind == "stale-odom" ? 99 : 0);
        if (m) {
          m->child_frame_id("fault");
          if (kind == "nan-odom") {
            m->position().x(std::nan(""));
          } else if (kind == "jump-odom") {
            m->position().x(m->position().x() + 20.0);
            m->header().stamp_ns(m->header().stamp_ns() + 1000);
          } else {
            m->position().y(m->position().y() + 0.3);
            m->header().stamp_ns(m->header().stamp_ns() - 500'000'000);
          }
          if (pub_odom->publish(*m).ok()) ++n;
        }
        (*stop)->wait_for(0.01);
      }
    } else if (kind == "truncated-cloud" || kind == "oversized-cloud") {
      tn_msgs::PointCloud c;
      c.header().frame_id("lidar");
      if (kind == "truncated-cloud") {
        c.point_stride(4);
        c.point_count(20000);
        c.data(std::vector<float>(100, 1.0f));
      } else {
        c.point_stride(3);
        c.point_count(tt::kMaxCloudPoints + 1);
        c.data(std::vector<float>(static_cast<std::size_t>(tt::kMaxCloudPoints + 1) * 3, 1.0f));
      }
      while (running()) {
        if (auto m = newest()) c.header().stamp_ns(m->header().stamp_ns());
        if (pub_cloud->publish(c).ok()) ++n;
        (*stop)->wait_for(kind == "truncated-cloud" ? 0.1 : 0.5);
      }
    } else if (kind == "truncated-map") {
      tn_msgs::OccupancyMap m;
      m.header().frame_id("world");
      if (auto o = newest()) m.header().stamp_ns(o->header().stamp_ns());
      for (tn_msgs::OccupancyLayer* l : {&m.high_res(), &m.low_res()}) {
        l->resolution(0.08);
        l->size_x(64);
        l->size_y(64);
        l->size_z(16);
        l->occupied(std::vector<std::uint64_t>(10, 0));
        l->known(std::vector<std::uint64_t>(10, 0));
      }
      if (pub_map->publish(m).ok()) ++n;
      while (running()) (*stop)->wait_for(0.05);
    } else if (kind == "oversized-mission") {
      tn_msgs::Mission m;
      m.header().frame_id("world");
      m.mission_id(777);
      std::vector<tn_msgs::Vector3> w(tt::kMaxMissionWaypoints + 1);
      for (auto& v : w) {
        v.x(0.0);
        v.y(0.0);
        v.z(1.0);
      }
      m.waypoints(w);
      if (pub_mission->publish(m).ok()) ++n;
      while (running()) (*stop)->wait_for(0.05);
    } else if (kind == "flood-odom" || kind == "flood-imu") {
      const bool odom = kind == "flood-odom";
      std::uint64_t seen = 0;
      while (running()) {
        std::optional<tn_msgs::Odometry> o;
        std::optional<tn_msgs::Imu> im;
        {
          std::lock_guard<std::mutex> lock(mu);
          const std::uint64_t seq = odom ? odom_seq : imu_seq;
          if (seq != seen) {
            seen = seq;
            if (odom)
              o = history.back();
            else
              im = last_imu;
          }
        }
        for (int i = 0; i < 9 && (o || im); ++i)
          if ((o ? pub_odom->publish(*o) : pub_imu->publish(*im)).ok()) ++n;
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
    }
    std::printf("INJECTED {\"kind\": \"%s\", \"samples\": %llu}\n", kind.c_str(), static_cast<unsigned long long>(n));
    std::fflush(stdout);
  }
  return 0;
}
