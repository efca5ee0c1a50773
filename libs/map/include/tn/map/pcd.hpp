#pragma once
// Writing point-cloud files (PCD, x y z float32, binary or ASCII) — our own few lines, no PCL.
// Reading PCD (every encoding, through PCL) and the .pcd/.stl obstacle loader are in tn::mapio
// (tn/mapio/pcd.hpp): tn::map and the daemons that link it do not link PCL.

#include <string>

#include "tn/core/status.hpp"
#include "tn/map/point_index.hpp"

namespace tn::map {

/// Writes `cloud` as PCD v0.7 (FIELDS x y z, SIZE 4, TYPE F; the header PCL writes), binary by
/// default. Non-finite points are an error; so is a file that cannot be written (naming it).
Status save_pcd(const std::string& path, const PointCloud& cloud, bool binary = true);

}  // namespace tn::map
