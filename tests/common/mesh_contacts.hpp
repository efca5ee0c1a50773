#pragma once
// The planner tests' independent collision check: the body ellipsoid R·diag(r, r, h) under the
// trajectory's flatness attitude against the exact world mesh (not the cloud the planner saw).
#include <gtest/gtest.h>

#include <cmath>

#include "tn/core/vehicle.hpp"
#include "tn/map/mesh.hpp"
#include "tn/sim/raycast.hpp"
#include "tn/trajectory/flatness.hpp"
#include "tn/trajectory/trajectory.hpp"

namespace tn::test {

/// Instants (every 2 ms) at which the body touches the mesh; `first` (if not null) gets the first
/// such time. -1 when the mesh's BVH cannot be built.
inline int mesh_contacts(const traj::Trajectory& traj, const map::TriangleMesh& mesh, const VehicleConfig& v,
                         double* first = nullptr) {
  auto bvh = sim::MeshBvh::build(mesh);
  EXPECT_TRUE(bvh.ok()) << bvh.status().message();
  if (!bvh) return -1;
  const Eigen::Vector3d axes(v.radius_m, v.radius_m, v.half_height_m);
  int contacts = 0;
  for (double t = 0; t <= traj.duration(); t += 0.002) {
    const Eigen::Vector3d zb = traj::thrust_axis(traj.acceleration(t));
    // Any heading: the body is symmetric about z_b.
    const Eigen::Vector3d ref = std::fabs(zb.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d yb = zb.cross(ref).normalized();
    Eigen::Matrix3d R;
    R << yb.cross(zb), yb, zb;
    if (bvh->ellipsoid_intersects(traj.position(t), R, axes) && contacts++ == 0 && first != nullptr) *first = t;
  }
  return contacts;
}

}  // namespace tn::test
