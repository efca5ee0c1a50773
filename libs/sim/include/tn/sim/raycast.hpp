#pragma once
// Ground-truth geometry queries on the world's exact triangle mesh: a bounding-volume hierarchy
// (binned SAH over triangle boxes), closest-hit ray casts (Möller–Trumbore) and the exact body
// ellipsoid contact test. Both queries allocate nothing and are safe to call from many threads.
//
// Frame: ENU world, metres.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "tn/core/status.hpp"
#include "tn/map/aabb.hpp"
#include "tn/map/mesh.hpp"

namespace tn::sim {

struct RayHit {
  double distance = 0.0;       ///< [m] along the unit direction, in (0, max_range].
  Eigen::Vector3d point;       ///< [m] hit point, world.
  std::uint32_t triangle = 0;  ///< Index into the mesh's triangles.
  Eigen::Vector3d normal;      ///< Unit geometric normal of the triangle (from its winding).
};

/// The body ellipsoid E = {x : ‖A⁻¹ Rᵀ (x − p)‖ ≤ 1}, A = diag(semi_axes) (the vehicle: (r, r, h)).
/// The affine map y = A⁻¹ Rᵀ (x − p) takes E to the unit ball and every triangle to a triangle, so
/// the test "does the triangle touch E" is exactly "is the closest point of the mapped triangle to
/// the origin within distance 1" — no sampling, no approximation beyond floating point.
struct EllipsoidContact {
  bool contact = false;  ///< Some triangle meets the closed ellipsoid (scale ≤ 1).
  /// s = min over searched triangles of ‖A⁻¹ Rᵀ (x − p)‖: the factor by which E, scaled about
  /// its centre, just touches the mesh. < 1: penetration, = 1: touching, > 1: clear. +inf when
  /// no triangle lies in the searched box.
  double scale = std::numeric_limits<double>::infinity();
  /// Signed radial gap [m]: along the ray from the centre through the closest (in the ellipsoid
  /// metric) mesh point, the distance from E's surface to that point (negative = penetration
  /// depth along that ray). (s − 1)·|A·u|; it lies between (s − 1)·min(a) and (s − 1)·max(a), which
  /// bound the true Euclidean clearance/penetration. Exact for a sphere.
  double radial_gap_m = std::numeric_limits<double>::infinity();
  Eigen::Vector3d closest_point = Eigen::Vector3d::Zero();  ///< [m] world, on the triangle.
  std::int64_t triangle = -1;                               ///< The closest triangle, −1 if none was searched.
};

struct BvhOptions {
  int max_leaf_triangles = 4;  ///< Leaves hold at most this many triangles, [1, 64].
  int sah_bins = 16;           ///< Binned SAH buckets per axis, [2, 64].
};

class MeshBvh {
 public:
  MeshBvh() = default;
  /// Builds over a copy of the mesh's triangles. Fails on an invalid mesh (bad index, non-finite).
  static Expected<MeshBvh> build(const map::TriangleMesh& mesh, const BvhOptions& options = {});

  /// Closest hit with distance in (0, max_range]; `dir` need not be unit (it is normalised; a
  /// zero or non-finite direction gives no hit).
  std::optional<RayHit> raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                double max_range = std::numeric_limits<double>::infinity()) const;
  /// True if any triangle is hit within (0, max_range] (early exit).
  bool occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range) const;

  /// Exact ellipsoid–mesh test over the triangles whose boxes overlap E's world box grown by
  /// `search_margin_m` (≥ 0). `contact` is exact regardless of the margin; `scale` and the closest
  /// triangle are the minimum over the searched triangles (grow the margin to see clear ones).
  /// `R` is the body → world rotation, `semi_axes` positive.
  EllipsoidContact ellipsoid_contact(const Eigen::Vector3d& p, const Eigen::Matrix3d& R,
                                     const Eigen::Vector3d& semi_axes, double search_margin_m = 0.0) const;
  /// True if E meets the mesh (early exit on the first touching triangle).
  bool ellipsoid_intersects(const Eigen::Vector3d& p, const Eigen::Matrix3d& R, const Eigen::Vector3d& semi_axes) const;

  std::size_t num_triangles() const { return tris_.size(); }
  std::size_t num_nodes() const { return nodes_.size(); }
  int depth() const { return depth_; }
  map::Aabb bounds() const;

  struct Node {
    double lo[3];
    std::uint32_t right_or_first;  ///< Interior: right child index (left is this + 1). Leaf: first triangle.
    std::uint32_t count;           ///< 0 for interior nodes, else the leaf's triangle count.
    double hi[3];
  };
  struct Tri {
    Eigen::Vector3d v0, e1, e2;  ///< Vertex 0 and edges v1 − v0, v2 − v0 (as computed from the mesh).
  };

 private:
  template <bool kAnyHit>
  bool cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double max_range, RayHit* hit) const;
  template <bool kAnyHit>
  EllipsoidContact ellipsoid_query(const Eigen::Vector3d& p, const Eigen::Matrix3d& R, const Eigen::Vector3d& semi_axes,
                                   double margin) const;

  std::vector<Node> nodes_;
  std::vector<Tri> tris_;                              // in leaf order
  std::vector<std::array<Eigen::Vector3d, 3>> verts_;  // in leaf order: the exact mesh corners
  std::vector<std::uint32_t> tri_ids_;                 // leaf order → mesh triangle index
  int depth_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Reference implementations over every triangle (no BVH): for tests and for tiny meshes.

/// Möller–Trumbore ray/triangle test (after Möller & Trumbore 1997): distance t in (0, t_max]
/// along the (unit) direction, or nullopt.
std::optional<double> ray_triangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                                   const Eigen::Vector3d& b, const Eigen::Vector3d& c, double t_max);
/// Closest point of triangle abc to q (Voronoi-region walk, after Ericson, Real-Time Collision
/// Detection §5.1.5).
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& q, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c);
std::optional<RayHit> raycast_brute_force(const map::TriangleMesh& mesh, const Eigen::Vector3d& origin,
                                          const Eigen::Vector3d& dir, double max_range);
EllipsoidContact ellipsoid_contact_brute_force(const map::TriangleMesh& mesh, const Eigen::Vector3d& p,
                                               const Eigen::Matrix3d& R, const Eigen::Vector3d& semi_axes);

/// Half-extents [m] of the world box of the ellipsoid R·diag(semi_axes).
Eigen::Vector3d ellipsoid_half_extents(const Eigen::Matrix3d& R, const Eigen::Vector3d& semi_axes);

}  // namespace tn::sim
