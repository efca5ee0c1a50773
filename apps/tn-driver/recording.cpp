#include "recording.hpp"

#include <cstring>

namespace tn::driver {

namespace {
constexpr char kMagic[8] = {'T', 'N', 'R', 'E', 'C', '0', '1', '\n'};

std::size_t f64_count(RecTopic t) {
  switch (t) {
    case RecTopic::kClock:
      return 1;
    case RecTopic::kImu:
      return 6;
    case RecTopic::kOdometry:
    case RecTopic::kGroundTruth:
      return 25;
    case RecTopic::kLidar:
      return 0;
  }
  return 0;
}
}  // namespace

Expected<RecordWriter> RecordWriter::open(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return Error(ErrorCode::kFailed, "record: cannot create '", path, "': ", std::strerror(errno));
  RecordWriter w(f, path);
  w.put(kMagic, sizeof(kMagic));
  return w;
}

RecordWriter::~RecordWriter() { (void)close(); }

void RecordWriter::put(const void* p, std::size_t n) {
  if (f_ && std::fwrite(p, 1, n, f_) != n) failed_ = true;
}

void RecordWriter::write(RecTopic topic, TimeNs stamp, const double* f64, std::size_t n64) {
  if (!f_) return;
  const std::uint8_t head[4] = {static_cast<std::uint8_t>(topic), 0, 0, 0};
  const std::uint32_t size = static_cast<std::uint32_t>(n64 * sizeof(double));
  put(head, 4);
  put(&size, 4);
  put(&stamp, 8);
  put(f64, size);
  ++records_;
}

void RecordWriter::write_lidar(TimeNs stamp, const float* data, std::uint32_t count, std::uint32_t stride) {
  if (!f_) return;
  const std::uint8_t head[4] = {static_cast<std::uint8_t>(RecTopic::kLidar), 0, 0, 0};
  const std::uint64_t bytes = 8 + static_cast<std::uint64_t>(count) * stride * sizeof(float);
  const std::uint32_t size = static_cast<std::uint32_t>(bytes);
  put(head, 4);
  put(&size, 4);
  put(&stamp, 8);
  put(&count, 4);
  put(&stride, 4);
  put(data, bytes - 8);
  ++records_;
}

Status RecordWriter::close() {
  if (!f_) return Status::Ok();
  const bool flush_failed = std::fclose(f_) != 0;
  f_ = nullptr;
  if (failed_ || flush_failed) return Error(ErrorCode::kFailed, "record: writing '", path_, "' failed");
  return Status::Ok();
}

Expected<std::vector<Record>> read_recording(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Error(ErrorCode::kInvalidArgument, "replay: cannot open '", path, "': ", std::strerror(errno));
  std::vector<Record> out;
  char magic[8];
  auto bad = [&](std::uint64_t off, const std::string& what) -> Status {
    std::fclose(f);
    return InvalidArgument(path, ": byte ", off, ": ", what);
  };
  if (std::fread(magic, 1, 8, f) != 8 || std::memcmp(magic, kMagic, 8) != 0)
    return bad(0, "not a tn-driver recording (expected the header TNREC01)");
  std::uint64_t off = 8;
  for (;;) {
    std::uint8_t head[4];
    std::uint32_t size = 0;
    Record r;
    const std::size_t got = std::fread(head, 1, 4, f);
    if (got == 0) break;                                                                           // end of file
    if (got != 4 || std::fread(&size, 4, 1, f) != 1 || std::fread(&r.stamp, 8, 1, f) != 1) break;  // truncated tail
    if (head[0] < 1 || head[0] > 5) return bad(off, "unknown topic code " + std::to_string(head[0]));
    r.topic = static_cast<RecTopic>(head[0]);
    if (r.topic == RecTopic::kLidar) {
      if (size < 8) return bad(off, "lidar record shorter than its counts");
      if (std::fread(&r.point_count, 4, 1, f) != 1 || std::fread(&r.point_stride, 4, 1, f) != 1) break;
      const std::uint64_t n = static_cast<std::uint64_t>(r.point_count) * r.point_stride;
      if (8 + n * sizeof(float) != size)
        return bad(off, "lidar record size " + std::to_string(size) + " does not match " +
                            std::to_string(r.point_count) + " x " + std::to_string(r.point_stride) + " floats");
      r.f32.resize(n);
      if (std::fread(r.f32.data(), sizeof(float), n, f) != n) break;
    } else {
      const std::size_t n = f64_count(r.topic);
      if (size != n * sizeof(double))
        return bad(off, "record size " + std::to_string(size) + " for topic " + std::to_string(head[0]) +
                            " (expected " + std::to_string(n * sizeof(double)) + ")");
      r.f64.resize(n);
      if (std::fread(r.f64.data(), sizeof(double), n, f) != n) break;
    }
    off += 16 + size;
    out.push_back(std::move(r));
  }
  std::fclose(f);
  return out;
}

}  // namespace tn::driver
