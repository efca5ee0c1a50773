// Recording a SITL flight and replaying it, with real processes over shared-memory DDS on
// test-unique domains:
//   1. `tn fly --record flight.mcap` flies a 1-wall maze (at most 12 sim s) while this test logs
//      tn/ground_truth from its own subscriber. The MCAP project's TypeScript reader (@mcap/core)
//      and Foxglove's OMG IDL deserializer read the file (js/check_mcap.cjs, Debian's nodejs):
//      summary and data CRCs, every chunk CRC, every message of every channel decoded from the
//      embedded schema, counts per channel = what the daemons say they published minus only the
//      samples before the recorder matched (DDS sequence numbers: no gap after), heartbeats
//      without a gap, decoded ground truth bit-equal to what this test received;
//      `tn record info --verify` agrees.
//   2. tn-driver's replay backend plays flight.mcap into a fresh tn-mapper while `tn record`
//      records the replay: every odometry sample and LiDAR scan reaches this test's subscriber
//      with the recorded bytes, and every map the mapper builds from the same scans in the same
//      window as in the flight is identical (HRM and LRM bits, surface points); with one map per
//      scan on both sides (an unloaded machine) that is every map of the flight (count, map_seq,
//      stamps). The mapper places its window at the pose of the scan's stamp, so every map built
//      from the same scans sits in the same window.
//   3. `tn replay` republishes chosen topics with the recorded bytes; bad input (unknown topic,
//      truncated file) is one line naming the file and exit 2.
//   4. A `tn record` SIGKILLed mid-recording loses at most its last chunk (--chunk-max-s 0.3):
//      `tn record repair` turns the rest into a finished file (over UDP loopback).
// The flight: `tn world maze` with $TN_RECORD_WALLS walls (1), seed $TN_RECORD_SEED (1), the start
// $TN_RECORD_START_BEFORE m before the first wall (the generator's 1.5), the LiDAR's range_max
// $TN_RECORD_LIDAR_RANGE m (40), to the maze's goal in at most $TN_RECORD_TIMEOUT sim s (12).
// scripts/demo.sh's maze (33 s of flight; ~4 min), and test_flight's (64 s; ~7 min) for the README:
//   TN_RECORD_WALLS=3 TN_RECORD_SEED=3 TN_RECORD_TIMEOUT=100 build/bin/test_record_flight
//   TN_RECORD_WALLS=3 TN_RECORD_SEED=3 TN_RECORD_START_BEFORE=8 TN_RECORD_LIDAR_RANGE=6.0
//     TN_RECORD_TIMEOUT=160 build/bin/test_record_flight      (one command line)
// $TN_RECORD_REPLAY_RATE: the driver replay's rate_factor (0.5, the flight's); $TN_RECORD_REUSE=DIR
// checks and replays the flight an earlier run recorded in DIR instead of flying again.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "summary_json.hpp"
#include "test_support.hpp"
#include "tn/core/clock.hpp"
#include "tn/record/reader.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"
#include "tn/transport/raw.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/topics.hpp"

