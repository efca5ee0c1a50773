#pragma once
// Triangle meshes: the exact obstacle geometry of a world. Builders for the generators (boxes,
// subdivided quads), our own STL reader/writer (ASCII and binary, defensive against malformed
// files), and surface sampling with a guaranteed covering radius.
//
// Frame: ENU world, metres.

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "tn/core/status.hpp"
#include "tn/map/aabb.hpp"
#include "tn/map/point_index.hpp"

namespace tn::map {

/// An indexed triangle mesh. Triangles index `vertices`; winding is counter-clockwise seen from
/// the side the face normal points to (the generators make normals point into free space, but
/// nothing in the map library depends on the winding).
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;   ///< [m]
  std::vector<Eigen::Vector3i> triangles;  ///< Vertex indices, each in [0, vertices.size()).

  /// Box of all vertices (empty box for an empty mesh).
  Aabb bounds() const;
  /// Appends `other`'s vertices and triangles (indices shifted); no vertex welding.
  void append(const TriangleMesh& other);

  std::size_t num_triangles() const { return triangles.size(); }
  bool empty() const { return triangles.empty(); }
  /// Vertex k (0..2) of triangle t. Precondition: valid indices.
  const Eigen::Vector3d& corner(std::size_t t, int k) const { return vertices[triangles[t][k]]; }
  /// Total surface area [m²].
  double area() const;
  /// Finite vertices and in-range indices; the message names the first offending triangle/vertex.
  Status validate() const;
};

// ---------------------------------------------------------------------------------------------
// Builders

/// Planar (or bilinear) quad p0 → p1 → p2 → p3 (counter-clockwise seen from the normal
/// (p1 − p0) × (p3 − p0)), split into a regular nu × nv grid of cells so that no cell edge is
/// longer than `max_edge_m` (0 = one cell, two triangles). Well-shaped triangles sample cheaply.
TriangleMesh make_quad(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                       const Eigen::Vector3d& p3, double max_edge_m = 0.0);

/// Closed axis-aligned box with outward normals; faces subdivided as in `make_quad`.
TriangleMesh make_box(const Aabb& box, double max_edge_m = 0.0);

/// The inside of an axis-aligned box (floor, ceiling, four side walls) with normals pointing
/// inwards; `closed_x = false` leaves the two x faces open, `ceiling = false` the top face.
TriangleMesh make_room(const Aabb& box, double max_edge_m = 0.0, bool closed_x = true, bool ceiling = true);

// ---------------------------------------------------------------------------------------------
// STL I/O

/// Reads an ASCII or binary STL file (binary is recognised by its exact size 84 + 50·n). Vertices
/// are welded by exact coordinate. Facet normals are ignored. Every malformed input — missing,
/// empty, truncated, a wrong triangle count, a non-finite coordinate, a syntax error (with its line)
/// or a file with no triangles — gives an error naming the file; the reader never crashes.
Expected<TriangleMesh> load_stl(const std::string& path);

/// Writes a binary STL (float32 coordinates, normals from the winding). Fails (naming the file)
/// on I/O errors, non-finite vertices or bad indices.
Status save_stl(const std::string& path, const TriangleMesh& mesh);

// ---------------------------------------------------------------------------------------------
// Surface sampling

/// The guaranteed covering radius of `sample_surface(mesh, spacing_m)`: every point of every
/// triangle lies within this distance [m] of some sample. It is 0.75·spacing. The verifier's
/// safety margin relies on this value: a body that clears every sample by more than this radius
/// clears the mesh.
constexpr double surface_sampling_covering_radius(double spacing_m) { return 0.75 * spacing_m; }

/// Deterministic surface samples of every triangle, with covering radius
/// ≤ surface_sampling_covering_radius(spacing_m). Each triangle gets the cheapest of three
/// regular grids, each with a proven covering radius c = 0.74·spacing (< 0.75·spacing, slack for
/// rounding). Label the triangle so that BC is its longest edge (then the angles at B and C are
/// ≤ 90° and every point projects orthogonally onto BC):
///  * barycentric: the n×n grid of similar sub-triangles (includes all vertices and edges),
///    n = ⌈ρ/c⌉ with ρ the triangle's own covering radius (circumradius if not obtuse, else
///    ≤ half the longest edge);
///  * rows: k + 1 rows parallel to BC (BC itself, …, the apex A), spacing r = H/k < c, each row
///    sampled end to end at spacing ≤ d = 2·√(c² − r²): every point is within √(r² + (d/2)²) = c of
///    the row below it. Cheapest for long thin triangles;
///  * hexagonal: the hexagonal lattice of spacing √3·c (covering radius c) anchored at B, keeping
///    the lattice points within c of the triangle, each projected onto the triangle (projection
///    onto a convex set is non-expansive, so the radius stays ≤ c). Cheapest for large triangles
///    (~0.385/c² points per m²).
/// Triangles with non-finite vertices are skipped. `spacing_m` must be > 0 (else: empty cloud).
/// Neighbouring triangles both sample their shared edge (duplicates are harmless).
PointCloud sample_surface(const TriangleMesh& mesh, double spacing_m);

/// Number of points `sample_surface` would produce (without producing them).
std::size_t count_surface_samples(const TriangleMesh& mesh, double spacing_m);

}  // namespace tn::map
