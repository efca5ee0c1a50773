// PCD writing without PCL: x y z as float32, binary or ASCII, with the header PCL itself writes
// (v0.7). Reading, with PCL, is tn::mapio::load_pcd (libs/mapio): tn::map, and every daemon that
// links it, stays free of PCL, VTK and Boost.
#include "tn/map/pcd.hpp"

#include <cstdio>
#include <cstring>
#include <string>

#include "file_util.hpp"

namespace tn::map {

Status save_pcd(const std::string& path, const PointCloud& cloud, bool binary) {
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud[i].allFinite()) return InvalidArgument(path, ": point ", i, " is not finite; not writing the PCD");
  }
  std::string out = str("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\n",
                        "SIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH ", cloud.size(), "\nHEIGHT 1\n",
                        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS ", cloud.size(), "\nDATA ", binary ? "binary" : "ascii", "\n");
  if (binary) {
    static_assert(sizeof(float) == 4, "PCD F 4 is IEEE float32");
    const std::size_t head = out.size();
    out.resize(head + cloud.size() * 12);
    char* p = out.data() + head;
    for (const auto& q : cloud) {
      const float f[3] = {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())};
      std::memcpy(p, f, 12);  // little-endian hosts only, as PCL's own binary files
      p += 12;
    }
  } else {
    char line[96];
    for (const auto& q : cloud) {
      // 9 significant digits: every float32 value reads back exactly.
      const int n =
          std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", static_cast<double>(static_cast<float>(q.x())),
                        static_cast<double>(static_cast<float>(q.y())), static_cast<double>(static_cast<float>(q.z())));
      out.append(line, static_cast<std::size_t>(n));
    }
  }
  return detail::write_whole_file(path, out);
}

}  // namespace tn::map