namespace tn::itest {
namespace {

namespace fs = std::filesystem;
namespace tt = tn::transport;

std::string slurp(const fs::path& p) { return ChildProcess::slurp(p.string()); }

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : fallback;
}

std::string shortest(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

/// "key": n pairs of a flat JSON object text.
std::map<std::string, long long> json_counts(const std::string& obj) {
  std::map<std::string, long long> out;
  const std::regex re("\"([^\"]+)\": ([0-9]+)");
  for (auto it = std::sregex_iterator(obj.begin(), obj.end(), re); it != std::sregex_iterator(); ++it)
    out[(*it)[1]] = std::stoll((*it)[2]);
  return out;
}

/// Every message of `topic` in an MCAP file, in file order.
std::vector<std::vector<std::uint8_t>> messages_of(const fs::path& file, const std::string& topic) {
  std::vector<std::vector<std::uint8_t>> out;
  auto r = record::Reader::open(file.string());
  EXPECT_TRUE(r.ok()) << r.status().to_string();
  if (!r.ok()) return out;
  record::MessageView m;
  for (;;) {
    auto more = (*r)->next(m);
    EXPECT_TRUE(more.ok()) << more.status().to_string();
    if (!more.ok() || !*more) break;
    if ((*r)->channel(m.channel_id)->topic == topic) out.emplace_back(m.data, m.data + m.size);
  }
  return out;
}

/// "N maps, M scans" from a tn-mapper log.
std::string mapper_summary(const std::string& log) {
  std::smatch m;
  return std::regex_search(log, m, std::regex("stopping after [0-9]+ maps, [0-9]+ scans")) ? m.str(0) : "(no summary)";
}

int popcount(const std::vector<std::uint64_t>& words) {
  int n = 0;
  for (auto w : words) n += __builtin_popcountll(w);
  return n;
}

/// Order-independent digest of a set of 64-bit keys (sum and xor of a 64-bit mix).
struct SetDigest {
  std::uint64_t n = 0, sum = 0, x = 0;
  void add(std::uint64_t k) {
    k += 0x9e3779b97f4a7c15ull;
    k = (k ^ (k >> 30)) * 0xbf58476d1ce4e5b9ull;
    k = (k ^ (k >> 27)) * 0x94d049bb133111ebull;
    k ^= k >> 31;
    ++n;
    sum += k;
    x ^= k;
  }
  bool operator==(const SetDigest& o) const { return n == o.n && sum == o.sum && x == o.x; }
};

/// What a map holds, for comparing the flight's maps with the replay's. The HRM cells are compared
/// in world coordinates (cell index + the window's origin cell), and the LRM (pooled from the HRM
/// over the window) where the window origin is the same. tn-mapper slides its window to the pose at
/// the scan's stamp (until session 6 to the newest odometry sample, i.e. to arrival timing: a
/// 10-wall flight's replay then differed in 44 known cells of one map), so with the same scans it
/// is the same window.
struct MapKey {
  std::uint64_t seq = 0;
  std::int64_t stamp = 0;
  std::array<long long, 3> origin_cell{};    // HRM window origin / h
  SetDigest hr_occupied, hr_known, surface;  // world cells (surface: cell + its 3 octets)
  int lr_occupied = 0, lr_known = 0;
  std::uint32_t lr_crc = 0;  // LRM bits as sent
  bool same_content(const MapKey& o) const {
    return seq == o.seq && stamp == o.stamp && hr_occupied == o.hr_occupied && hr_known == o.hr_known &&
           surface == o.surface;
  }
  bool same_window(const MapKey& o) const { return origin_cell == o.origin_cell; }
  bool same_lrm(const MapKey& o) const {
    return lr_occupied == o.lr_occupied && lr_known == o.lr_known && lr_crc == o.lr_crc;
  }
};
std::ostream& operator<<(std::ostream& os, const MapKey& k) {
  return os << "{seq " << k.seq << ", stamp " << k.stamp << " ns, window origin cell (" << k.origin_cell[0] << ", "
            << k.origin_cell[1] << ", " << k.origin_cell[2] << "), HRM occupied " << k.hr_occupied.n << " known "
            << k.hr_known.n << ", LRM occupied " << k.lr_occupied << " known " << k.lr_known << "}";
}

std::vector<MapKey> maps_of(const fs::path& file) {
  std::vector<MapKey> out;
  for (const auto& b : messages_of(file, "tn/map")) {
    tn_msgs::OccupancyMap m;
    const Status s = tt::from_cdr(b.data(), b.size(), m);
    EXPECT_TRUE(s.ok()) << s.to_string();
    MapKey k;
    k.seq = m.map_seq();
    k.stamp = m.header().stamp_ns();
    const auto& hr = m.high_res();
    const double h = hr.resolution();
    k.origin_cell = {std::llround(hr.origin().x() / h), std::llround(hr.origin().y() / h),
                     std::llround(hr.origin().z() / h)};
    const std::size_t n = static_cast<std::size_t>(hr.size_x()) * hr.size_y() * hr.size_z();
    std::size_t surf = 0;
    for (std::size_t l = 0; l < n; ++l) {
      const bool occ = (hr.occupied()[l >> 6] >> (l & 63)) & 1, known = (hr.known()[l >> 6] >> (l & 63)) & 1;
      if (!occ && !known) continue;
      const long long i = static_cast<long long>(l % hr.size_x()),
                      j = static_cast<long long>((l / hr.size_x()) % hr.size_y()),
                      kk = static_cast<long long>(l / (static_cast<std::size_t>(hr.size_x()) * hr.size_y()));
      const std::uint64_t key = (static_cast<std::uint64_t>(k.origin_cell[0] + i + (1 << 20)) << 42) |
                                (static_cast<std::uint64_t>(k.origin_cell[1] + j + (1 << 20)) << 21) |
                                static_cast<std::uint64_t>(k.origin_cell[2] + kk + (1 << 20));
      if (known) k.hr_known.add(key);
      if (occ) {
        k.hr_occupied.add(key);
        if (!m.high_res_surface().empty()) {
          const auto* o = &m.high_res_surface()[3 * surf++];
          k.surface.add(key * 0x100000001b3ull ^ (static_cast<std::uint64_t>(o[0]) << 16 | o[1] << 8 | o[2]));
        }
      }
    }
    k.lr_occupied = popcount(m.low_res().occupied());
    k.lr_known = popcount(m.low_res().known());
    auto crc = [&](const auto& v, std::uint32_t c) { return record::crc32(v.data(), v.size() * sizeof(v[0]), c); };
    k.lr_crc = crc(m.low_res().known(), crc(m.low_res().occupied(), 0));
    out.push_back(k);
  }
  return out;
}

class RecordFlight : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    profile_ = (fs::path(TN_SOURCE_DIR) / "config/dds/threadneedle-shm.xml").string();
    ::setenv("TN_DDS_PROFILE", profile_.c_str(), 1);
    flight_domain_ = tt::testing::test_domain(0);  // a domain no process uses now (its SHM port files)
    ::setenv("TN_DDS_DOMAIN", std::to_string(flight_domain_).c_str(), 1);
    timeout_s_ = env_int("TN_RECORD_TIMEOUT", 12);
    // $TN_RECORD_REUSE=DIR: check the flight an earlier run of this test recorded in DIR (not flown again).
    if (const char* reuse = std::getenv("TN_RECORD_REUSE"); reuse && *reuse) {
      dir_ = reuse;
      std::smatch m;
      const std::string out = slurp(dir_ / "fly.out");
      ASSERT_TRUE(std::regex_search(out, m, std::regex("FLY (\\{.*\\})"))) << dir_ << ": no FLY line in fly.out";
      fly_js_ = m[1];
      const std::string truth = slurp(dir_ / "truth.csv");
      truth_samples_ = static_cast<std::size_t>(std::count(truth.begin(), truth.end(), '\n')) - 1;
      return;
    }
    dir_ = fs::path(::testing::TempDir()) / ("tn-record-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    {
      // The maze: $TN_RECORD_WALLS walls, seed $TN_RECORD_SEED, start $TN_RECORD_START_BEFORE m
      // before the first wall (the generator's default 1.5 m if unset).
      std::ofstream cfg(dir_ / "maze.cfg.yaml");
      cfg << "walls: " << env_int("TN_RECORD_WALLS", 1) << "\n";
      if (const char* sb = std::getenv("TN_RECORD_START_BEFORE"); sb && *sb) cfg << "start_before: " << sb << "\n";
      cfg.close();
      ChildProcess gen({TN_TOOL, "world", "maze", "--seed", std::to_string(env_int("TN_RECORD_SEED", 1)), "--config",
                        (dir_ / "maze.cfg.yaml").string(), "--out", (dir_ / "m").string()},
                       (dir_ / "world.out").string(), (dir_ / "world.err").string());
      ASSERT_EQ(gen.wait(60), 0) << gen.err();
    }
    const std::string yaml = slurp(dir_ / "m.yaml");
    std::smatch g;
    ASSERT_TRUE(std::regex_search(yaml, g, std::regex("goal: \\[([^\\]]+)\\]"))) << yaml;
    std::ofstream(dir_ / "mission.yaml") << "name: rec\nid: 1\ngoal_radius: 0.3\nwaypoints:\n  - {p: [" << g[1].str()
                                         << "]}\n";

    // This test's own view of the ground truth, during the flight.
    std::mutex mu;
    std::vector<std::string> truth_rows;
    tt::ParticipantOptions po;
    po.domain_id = flight_domain_;
    po.profile_file = profile_;
    po.name = "record-test";
    auto dp = tt::Participant::create(po);
    ASSERT_TRUE(dp.ok()) << dp.status().to_string();
    tt::SubscriberOptions<tn_msgs::Odometry> og;
    og.on_sample = [&](const tn_msgs::Odometry& m, const tt::ReceiveInfo&) {
      std::string row = std::to_string(m.header().stamp_ns());
      const double v[13] = {m.position().x(),        m.position().y(),         m.position().z(),
                            m.orientation().w(),     m.orientation().x(),      m.orientation().y(),
                            m.orientation().z(),     m.linear_velocity().x(),  m.linear_velocity().y(),
                            m.linear_velocity().z(), m.angular_velocity().x(), m.angular_velocity().y(),
                            m.angular_velocity().z()};
      for (double x : v) {
        row += ',';
        row += shortest(x);
      }
      std::lock_guard<std::mutex> lock(mu);
      truth_rows.push_back(std::move(row));
    };
    std::optional<tt::Subscriber<tn_msgs::Odometry>> sub;
    {
      auto s = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kGroundTruth, og);
      ASSERT_TRUE(s.ok()) << s.status().to_string();
      sub.emplace(std::move(*s));
    }

