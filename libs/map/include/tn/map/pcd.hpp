#pragma once
// Point-cloud files: PCD (via PCL's reader/writer, confined to pcd.cpp) and a loader that accepts
// either a cloud (.pcd) or a mesh (.stl, surface-sampled) as the obstacle source.

#include <cstddef>
#include <string>

#include "tn/core/status.hpp"
#include "tn/map/point_index.hpp"

namespace tn::map {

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
Expected<PointCloud> load_pcd(const std::string& path, PcdLoadInfo* info = nullptr);

/// Writes `cloud` as PCD (x y z, float32), binary by default. Non-finite points are an error.
Status save_pcd(const std::string& path, const PointCloud& cloud, bool binary = true);

/// Obstacle points from a file, by extension (case-insensitive): `.pcd` → load_pcd; `.stl` →
/// load_stl then sample_surface(mesh, stl_spacing_m) (covering radius 0.75·stl_spacing_m).
Expected<PointCloud> load_obstacles(const std::string& path, double stl_spacing_m = 0.05);

}  // namespace tn::map
