// tn::mapio — the one library of threadneedle that links PCL (slow to compile; keep it here):
// reading PCD files in every encoding through PCL's reader, behind a header pre-check.
#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "tn/core/log.hpp"
#include "tn/map/mesh.hpp"
#include "tn/mapio/pcd.hpp"

namespace tn::mapio {

namespace {

using map::PointCloud;

/// Lower-case extension including the dot (".pcd"), or "".
std::string lower_extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& ch : e) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return e;
}

// PCL prints its own errors to the console; we return a Status instead, so silence it while we call.
class QuietPcl {
 public:
  QuietPcl() : saved_(pcl::console::getVerbosityLevel()) { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }
  ~QuietPcl() { pcl::console::setVerbosityLevel(saved_); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

 private:
  pcl::console::VERBOSITY_LEVEL saved_;
};

struct FieldAccess {
  std::uint32_t offset = 0;
  std::uint8_t type = 0;  // pcl::PCLPointField::FLOAT32 / FLOAT64
};

Status find_field(const std::string& path, const pcl::PCLPointCloud2& blob, const char* name, FieldAccess& out) {
  for (const auto& f : blob.fields) {
    if (f.name != name) continue;
    if (f.count < 1) return InvalidArgument(path, ": PCD field '", name, "' has count 0");
    if (f.datatype == pcl::PCLPointField::FLOAT32) {
      out = {f.offset, f.datatype};
      if (f.offset + 4 > blob.point_step) break;
    } else if (f.datatype == pcl::PCLPointField::FLOAT64) {
      out = {f.offset, f.datatype};
      if (f.offset + 8 > blob.point_step) break;
    } else {
      return InvalidArgument(path, ": PCD field '", name, "' must be a float (F 4 or F 8), has PCL datatype ",
                             static_cast<int>(f.datatype));
    }
    return Status::Ok();
  }
  if (std::any_of(blob.fields.begin(), blob.fields.end(), [&](const auto& f) { return f.name == name; }))
    return InvalidArgument(path, ": PCD field '", name, "' lies outside the point record");
  return InvalidArgument(path, ": PCD file has no '", name, "' field (needs x, y, z)");
}

double read_field(const std::uint8_t* rec, const FieldAccess& f) {
  if (f.type == pcl::PCLPointField::FLOAT32) {
    float v;
    std::memcpy(&v, rec + f.offset, 4);
    return v;
  }
  double v;
  std::memcpy(&v, rec + f.offset, 8);
  return v;
}

// PCL's reader trusts the header and can crash on garbage (seen with PCL 1.13), so the header is
// checked here first: every key known, field lists consistent, and the data section as long as
// the header says. Only then is the file handed to PCL.
Status precheck_pcd(const std::string& path, std::uintmax_t file_size) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error(ErrorCode::kIo, path, ": cannot open for reading");
  std::string head(static_cast<std::size_t>(std::min<std::uintmax_t>(file_size, 1 << 20)), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));

  auto bad = [&](const auto&... what) { return InvalidArgument(path, ": not a valid PCD file: ", what...); };
  auto parse_uint = [](const std::string& t, unsigned long long& out) {
    auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), out);
    return ec == std::errc() && ptr == t.data() + t.size();
  };
  std::vector<std::string> fields, sizes, types, counts;
  unsigned long long width = 0, height = 1, points = 0;
  bool have_width = false, have_points = false;
  std::string data_mode;
  std::size_t pos = 0, data_start = 0;
  int line_no = 0;
  while (pos < head.size()) {
    std::size_t end = head.find('\n', pos);
    if (end == std::string::npos) end = head.size();
    std::string line = head.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    for (char ch : line) {
      if (static_cast<unsigned char>(ch) < 0x20 && ch != '\t')
        return bad("line ", line_no, " of the header contains binary data");
    }
    std::istringstream ls(line);
    std::string key;
    if (!(ls >> key) || key[0] == '#') continue;
    std::vector<std::string> v;
    for (std::string t; ls >> t;) v.push_back(t);
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS" || key == "COLUMNS")
      fields = v;
    else if (key == "SIZE")
      sizes = v;
    else if (key == "TYPE")
      types = v;
    else if (key == "COUNT")
      counts = v;
    else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      unsigned long long n = 0;
      if (v.size() != 1 || !parse_uint(v[0], n)) return bad(key, " on line ", line_no, " is not a count");
      if (key == "WIDTH")
        width = n, have_width = true;
      else if (key == "HEIGHT")
        height = n;
      else
        points = n, have_points = true;
    } else if (key == "DATA") {
      if (v.size() != 1 || (v[0] != "ascii" && v[0] != "binary" && v[0] != "binary_compressed"))
        return bad("DATA on line ", line_no, " must be ascii, binary or binary_compressed");
      data_mode = v[0];
      data_start = std::min(pos, head.size());
      break;
    } else {
      return bad("unknown header key '", key.substr(0, 40), "' on line ", line_no);
    }
  }
  if (data_mode.empty()) return bad("no DATA line (truncated header, or not a PCD file)");
  if (fields.empty()) return bad("no FIELDS line");
  if (sizes.size() != fields.size() || types.size() != fields.size() ||
      (!counts.empty() && counts.size() != fields.size()))
    return bad("FIELDS, SIZE, TYPE and COUNT list different numbers of entries");
  if (!have_width) return bad("no WIDTH line");
  if (width > 2'000'000'000ull || height > 2'000'000'000ull || width * height > 2'000'000'000ull)
    return bad("WIDTH x HEIGHT = ", width, " x ", height, " is too large");
  if (have_points && points != width * height)
    return bad("POINTS = ", points, " does not equal WIDTH x HEIGHT = ", width * height);
  unsigned long long point_step = 0;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    unsigned long long sz = 0, cnt = 1;
    if (!parse_uint(sizes[i], sz) || (sz != 1 && sz != 2 && sz != 4 && sz != 8))
      return bad("SIZE of field '", fields[i], "' must be 1, 2, 4 or 8");
    if (types[i] != "F" && types[i] != "I" && types[i] != "U")
      return bad("TYPE of field '", fields[i], "' must be F, I or U");
    if (!counts.empty() && (!parse_uint(counts[i], cnt) || cnt == 0 || cnt > 1'000'000))
      return bad("COUNT of field '", fields[i], "' is invalid");
    point_step += sz * cnt;
  }
  const unsigned long long n = width * height;
  if (data_mode == "binary") {
    if (data_start + n * point_step > file_size)
      return InvalidArgument(path, ": truncated PCD file: ", n, " points of ", point_step, " bytes need ",
                             n * point_step, " bytes of data, the file has ", file_size - data_start);
  } else if (data_mode == "binary_compressed") {
    if (n > 0) {
      if (data_start + 8 > head.size() || data_start + 8 > file_size)
        return InvalidArgument(path, ": truncated PCD file (no compressed-size words)");
      std::uint32_t csize = 0, usize = 0;
      std::memcpy(&csize, head.data() + data_start, 4);
      std::memcpy(&usize, head.data() + data_start + 4, 4);
      if (data_start + 8 + static_cast<unsigned long long>(csize) > file_size)
        return InvalidArgument(path, ": truncated PCD file: compressed data of ", csize, " bytes does not fit");
      if (usize != n * point_step)
        return bad("uncompressed size ", usize, " does not match ", n, " points x ", point_step, " bytes");
    }
  }
  return Status::Ok();
}

}  // namespace