    std::vector<std::string> fly_cmd = {TN_TOOL,       "fly",
                                        "--world",     (dir_ / "m.stl").string(),
                                        "--mission",   (dir_ / "mission.yaml").string(),
                                        "--out",       (dir_ / "fly").string(),
                                        "--timeout-s", std::to_string(timeout_s_),
                                        "--bin",       TN_BIN_DIR,
                                        "--domain",    std::to_string(flight_domain_),
                                        "--record",    flight().string(),
                                        "--quiet"};
    // $TN_RECORD_LIDAR_RANGE: the LiDAR's range_max [m] (test_flight's 6 m: gaps seen late, a longer flight).
    if (const char* r = std::getenv("TN_RECORD_LIDAR_RANGE"); r && *r) {
      std::string text = slurp(fs::path(TN_SOURCE_DIR) / "config/driver.yaml");
      const auto k = text.find("range_max: 40.0");
      ASSERT_NE(k, std::string::npos);
      text.replace(k, 15, std::string("range_max: ") + r);
      std::ofstream(dir_ / "driver.yaml") << text;
      fly_cmd.insert(fly_cmd.end(), {"--driver-config", (dir_ / "driver.yaml").string()});
    }
    const Stopwatch sw;
    ChildProcess fly(fly_cmd, (dir_ / "fly.out").string(), (dir_ / "fly.err").string());
    ASSERT_TRUE(fly.started());
    const auto code = fly.wait(2.0 * timeout_s_ + 120);
    if (!code) fly.signal(SIGTERM);
    ASSERT_TRUE(code || fly.wait(30)) << "tn fly did not finish";
    std::printf("tn fly --record: %.1f s wall\n", sw.elapsed_s());
    fly_js_ = fly.out();
    std::smatch m;
    ASSERT_TRUE(std::regex_search(fly_js_, m, std::regex("FLY (\\{.*\\})"))) << fly.out() << fly.err();
    fly_js_ = m[1];
    sub.reset();  // no callback after this
    std::ofstream csv(dir_ / "truth.csv");
    csv << "stamp_ns,px,py,pz,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz\n";
    std::lock_guard<std::mutex> lock(mu);
    for (const auto& r : truth_rows) csv << r << "\n";
    truth_samples_ = truth_rows.size();
  }

  static fs::path flight() { return dir_ / "flight.mcap"; }

  static inline fs::path dir_;
  static inline std::string profile_, fly_js_;
  static inline int flight_domain_ = 0;
  static inline std::size_t truth_samples_ = 0;
  static inline int timeout_s_ = 12;
};

