#include "replay.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <thread>

#include "tn/core/health.hpp"
#include "tn/core/log.hpp"
#include "tn/record/reader.hpp"
#include "tn/transport/raw.hpp"
#include "tn/transport/sensor_msgs.hpp"

namespace tn::driver {

namespace {

namespace tt = transport;
using SteadyTime = std::chrono::steady_clock::time_point;

/// The topics the replay backend plays (what the sim backend publishes, heartbeats aside).
constexpr std::string_view kReplayTopics[] = {tt::topics::kClock,       tt::topics::kImu,
                                              tt::topics::kOdometry,    tt::topics::kGroundTruth,
                                              tt::topics::kLidarPoints, tt::topics::kSimContact};

std::chrono::steady_clock::duration wall(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

template <class T>
Expected<TimeNs> header_stamp(const std::uint8_t* data, std::size_t size) {
  T m;
  TN_RETURN_IF_ERROR(tt::from_cdr(data, size, m));
  return static_cast<TimeNs>(m.header().stamp_ns());
}

/// The sim stamp of a recorded sample of one of kReplayTopics (its header's, or SimClock's own).
Expected<TimeNs> sim_stamp(std::string_view topic, const std::uint8_t* data, std::size_t size) {
  if (topic == tt::topics::kClock) {
    tn_msgs::SimClock m;
    TN_RETURN_IF_ERROR(tt::from_cdr(data, size, m));
    return static_cast<TimeNs>(m.stamp_ns());
  }
  if (topic == tt::topics::kImu) return header_stamp<tn_msgs::Imu>(data, size);
  if (topic == tt::topics::kOdometry || topic == tt::topics::kGroundTruth)
    return header_stamp<tn_msgs::Odometry>(data, size);
  if (topic == tt::topics::kLidarPoints) return header_stamp<tn_msgs::PointCloud>(data, size);
  return header_stamp<tn_msgs::SimContact>(data, size);
}

/// The recording, its channels to play and their sample counts.
struct Recording {
  std::string file;
  std::unique_ptr<record::Reader> reader;
  std::map<std::uint16_t, std::string_view> channel_topic;
  std::map<std::string_view, std::uint64_t> in_file;
  std::uint64_t total = 0;
};

Status add_channel(Recording& r, std::uint16_t id, const record::Channel& c, std::string_view t, std::uint64_t n) {
  if (c.message_encoding != "cdr")
    return InvalidArgument(r.file, ": channel ", c.topic, " has message encoding '", c.message_encoding, "', not cdr");
  const auto md = c.metadata.find("dds.type");
  const auto known = tt::find_topic(t);
  if (md != c.metadata.end() && known && md->second != known->type_name)
    return InvalidArgument(r.file, ": channel ", c.topic, " carries ", md->second, ", not ", known->type_name);
  r.channel_topic[id] = t;
  r.in_file[t] = n;
  return Status();
}

Expected<Recording> open_recording(const std::string& file) {
  Recording r;
  r.file = file;
  auto reader = record::Reader::open(file);
  if (!reader) return reader.status();
  r.reader = std::move(*reader);
  auto summary = r.reader->read_summary();
  if (!summary)
    return Error(summary.status().code(), summary.status().message(),
                 " (replay.file must be a finished recording; `tn record repair` finishes a cut one)");
  for (const auto& [id, c] : summary->channels)
    for (std::string_view t : kReplayTopics)
      if (c.topic == t)
        TN_RETURN_IF_ERROR(
            add_channel(r, id, c, t, summary->statistics ? summary->statistics->channel_message_counts[id] : 0));
  for (const auto& [t, n] : r.in_file) r.total += n;
  if (r.total == 0)
    return InvalidArgument(file, ": holds no samples of the driver's topics (tn/clock, tn/imu, ",
                           "tn/odometry, tn/ground_truth, tn/lidar/points, tn/sim/contact)");
  return r;
}

/// Plays the recording on the started `app`'s participant.
class Player {
 public:
  Player(node::App& app, const sim::DriverOptions& opt, Recording& rec)
      : app_(app), opt_(opt), rec_(rec), heartbeat_(opt.heartbeat_period_s) {}

  std::optional<int> create_writers() {
    auto clock = tt::Publisher<tn_msgs::SimClock>::create(app_.participant(), tt::topics::kClock);
    if (!clock) return app_.fail(1, clock.status());
    clock_.emplace(std::move(*clock));
    for (std::string_view t : kReplayTopics) {
      if (t == tt::topics::kClock || !rec_.in_file.count(t)) continue;
      const auto known = tt::find_topic(t);
      auto p = tt::RawPublisher::create(app_.participant(), std::string(t), std::string(known->type_name), known->qos);
      if (!p) return app_.fail(1, p.status());
      raw_.emplace(t, std::move(*p));
    }
    return std::nullopt;
  }

  void heartbeat(tn_msgs::NodeState state) {
    app_.heartbeat(now_stamp_, state, str("replay ", published_, "/", rec_.total));
  }

  /// Heartbeats (STARTING) until the first sample is due.
  void wait_start() {
    wall_start_ = std::chrono::steady_clock::now() + wall(opt_.replay_start_delay_s);
    while (!app_.stopping() && std::chrono::steady_clock::now() < wall_start_) {
      app_.tick();
      if (heartbeat_.due()) heartbeat(tn_msgs::NODE_STATE_STARTING);
      app_.wait_for(0.01);
    }
  }

  /// Publishes every sample at its time; `bad` the reason it stopped early.
  void play() {
    record::MessageView m;
    while (!app_.stopping()) {
      auto more = rec_.reader->next(m);
      if (!more) {
        bad_ = more.status();
        return;
      }
      if (!*more) return;
      const auto ct = rec_.channel_topic.find(m.channel_id);
      if (ct == rec_.channel_topic.end()) continue;
      if (!play_one(ct->second, m)) return;
      if (heartbeat_.due()) heartbeat(tn_msgs::NODE_STATE_RUNNING);
    }
  }

  int finish() {
    app_.stop(now_stamp_, str("replay ", published_, "/", rec_.total));
    for (auto& [t, p] : raw_) (void)p.wait_for_acknowledgments(0.5);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let best-effort readers drain
    if (!bad_.ok()) log::error(bad_.message());
    log::info("replay ", app_.stopping() ? "stopped" : (bad_.ok() ? "finished" : "failed"), ": ", published_, " of ",
              rec_.total, " samples published (", errors_, " publish errors)");
    std::string per_topic = "{";
    for (const auto& [t, n] : sent_) per_topic += str(per_topic.size() > 1 ? ", " : "", "\"", t, "\": ", n);
    per_topic += "}";
    std::printf(
        "REPLAY {\"samples\": %llu, \"published\": %llu, \"lidar\": %llu, \"odometry\": %llu, \"topics\": %s}\n",
        static_cast<unsigned long long>(rec_.total), static_cast<unsigned long long>(published_),
        static_cast<unsigned long long>(sent_[tt::topics::kLidarPoints]),
        static_cast<unsigned long long>(sent_[tt::topics::kOdometry]), per_topic.c_str());
    std::fflush(stdout);
    if (!bad_.ok()) return published_ == 0 ? 2 : 1;
    return errors_ == 0 ? 0 : 1;
  }

 private:
  /// Waits for the sample's time and publishes it; false (bad_ set) for an undecodable sample.
  bool play_one(std::string_view topic, const record::MessageView& m) {
    auto stamp = sim_stamp(topic, m.data, m.size);
    if (!stamp) {
      bad_ =
          InvalidArgument(rec_.file, ": ", topic, " message at log time ", m.log_time, ": ", stamp.status().message());
      return false;
    }
    if (!have_t0_) {
      have_t0_ = true;
      t0_ = *stamp;
    }
    now_stamp_ = std::max(now_stamp_, *stamp);  // pacing never goes back
    app_.tick();
    std::this_thread::sleep_until(wall_start_ +
                                  wall(ns_to_s(std::max<TimeNs>(0, now_stamp_ - t0_)) / opt_.rate_factor));
    Status s;
    if (topic == tt::topics::kClock) {
      s = tt::from_cdr(m.data, m.size, clock_msg_);
      if (s.ok()) {
        clock_msg_.rate_factor(clock_msg_.rate_factor() > 0 ? opt_.rate_factor : 0.0);
        s = clock_->publish(clock_msg_);
      }
    } else {
      s = raw_.at(topic).publish(m.data, m.size);
    }
    if (s.ok()) {
      ++published_;
      ++sent_[topic];
    } else if (errors_++ % 1000 == 0) {
      log::warn(s.message());
    }
    return true;
  }

  node::App& app_;
  const sim::DriverOptions& opt_;
  Recording& rec_;
  std::optional<tt::Publisher<tn_msgs::SimClock>> clock_;
  std::map<std::string_view, tt::RawPublisher> raw_;
  tn_msgs::SimClock clock_msg_;
  std::uint64_t published_ = 0, errors_ = 0;
  std::map<std::string_view, std::uint64_t> sent_;
  TimeNs now_stamp_ = 0, t0_ = 0;
  bool have_t0_ = false;
  WallGate heartbeat_;
  SteadyTime wall_start_;
  Status bad_;
};

}  // namespace

int run_replay(node::App& app, const sim::DriverOptions& opt) {
  auto rec = open_recording(node::resolve_path(opt.replay_file));
  if (!rec) return app.fail(2, rec.status());
  if (auto rc = app.start()) return *rc;
  Player player(app, opt, *rec);
  if (auto rc = player.create_writers()) return *rc;
  std::string listing;
  for (const auto& [t, n] : rec->in_file) listing += str(listing.empty() ? "" : ", ", t, " ", n);
  log::info("backend replay: '", rec->file, "': ", rec->total, " samples (", listing, "), rate_factor ",
            opt.rate_factor, ", first sample after ", opt.replay_start_delay_s, " s");
  app.ready();
  player.wait_start();
  player.play();
  return player.finish();
}

}  // namespace tn::driver