Expected<PointCloud> load_pcd(const std::string& path, PcdLoadInfo* info) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.empty()) return InvalidArgument("empty PCD file name");
  if (!fs::exists(path, ec)) return Error(ErrorCode::kNotFound, path, ": no such file");
  if (fs::is_directory(path, ec)) return Error(ErrorCode::kIo, path, ": is a directory, not a file");
  const auto size = fs::file_size(path, ec);
  if (ec) return Error(ErrorCode::kIo, path, ": cannot read file size: ", ec.message());
  if (size == 0) return InvalidArgument(path, ": empty file (not a PCD)");
  TN_RETURN_IF_ERROR(precheck_pcd(path, size));

  pcl::PCLPointCloud2 blob;
  int rc = -1;
  try {
    QuietPcl quiet;
    pcl::PCDReader reader;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0;
    rc = reader.read(path, blob, origin, orientation, version);
  } catch (const std::exception& e) {
    return InvalidArgument(path, ": malformed PCD file: ", e.what());
  } catch (...) {
    return InvalidArgument(path, ": malformed PCD file (PCL threw an unknown exception)");
  }
  if (rc < 0) return InvalidArgument(path, ": malformed or truncated PCD file (PCL reader error ", rc, ")");

  FieldAccess fx, fy, fz;
  TN_RETURN_IF_ERROR(find_field(path, blob, "x", fx));
  TN_RETURN_IF_ERROR(find_field(path, blob, "y", fy));
  TN_RETURN_IF_ERROR(find_field(path, blob, "z", fz));

  const std::size_t width = blob.width, height = blob.height;
  const std::size_t n = width * height;
  if (n > 0) {
    if (blob.point_step == 0 || blob.row_step < width * blob.point_step)
      return InvalidArgument(path, ": malformed PCD file: inconsistent point/row size");
    if (blob.data.size() < (height - 1) * static_cast<std::size_t>(blob.row_step) + width * blob.point_step)
      return InvalidArgument(path, ": truncated PCD file: ", n, " points declared, data holds ", blob.data.size(),
                             " bytes");
  }
  PointCloud cloud;
  cloud.reserve(n);
  std::size_t dropped = 0;
  for (std::size_t r = 0; r < height; ++r) {
    for (std::size_t c = 0; c < width; ++c) {
      const std::uint8_t* rec = blob.data.data() + r * blob.row_step + c * blob.point_step;
      const Eigen::Vector3d p(read_field(rec, fx), read_field(rec, fy), read_field(rec, fz));
      if (!p.allFinite()) {
        ++dropped;
        continue;
      }
      cloud.push_back(p);
    }
  }
  if (info) *info = PcdLoadInfo{n, dropped};
  if (dropped > 0) {
    if (cloud.empty()) return InvalidArgument(path, ": all ", n, " points of the PCD file are non-finite");
    log::warn(path, ": dropped ", dropped, " of ", n, " points with a non-finite coordinate");
  }
  return cloud;
}

Expected<PointCloud> load_obstacles(const std::string& path, double stl_spacing_m) {
  const std::string ext = lower_extension(path);
  if (ext == ".pcd") return load_pcd(path);
  if (ext == ".stl") {
    if (!(stl_spacing_m > 0) || !std::isfinite(stl_spacing_m))
      return InvalidArgument(path, ": STL sampling spacing ", stl_spacing_m, " m must be > 0");
    auto mesh = map::load_stl(path);
    if (!mesh) return mesh.status();
    return map::sample_surface(*mesh, stl_spacing_m);
  }
  return InvalidArgument(path, ": unknown obstacle file type '", ext, "' (expected .pcd or .stl)");
}

}  // namespace tn::mapio