TEST_F(RecordFlight, TheMcapProjectsReaderDecodesEveryMessageAndCountsMatchThePublishers) {
  ASSERT_TRUE(fs::exists(flight())) << slurp(dir_ / "fly/tn-record.log");
  const std::string rec_log = slurp(dir_ / "fly/tn-record.log");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(rec_log, m, std::regex("RECORD (\\{.*\\})"))) << rec_log;
  const std::string rec_js = m[1];
  EXPECT_EQ(json_number(rec_js, "ok"), 1) << rec_js;
  EXPECT_EQ(json_number(fly_js_, "tn-record"), 0) << fly_js_;
  EXPECT_EQ(json_raw(rec_js, "dropped", '{', '}'), "{}") << rec_js;

  // What the publishers say they wrote: the driver per topic, the mapper its maps, the planner its plans.
  std::map<std::string, long long> published;
  {
    const std::string d = slurp(dir_ / "fly/tn-driver.log");
    ASSERT_TRUE(std::regex_search(d, m, std::regex("DRIVER (\\{.*\\})"))) << d.substr(0, 3000);
    published = json_counts(json_raw(m[1], "published", '{', '}'));
    for (const char* t : {"tn/clock", "tn/imu", "tn/odometry", "tn/ground_truth", "tn/lidar/points"})
      EXPECT_GT(published[t], 0) << t << " in " << m[1];
    const std::string ml = slurp(dir_ / "fly/tn-mapper.log");
    ASSERT_TRUE(std::regex_search(ml, m, std::regex("stopping after ([0-9]+) maps"))) << ml.substr(0, 2000);
    published["tn/map"] = std::stoll(m[1]);
    const std::string pl = slurp(dir_ / "fly/tn-planner.log");
    ASSERT_TRUE(std::regex_search(pl, m, std::regex("stopping after ([0-9]+) plans"))) << pl.substr(0, 2000);
    published["tn/trajectory"] = std::stoll(m[1]);
  }
  EXPECT_GT(published["tn/map"], 10);
  EXPECT_GT(published["tn/trajectory"], 0);
  {
    std::ofstream e(dir_ / "expect.json");
    e << "{\"published\": {";
    bool first = true;
    for (const auto& [t, n] : published) {
      e << (first ? "" : ", ") << '"' << t << "\": " << n;
      first = false;
    }
    // One writer each: the DDS sequence numbers must not skip after the first recorded sample.
    e << "}, \"contiguous\": [\"tn/clock\", \"tn/imu\", \"tn/odometry\", \"tn/ground_truth\", \"tn/lidar/points\", "
         "\"tn/map\", \"tn/trajectory\", \"tn/control\", \"tn/planner/status\"], "
         "\"heartbeat_nodes\": [\"tn-driver\", \"tn-mapper\", \"tn-planner\", \"tn-tracker\"]}\n";
  }
  ASSERT_TRUE(fs::exists(std::string(TN_NODE))) << "nodejs not found at configure time (scripts/packages.txt: nodejs)";
  ASSERT_TRUE(fs::exists(fs::path(TN_MCAP_CHECK).parent_path() / "node_modules/@mcap/core"))
      << "the npm packages of tests/record/js are not installed: run scripts/setup.sh (npm ci)";
  ChildProcess node({TN_NODE, TN_MCAP_CHECK, flight().string(), "--expect", (dir_ / "expect.json").string(), "--truth",
                     (dir_ / "truth.csv").string()},
                    (dir_ / "check.out").string(), (dir_ / "check.err").string());
  const auto code = node.wait(600);
  ASSERT_EQ(code.value_or(-1), 0) << node.err() << node.out();
  const std::string node_out = node.out();
  ASSERT_TRUE(std::regex_search(node_out, m, std::regex("MCAPCHECK (\\{.*\\})"))) << node_out;
  const std::string js = m[1];
  std::printf("independent check: %s\n", js.c_str());
  std::printf("test subscriber: %zu ground-truth samples\n", truth_samples_);
  EXPECT_GT(json_number(js, "matched_bit_exact"), 100);
  // Every daemon's topics, the ground truth and the contact topic's writer are there.
  const std::string ch = json_raw(js, "channels", '{', '}');
  for (const char* t : {"tn/clock", "tn/imu", "tn/odometry", "tn/ground_truth", "tn/lidar/points", "tn/map",
                        "tn/trajectory", "tn/control", "tn/planner/status", "tn/heartbeat", "tn/sim/contact"})
    EXPECT_NE(ch.find(std::string("\"") + t + "\""), std::string::npos) << t << " missing in " << ch;

  // tn record info (summary + message indexes) and --verify (every chunk) agree with the check.
  ChildProcess info({TN_TOOL, "record", "info", flight().string(), "--verify"}, (dir_ / "info.out").string(),
                    (dir_ / "info.err").string());
  ASSERT_EQ(info.wait(300).value_or(-1), 0) << info.err();
  const std::string text = info.out();
  std::printf("%s", text.c_str());
  EXPECT_NE(text.find("verified:"), std::string::npos) << text;
  EXPECT_NE(text.find("zstd"), std::string::npos) << text;
  EXPECT_NE(text.find("tn_msgs::OccupancyMap [omgidl/cdr]"), std::string::npos) << text;
}

