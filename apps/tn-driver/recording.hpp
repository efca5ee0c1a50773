#pragma once
// tn-driver recordings: the sensor topics as published (tn/clock, tn/imu, tn/odometry,
// tn/ground_truth, tn/lidar/points), one record per sample, for `backend: replay`.
//
// Format (host byte order, little-endian on every target we build for; no CDR):
//   file   = "TNREC01\n" (8 bytes) record*
//   record = u8 topic (1 clock, 2 imu, 3 odometry, 4 ground truth, 5 lidar) | 3 bytes zero |
//            u32 payload size [B] | i64 stamp [ns, the message's header stamp] | payload
//   clock     payload: f64 rate_factor
//   imu       payload: f64 angular_velocity[3] (body FLU, rad/s), f64 specific_force[3] (m/s^2)
//   odometry / ground truth payload: f64 position[3], orientation (w, x, y, z)[4], linear_velocity[3],
//             angular_velocity[3], pose_variance[6], twist_variance[6] (frames world / body)
//   lidar     payload: u32 point_count, u32 point_stride, f32 data[count * stride] (frame "lidar")
// A truncated last record (the recorder was killed) ends the replay; anything else malformed is an
// error naming the file and byte offset.
#include <array>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "tn/core/clock.hpp"
#include "tn/core/status.hpp"

namespace tn::driver {

enum class RecTopic : std::uint8_t { kClock = 1, kImu = 2, kOdometry = 3, kGroundTruth = 4, kLidar = 5 };

struct Record {
  RecTopic topic = RecTopic::kClock;
  TimeNs stamp = 0;
  std::vector<double> f64;  ///< clock: 1, imu: 6, odometry / ground truth: 25
  std::uint32_t point_count = 0, point_stride = 0;
  std::vector<float> f32;  ///< lidar: point_count * point_stride
};

/// Buffered writer (stdio); write errors are reported by close().
class RecordWriter {
 public:
  static Expected<RecordWriter> open(const std::string& path);
  RecordWriter(RecordWriter&& o) noexcept : f_(o.f_), path_(std::move(o.path_)), failed_(o.failed_) { o.f_ = nullptr; }
  RecordWriter(const RecordWriter&) = delete;
  ~RecordWriter();
  void write(RecTopic topic, TimeNs stamp, const double* f64, std::size_t n64);
  void write_lidar(TimeNs stamp, const float* data, std::uint32_t count, std::uint32_t stride);
  Status close();
  std::uint64_t records() const { return records_; }

 private:
  RecordWriter(std::FILE* f, std::string path) : f_(f), path_(std::move(path)) {}
  void put(const void* p, std::size_t n);
  std::FILE* f_ = nullptr;
  std::string path_;
  bool failed_ = false;
  std::uint64_t records_ = 0;
};

/// Reads a whole recording (checks sizes per topic).
Expected<std::vector<Record>> read_recording(const std::string& path);

}  // namespace tn::driver
