#pragma once
// Convex safe-flight-corridor polytopes around a point seed or a line-segment seed, after Liu et
// al., "Planning dynamically feasible trajectories for quadrotors using safe flight corridors in
// 3-D complex environments", RA-L 2017 (the "RILS" generator cited by Ren et al., ICRA 2023):
//
//   1. Ellipsoid. Point seed: a sphere centred on the seed (the metric is Euclidean distance).
//      Line seed a→b: long half-axis |b−a|/2 along the segment, short half-axes initially equal to
//      it (a sphere through both ends); then, while obstacle points lie strictly inside, the closest
//      one (in the ellipsoid's metric) shrinks the two short axes together (the frame is rolled about
//      the segment so that point lies in the first short axis' plane); finally the second short axis
//      is restored and shrunk the same way by the points inside. No obstacle point is left strictly
//      inside, and the segment is its long axis.
//   2. Half-spaces. Repeatedly take the remaining obstacle point p closest in the ellipsoid metric,
//      add the plane through p tangent to the ellipsoid scaled to pass through p (normal
//      ∝ E^{-2}(p − centre)), pushed back towards the seed by `point_margin_m`, and drop every point
//      on or beyond the unpushed plane (its margin ball is then outside the pushed half-space).
//   3. Clip by the local box (whose points are the only obstacles considered).
//
// Local box: point seeds — world-axis-aligned, seed ± box_half_extents_m. Line seeds — aligned with
// the segment: axis 1 along b−a with half-extent |b−a|/2 + hx, axis 2 horizontal (z × axis 1;
// world y if the segment is vertical) with hy, axis 3 = axis 1 × axis 2 with hz; centred on the
// midpoint. Obstacles: PointIndex::box_query of the box grown by point_margin_m (a margin ball centred
// just outside the box can reach into it), filtered to that grown box.
//
// Guarantees (margin 0): the seed (both ends of a line seed) lies inside the polytope, and no
// obstacle point of the box lies strictly inside. With a margin > 0 the seed can end up outside
// (an obstacle closer than the margin): `seed_inside` reports it. If `max_planes` stops the loop
// early, `num_uncovered` obstacle points may remain inside.
//
// Speed: no sorting; each plane costs one pass over the still-remaining points, which shrink
// geometrically; a CorridorBuilder reuses its scratch buffers (the result's matrices are the only
// allocations after warm-up).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "tn/core/config.hpp"
#include "tn/core/fields.hpp"
#include "tn/core/status.hpp"
#include "tn/corridor/polytope.hpp"
#include "tn/map/point_index.hpp"

namespace tn::corridor {

struct CorridorOptions {
  /// Half-extents of the local box around the seed [m], each in (0, 100]. See the header comment
  /// for its orientation (world axes for point seeds, segment-aligned for line seeds).
  Eigen::Vector3d box_half_extents_m = Eigen::Vector3d(1.5, 1.5, 1.0);
  /// Obstacle points are balls of this radius [m], [0, 10]: planes are pushed back by it.
  double point_margin_m = 0.0;
  /// Most obstacle half-spaces per polytope (the 6 box planes come on top), [1, 10000].
  int max_planes = 64;

  /// The one list of keys, bounds and units (tn/core/fields.hpp): load, validate and docs.
  template <typename Fields>
  void fields(Fields& f) {
    f("box_half_extents", box_half_extents_m, Range::OpenClosed(0, 100), "m",
      "half-extents of the local box around the seed");
    f("point_margin", point_margin_m, Range::Closed(0, 10), "m", "obstacle points are balls of this radius");
    f("max_planes", max_planes, Range::Closed(1, 10000), "", "most obstacle half-spaces per polytope (+ 6 box planes)");
  }
  /// Reads the keys of `fields` present in `node`, then validate().
  Status load(const ConfigNode& node);
  Status validate() const;
};

/// The seed ellipsoid: {centre + R·diag(axes)·u : |u| <= 1}.
struct Ellipsoid {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< Columns: the axes' directions.
  Eigen::Vector3d axes = Eigen::Vector3d::Zero();   ///< Half-axis lengths [m].
};

struct CorridorResult {
  Polytope poly;                     ///< Obstacle planes first, then the 6 box planes.
  bool seed_inside = false;          ///< Seed (both ends of a line seed) inside `poly`.
  int num_obstacles_considered = 0;  ///< Obstacle points inside the local box.
  int num_obstacle_planes = 0;       ///< Planes from obstacles (poly has 6 more).
  int num_uncovered = 0;             ///< Points not excluded when max_planes was reached.
  Ellipsoid ellipsoid;               ///< Seed ellipsoid (point seeds: sphere up to the nearest point).
};

/// Reusable generator (scratch buffers kept between calls). Not thread-safe.
class CorridorBuilder {
 public:
  explicit CorridorBuilder(const CorridorOptions& options = {}) : opts_(options) {}
  Status set_options(const CorridorOptions& options);
  const CorridorOptions& options() const { return opts_; }

  /// Errors (kInvalidArgument): non-finite seed, invalid options, seed exactly on an obstacle point.
  Expected<CorridorResult> point(const Eigen::Vector3d& seed, const map::PointIndex& obstacles);
  /// Errors (kInvalidArgument): non-finite ends, invalid options, an obstacle point on the segment.
  /// A segment shorter than 1e-9 m is a point seed.
  Expected<CorridorResult> line(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const map::PointIndex& obstacles);

 private:
  // Gathers the obstacle points inside the box (frame Rb, centre c, half-extents h) into q_
  // expressed in the ellipsoid frame (E.R, E.center).
  void gather(const map::PointIndex& obstacles, const Eigen::Matrix3d& Rb, const Eigen::Vector3d& c,
              const Eigen::Vector3d& h);
  Status shrink_line_ellipsoid(Ellipsoid& E);
  void cut(const Ellipsoid& E, const Eigen::Matrix3d& Rb, const Eigen::Vector3d& c, const Eigen::Vector3d& h,
           CorridorResult& out);

  CorridorOptions opts_;
  std::vector<std::uint32_t> idx_;
  std::vector<Eigen::Vector3d> world_;  // candidate points (world)
  std::vector<Eigen::Vector3d> q_;      // candidate points in the ellipsoid frame
  std::vector<std::uint32_t> alive_;
  std::vector<Eigen::Vector3d> planes_n_;  // obstacle planes (world normal, offset)
  std::vector<double> planes_b_;
};

/// One-shot conveniences (a temporary CorridorBuilder).
Expected<CorridorResult> point_corridor(const Eigen::Vector3d& seed, const map::PointIndex& obstacles,
                                        const CorridorOptions& options = {});
Expected<CorridorResult> line_corridor(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const map::PointIndex& obstacles, const CorridorOptions& options = {});

}  // namespace tn::corridor