TEST_F(RecordFlight, ReplayedIntoAMapperTheFlightGivesTheSameMaps) {
  const auto flight_maps = maps_of(flight());
  ASSERT_GT(flight_maps.size(), 10u);
  const auto rec_odo = messages_of(flight(), "tn/odometry");
  const auto rec_pts = messages_of(flight(), "tn/lidar/points");
  ASSERT_GT(rec_pts.size(), 20u);

  const int replay_domain = tt::testing::test_domain(11);
  ::setenv("TN_DDS_DOMAIN", std::to_string(replay_domain).c_str(), 1);
  std::mutex mu;
  std::vector<std::vector<std::uint8_t>> got_odo, got_pts;
  tt::ParticipantOptions po;
  po.domain_id = replay_domain;
  po.profile_file = profile_;
  po.name = "replay-test";
  auto dp = tt::Participant::create(po);
  ASSERT_TRUE(dp.ok()) << dp.status().to_string();
  tt::SubscriberOptions<tn_msgs::Odometry> oo;
  oo.on_sample = [&](const tn_msgs::Odometry& msg, const tt::ReceiveInfo&) {
    std::vector<std::uint8_t> b;
    EXPECT_TRUE(tt::to_cdr(msg, b).ok());
    std::lock_guard<std::mutex> lock(mu);
    got_odo.push_back(std::move(b));
  };
  tt::SubscriberOptions<tn_msgs::PointCloud> op;
  op.on_sample = [&](const tn_msgs::PointCloud& msg, const tt::ReceiveInfo&) {
    std::vector<std::uint8_t> b;
    EXPECT_TRUE(tt::to_cdr(msg, b).ok());
    std::lock_guard<std::mutex> lock(mu);
    got_pts.push_back(std::move(b));
  };
  auto s_odo = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kOdometry, oo);
  auto s_pts = tt::Subscriber<tn_msgs::PointCloud>::create(*dp, tt::topics::kLidarPoints, op);
  ASSERT_TRUE(s_odo.ok() && s_pts.ok());
  const fs::path replayed = dir_ / "replay.mcap";
  ChildProcess rec({TN_TOOL, "record", replayed.string(), "--topics", "tn/map", "--quiet"},
                   (dir_ / "replay-record.out").string(), (dir_ / "replay-record.err").string());
  ChildProcess mapper(
      {std::string(TN_BIN_DIR) + "/tn-mapper", "--config", (fs::path(TN_SOURCE_DIR) / "config/mapper.yaml").string()},
      (dir_ / "mapper.out").string(), (dir_ / "mapper.err").string());
  {  // 3 s for discovery before the first sample (1 s by default), the rest as shipped
    std::string y = slurp(fs::path(TN_SOURCE_DIR) / "config/driver.yaml");
    y.replace(y.find("start_delay: 1.0"), 16, "start_delay: 3.0");
    std::ofstream(dir_ / "replay-driver.yaml") << y;
  }
  // The mapper and the recorder must be listening before the first replayed scan (a scan the mapper
  // misses shifts its map_seq numbering): wait for their "ready" log lines.
  for (int i = 0; i < 3000; ++i) {
    const bool mapper_up = (mapper.err() + mapper.out()).find("publishing tn/map") != std::string::npos;
    const bool rec_up = rec.err().find("recording to") != std::string::npos;
    if (mapper_up && rec_up) break;
    ASSERT_TRUE(mapper.running() && rec.running()) << mapper.err() << rec.err();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const Stopwatch sw;
  // $TN_RECORD_REPLAY_RATE: the replay's rate_factor (the flight's 0.5); slower on a loaded machine.
  const std::string replay_rate = std::getenv("TN_RECORD_REPLAY_RATE") ? std::getenv("TN_RECORD_REPLAY_RATE") : "0.5";
  ChildProcess replay({std::string(TN_BIN_DIR) + "/tn-driver", "--config", (dir_ / "replay-driver.yaml").string(),
                       "--replay", flight().string(), "--rate-factor", replay_rate},
                      (dir_ / "replay.out").string(), (dir_ / "replay.err").string());
  ASSERT_EQ(replay.wait(8.0 * timeout_s_ + 120).value_or(-1), 0) << replay.err();
  std::printf("driver replay: %.1f s wall: %s", sw.elapsed_s(), replay.out().c_str());
  std::this_thread::sleep_for(std::chrono::seconds(1));
  mapper.signal(SIGTERM);
  ASSERT_EQ(mapper.wait(20).value_or(-1), 0) << mapper.err();
  rec.signal(SIGTERM);
  ASSERT_EQ(rec.wait(30).value_or(-1), 0) << rec.err();

  {
    std::lock_guard<std::mutex> lock(mu);
    ASSERT_EQ(got_odo.size(), rec_odo.size());
    for (std::size_t i = 0; i < rec_odo.size(); ++i) ASSERT_EQ(got_odo[i], rec_odo[i]) << "odometry sample " << i;
    ASSERT_EQ(got_pts.size(), rec_pts.size());
    for (std::size_t i = 0; i < rec_pts.size(); ++i) ASSERT_EQ(got_pts[i], rec_pts[i]) << "scan " << i;
  }
  // A map's map_seq counts the scans integrated into it and its stamp is the newest one's. The
  // mapper publishes after each loop that integrated scans, so a loaded machine can fold two scans
  // into one map (map_seq jumps by 2), and a starved mapper can drop a scan (its odometry was
  // overwritten before it was read): maps with the same map_seq and stamp are built from the same
  // scans and must be identical. tn fly stops the mapper before the driver: scans recorded after
  // the flight's last map were never seen by the flight's mapper, the replay may map them too.
  const auto replay_maps = maps_of(replayed);
  std::size_t late_scans = 0;
  for (const auto& b : rec_pts) {
    tn_msgs::PointCloud c;
    ASSERT_TRUE(tt::from_cdr(b.data(), b.size(), c).ok());
    if (c.header().stamp_ns() > flight_maps.back().stamp) ++late_scans;
  }
  auto folded = [](const std::vector<MapKey>& maps) {  // maps that hold more than one new scan
    std::size_t n = 0;
    for (std::size_t i = 0; i < maps.size(); ++i) n += maps[i].seq > (i ? maps[i - 1].seq : 0) + 1;
    return n;
  };
  const std::string flight_log = mapper_summary(slurp(dir_ / "fly/tn-mapper.log"));
  const std::string replay_log = mapper_summary(mapper.err() + mapper.out());
  auto scans_of = [](const std::string& summary) {
    std::smatch m;
    return std::regex_search(summary, m, std::regex("([0-9]+) scans")) ? std::stol(m[1]) : -1L;
  };
  std::map<std::uint64_t, const MapKey*> by_seq;
  for (const auto& k : replay_maps) by_seq[k.seq] = &k;
  long long cells_hr = 0, cells_lr = 0;
  // Same scans: the same window (the pose at the scan's stamp) and identical maps; a map whose
  // window was placed elsewhere is counted and fails the test below.
  std::size_t comparable = 0, same_window = 0, other_same_hrm = 0;
  for (const auto& f : flight_maps) {
    cells_hr += static_cast<long long>(f.hr_occupied.n);
    cells_lr += f.lr_occupied;
    auto it = by_seq.find(f.seq);
    if (it == by_seq.end() || it->second->stamp != f.stamp) continue;
    const MapKey& r = *it->second;
    ++comparable;
    if (!r.same_window(f)) {
      other_same_hrm += r.same_content(f);
      continue;
    }
    ++same_window;
    ASSERT_TRUE(r.same_content(f) && r.same_lrm(f))
        << "map_seq " << f.seq << " (same scans, same window): replay " << r << ", flight " << f
        << "\nflight: " << flight_log << "; replay: " << replay_log;
  }
  std::ostringstream os;
  os << flight_maps.back();
  const std::size_t ff = folded(flight_maps), rf = folded(replay_maps);
  std::printf(
      "maps: flight %zu (%zu with scans folded in; %s), replay %zu (%zu; %s), %zu scans recorded after the flight's "
      "last map; occupied cells summed over the flight's maps: HRM %lld, LRM %lld; last map %s\n"
      "maps of the flight built from the same scans in the replay: %zu of %zu; %zu of them in the same window, all "
      "identical (HRM, LRM, surface points); %zu with the window placed elsewhere (%zu of those with the same HRM "
      "cells all the same)\n",
      flight_maps.size(), ff, flight_log.c_str(), replay_maps.size(), rf, replay_log.c_str(), late_scans, cells_hr,
      cells_lr, os.str().c_str(), comparable, flight_maps.size(), same_window, comparable - same_window,
      other_same_hrm);
  for (const auto& r : replay_maps) {
    if (r.seq > flight_maps.back().seq) {
      EXPECT_GT(r.stamp, flight_maps.back().stamp) << "an extra map inside the flight";
    }
  }
  const long flight_scans = scans_of(flight_log), replay_scans = scans_of(replay_log);
  EXPECT_GE(same_window, std::min<std::size_t>(10, flight_maps.size())) << "too few maps to compare";
  EXPECT_EQ(same_window, comparable) << "maps from the same scans in another window";
  if (ff == 0 && rf == 0 && flight_scans == static_cast<long>(flight_maps.size()) && replay_scans >= flight_scans) {
    // One map per scan on both sides and no scan dropped: the same number of maps, plus the late scans' maps.
    EXPECT_EQ(comparable, flight_maps.size());
    EXPECT_LE(replay_maps.size(), flight_maps.size() + late_scans);
  } else {
    std::printf("note: the machine was loaded (maps folded or scans dropped by a mapper): compared %zu maps\n",
                comparable);
  }
}

