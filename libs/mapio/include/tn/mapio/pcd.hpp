#pragma once
// tn::mapio: point-cloud FILES through PCL, for the `tn` tools (plan, fly, bench) and tests; the
// daemons do not link it, so they do not load PCL, VTK or Boost (34 shared libraries). PCL stays
// the project's reader of PCD files, which come in three encodings and from many writers; writing
// (x y z float32, what our tools write) is tn::map::save_pcd, a few lines of our own
// (tn/map/pcd.hpp), so that tn::map — and tn-planner's failure dumps — stay free of PCL.

#include <cstddef>
#include <string>

#include "tn/core/status.hpp"
#include "tn/map/pcd.hpp"
#include "tn/map/point_index.hpp"

namespace tn::mapio {

/// What `load_pcd` found besides the points.
struct PcdLoadInfo {
  std::size_t points_in_file = 0;     ///< Points the file declares (width × height).
  std::size_t dropped_nonfinite = 0;  ///< Points with a NaN/inf coordinate, dropped.
};

/// Reads a PCD file (ASCII, binary or binary_compressed) with fields x, y, z (any other fields are
/// ignored). Points with a non-finite coordinate (e.g. the holes of an organized sensor cloud) are
/// DROPPED, counted in `info->dropped_nonfinite` and reported by one warning log line; a file whose
/// points are all non-finite gives an error. Missing, empty, truncated or malformed files and files
/// without x/y/z fields give an error naming the file (PCL failures and exceptions are caught).
/// An empty but well-formed cloud (0 points) is returned as an empty cloud.
Expected<map::PointCloud> load_pcd(const std::string& path, PcdLoadInfo* info = nullptr);

/// Obstacle points from a file, by extension (case-insensitive): `.pcd` → load_pcd; `.stl` →
/// map::load_stl then map::sample_surface(mesh, stl_spacing_m) (covering radius 0.75·stl_spacing_m).
Expected<map::PointCloud> load_obstacles(const std::string& path, double stl_spacing_m = 0.05);

}  // namespace tn::mapio