TEST_F(RecordFlight, TnReplayRepublishesTheRecordedBytesAndRejectsBadInput) {
  const int domain = tt::testing::test_domain(23);
  ::setenv("TN_DDS_DOMAIN", std::to_string(domain).c_str(), 1);
  const auto rec_odo = messages_of(flight(), "tn/ground_truth");
  std::mutex mu;
  std::vector<std::vector<std::uint8_t>> got;
  tt::ParticipantOptions po;
  po.domain_id = domain;
  po.profile_file = profile_;
  po.name = "tn-replay-test";
  auto dp = tt::Participant::create(po);
  ASSERT_TRUE(dp.ok());
  tt::SubscriberOptions<tn_msgs::Odometry> oo;
  oo.on_sample = [&](const tn_msgs::Odometry& msg, const tt::ReceiveInfo&) {
    std::vector<std::uint8_t> b;
    EXPECT_TRUE(tt::to_cdr(msg, b).ok());
    std::lock_guard<std::mutex> lock(mu);
    got.push_back(std::move(b));
  };
  auto sub = tt::Subscriber<tn_msgs::Odometry>::create(*dp, tt::topics::kGroundTruth, oo);
  ASSERT_TRUE(sub.ok());
  ChildProcess replay({TN_TOOL, "replay", flight().string(), "--topics", "tn/ground_truth", "--rate", "8",
                       "--start-delay", "3", "--quiet"},
                      (dir_ / "tnreplay.out").string(), (dir_ / "tnreplay.err").string());
  ASSERT_EQ(replay.wait(timeout_s_ + 120).value_or(-1), 0) << replay.err();
  EXPECT_NE(replay.out().find("REPLAY {"), std::string::npos);
  {
    std::lock_guard<std::mutex> lock(mu);
    ASSERT_EQ(got.size(), rec_odo.size());
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i], rec_odo[i]) << "ground truth " << i;
  }

  // Bad input: an unknown topic, a cut file, not an MCAP file.
  ChildProcess unknown({TN_TOOL, "replay", flight().string(), "--topics", "tn/nope"}, (dir_ / "u.out").string(),
                       (dir_ / "u.err").string());
  EXPECT_EQ(unknown.wait(30).value_or(-1), 2);
  EXPECT_NE(unknown.err().find(flight().string() + ": --topics tn/nope: the recording has no such channel"),
            std::string::npos)
      << unknown.err();
  const fs::path cut = dir_ / "cut.mcap";
  {
    const std::string all = slurp(flight());
    std::ofstream(cut, std::ios::binary).write(all.data(), static_cast<std::streamsize>(all.size() * 2 / 3));
  }
  for (const std::vector<std::string>& cmd : {std::vector<std::string>{TN_TOOL, "replay", cut.string()},
                                              {TN_TOOL, "record", "info", cut.string()},
                                              {std::string(TN_BIN_DIR) + "/tn-driver", "--replay", cut.string()},
                                              {TN_TOOL, "record", "info", (dir_ / "truth.csv").string()}}) {
    ChildProcess p(cmd, (dir_ / "bad.out").string(), (dir_ / "bad.err").string());
    EXPECT_EQ(p.wait(30).value_or(-1), 2) << cmd[1];
    const std::string err = p.err();
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
    EXPECT_NE(err.find(cmd.back()), std::string::npos) << err;
  }
}

TEST_F(RecordFlight, AKilledRecorderLosesAtMostItsLastChunk) {
  const int domain = tt::testing::test_domain(37);
  ::setenv("TN_DDS_DOMAIN", std::to_string(domain).c_str(), 1);
  // Over UDP loopback: a SIGKILLed participant leaves Fast DDS 2.9's shared-memory ports locked for
  // the next one that gets them (tests/faults/threadneedle-udp.xml says more). Also shows the
  // recorder taking 320 KB clouds in fragments.
  ::setenv("TN_DDS_PROFILE", (fs::path(TN_SOURCE_DIR) / "tests/faults/threadneedle-udp.xml").c_str(), 1);
  const std::string yaml = slurp(fs::path(TN_SOURCE_DIR) / "config/driver.yaml");
  std::string no_wait = yaml;
  no_wait.replace(no_wait.find("wait_for_first_command: true"), 28, "wait_for_first_command: false");
  std::ofstream(dir_ / "nowait.yaml") << no_wait;
  ChildProcess driver({std::string(TN_BIN_DIR) + "/tn-driver", "--config", (dir_ / "nowait.yaml").string(), "--world",
                       (dir_ / "m.stl").string(), "--start", "1,0,1.5"},
                      (dir_ / "kill-driver.out").string(), (dir_ / "kill-driver.err").string());
  const fs::path killed = dir_ / "killed.mcap";
  ChildProcess rec({TN_TOOL, "record", killed.string(), "--chunk-max-s", "0.3"}, (dir_ / "kill-rec.out").string(),
                   (dir_ / "kill-rec.err").string());
  // Discovery over UDP takes longer than over SHM: record 4 s from when the clouds are read.
  for (int i = 0; i < 2000 && rec.err().find("+ tn/lidar/points") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_NE(rec.err().find("+ tn/lidar/points"), std::string::npos) << rec.err();
  std::this_thread::sleep_for(std::chrono::seconds(4));
  rec.signal(SIGKILL);
  const std::uint64_t killed_at = static_cast<std::uint64_t>(SystemClock().now());
  rec.wait(10);
  driver.signal(SIGTERM);
  ASSERT_EQ(driver.wait(20).value_or(-1), 0) << driver.err();

  ChildProcess info({TN_TOOL, "record", "info", killed.string()}, (dir_ / "k.out").string(), (dir_ / "k.err").string());
  EXPECT_EQ(info.wait(30).value_or(-1), 2);
  EXPECT_NE(info.err().find("tn record repair"), std::string::npos) << info.err();
  const fs::path repaired = dir_ / "repaired.mcap";
  ChildProcess repair({TN_TOOL, "record", "repair", killed.string(), repaired.string()}, (dir_ / "r.out").string(),
                      (dir_ / "r.err").string());
  ASSERT_EQ(repair.wait(30).value_or(-1), 0) << repair.err();
  auto r = record::Reader::open(repaired.string());
  ASSERT_TRUE(r.ok());
  auto sum = (*r)->read_summary();
  ASSERT_TRUE(sum.ok()) << sum.status().to_string();
  ASSERT_TRUE(sum->statistics);
  const double lost_s = static_cast<double>(killed_at - sum->statistics->message_end_time) * 1e-9;
  std::printf("killed recorder: %llu messages kept, the last %.3f s before the SIGKILL lost\n",
              static_cast<unsigned long long>(sum->statistics->message_count), lost_s);
  const double span_s =
      static_cast<double>(sum->statistics->message_end_time - sum->statistics->message_start_time) * 1e-9;
  EXPECT_GT(span_s, 1.5) << "the recording kept less than 1.5 s of the 4 s";
  EXPECT_GT(sum->statistics->channel_message_counts.size(), 4u);
  EXPECT_LT(lost_s, 0.3 + 0.45) << "more than one chunk (--chunk-max-s 0.3) lost";
  ::setenv("TN_DDS_PROFILE", profile_.c_str(), 1);
}

}  // namespace
}  // namespace tn::itest
