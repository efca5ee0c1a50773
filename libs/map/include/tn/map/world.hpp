#pragma once
// World generators: deterministic (per seed) test environments with narrow tilted gaps, plus the
// vendored Office benchmark. A world is an exact triangle mesh with a start, a goal and bounds;
// `write_world` stores it as <prefix>.stl (exact geometry), <prefix>.pcd (surface samples) and
// <prefix>.yaml (metadata).
//
// Randomness: std::mt19937_64 (fully specified by the standard) with our own mapping to [0, 1)
// (53 high bits), never std::uniform_real_distribution (implementation-defined output), so the same
// seed gives the same world with any standard library.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "tn/core/config.hpp"
#include "tn/core/fields.hpp"
#include "tn/core/status.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/map/aabb.hpp"
#include "tn/map/mesh.hpp"

namespace tn::map {

/// A rectangular through-hole in a wall, for tests and checks (planners must not use it).
struct Gap {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();   ///< Centre of the hole, mid-thickness [m].
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();  ///< Unit normal of the wall (the way through).
  double width = 0;                                   ///< Narrow side of the hole [m].
  double length = 0;                                  ///< Long side of the hole [m].
  double tilt_rad = 0;   ///< Angle of the long side from horizontal, in the wall plane [rad].
  double thickness = 0;  ///< Wall thickness = depth of the hole [m].
  /// Unit vector of the long side (in the wall plane) and of the narrow side.
  Eigen::Vector3d long_axis() const;
  Eigen::Vector3d short_axis() const;
};

struct World {
  std::string kind;                                                                 ///< "maze", "forest", "office".
  std::uint64_t seed = 0;                                                           ///< Generator seed (0 for office).
  TriangleMesh mesh;                                                                ///< Exact obstacle geometry [m].
  Eigen::Vector3d start = Eigen::Vector3d::Zero(), goal = Eigen::Vector3d::Zero();  ///< [m]
  Aabb bounds;                ///< The region to map and plan in [m].
  std::vector<Gap> gaps;      ///< The gaps, for tests and checks only.
  std::vector<Aabb> pillars;  ///< Box pillars, for tests and checks only.
  /// The generator's parameters as (key, YAML value text), written to the YAML file.
  std::vector<std::pair<std::string, std::string>> parameters;
};

/// Random gap shape and placement, shared by the maze and forest generators.
struct GapOptions {
  double width_min_m = 0.36;   ///< Narrow side, lower bound [m], (0, width_max].
  double width_max_m = 0.46;   ///< Narrow side, upper bound [m]; must be < 2r (a sphere cannot pass).
  double length_min_m = 0.70;  ///< Long side, lower bound [m]; must be ≥ 2r + 0.2 (the body fits tilted).
  double length_max_m = 0.90;  ///< Long side, upper bound [m].
  double tilt_max_deg = 60.0;  ///< Tilt of the long side from horizontal, uniform in [−max, max] [deg], [0, 90].
  double margin_m = 0.5;       ///< Minimum distance of the hole from the section's faces [m], ≥ 0.

  template <typename Fields>
  void fields(Fields& f) {
    f("width_min", width_min_m, Range::OpenClosed(0, 5), "m", "narrow side of a gap, lower bound");
    f("width_max", width_max_m, Range::OpenClosed(0, 5), "m", "narrow side, upper bound (< 2r)");
    f("length_min", length_min_m, Range::OpenClosed(0, 10), "m", "long side, lower bound (>= 2r + 0.2)");
    f("length_max", length_max_m, Range::OpenClosed(0, 10), "m", "long side, upper bound");
    f("tilt_max", tilt_max_deg, Range::Closed(0, 90), "deg", "tilt of the long side from horizontal, U[-max, max]");
    f("margin", margin_m, Range::Closed(0, 10), "m", "least distance of the hole from the section's faces");
  }
  /// Keys: width_min, width_max, length_min, length_max [m], tilt_max [deg], margin [m].
  Status load(const ConfigNode& node) { return fields::load(*this, node); }
  /// Range checks, and the vehicle conditions above (width_max < 2r ≤ length_min − 0.2, width_min > 2h).
  Status validate(const VehicleConfig& vehicle = {}) const;
};

struct MazeOptions {
  int walls = 5;                   ///< Number of walls [1, 10].
  double wall_spacing_m = 4.0;     ///< Distance between consecutive walls [m], [1, 20].
  double wall_thickness_m = 0.10;  ///< Wall thickness [m], (0, 0.15].
  double half_width_m = 1.5;       ///< Corridor spans y ∈ [−half_width, half_width] [m], [1, 10].
  double height_m = 3.0;           ///< Corridor spans z ∈ [0, height] [m], [2, 10].
  double start_before_m = 1.5;     ///< Start is this far before the first wall [m], [0.5, 10].
  double goal_after_min_m = 1.5;   ///< Goal is U[min, max] after the last wall [m].
  double goal_after_max_m = 2.0;
  double end_margin_m = 1.0;  ///< Corridor extends this far beyond start and goal [m], [0.3, 10].
  /// Start and goal lie up to this far from the corridor's centre line in y and z (uniform, at
  /// least 0.6 m from the faces) [m], [0, 10]; 0: on the centre line.
  double end_offset_m = 0.0;
  int pillars_per_bay = 0;         ///< Optional floor-to-ceiling box pillars between walls, [0, 10].
  double pillar_size_min_m = 0.2;  ///< Pillar side, U[min, max] [m].
  double pillar_size_max_m = 0.4;
  double route_clearance_m = 0.6;  ///< Pillars keep this far (horizontally) from the route [m].
  double face_max_edge_m = 1.0;    ///< Large faces are split so no triangle edge exceeds this [m].
  GapOptions gap;

  template <typename Fields>
  void fields(Fields& f) {
    f("walls", walls, Range::Closed(1, 10), "", "number of walls");
    f("wall_spacing", wall_spacing_m, Range::Closed(1, 20), "m", "distance between consecutive walls");
    f("wall_thickness", wall_thickness_m, Range::OpenClosed(0, 0.15), "m", "wall thickness");
    f("half_width", half_width_m, Range::Closed(1, 10), "m", "the corridor spans y in [-half_width, half_width]");
    f("height", height_m, Range::Closed(2, 10), "m", "the corridor spans z in [0, height]");
    f("start_before", start_before_m, Range::Closed(0.5, 10), "m", "start this far before the first wall");
    f("goal_after_min", goal_after_min_m, Range::Closed(0.5, 10), "m", "goal U[min, max] after the last wall");
    f("goal_after_max", goal_after_max_m, Range::Closed(0.5, 10), "m", "(>= goal_after_min)");
    f("end_margin", end_margin_m, Range::Closed(0.3, 10), "m", "corridor beyond start and goal");
    f("end_offset", end_offset_m, Range::Closed(0, 10), "m", "start and goal off the centre line, up to");
    f("pillars_per_bay", pillars_per_bay, Range::Closed(0, 10), "", "box pillars between walls");
    f("pillar_size_min", pillar_size_min_m, Range::OpenClosed(0, 2), "m", "pillar side U[min, max]");
    f("pillar_size_max", pillar_size_max_m, Range::OpenClosed(0, 2), "m", "(>= pillar_size_min)");
    f("route_clearance", route_clearance_m, Range::Closed(0, 5), "m", "pillars keep this far from the route");
    f("face_max_edge", face_max_edge_m, Range::Closed(0, 100), "m", "large faces split to edges below this");
    f.group("gap", gap);
  }
  /// Keys as the fields without unit suffix (walls, wall_spacing, ...), gaps under `gap`.
  Status load(const ConfigNode& node) { return fields::load(*this, node); }
  Status validate(const VehicleConfig& vehicle = {}) const;
};

struct ForestOptions {
  double length_m = 162.0;         ///< Channel spans x ∈ [0, length] [m], [40, 1000].
  double half_width_m = 5.0;       ///< y ∈ [−half_width, half_width] [m], [4, 6] (8–12 m wide).
  double height_m = 4.0;           ///< z ∈ [0, height]; pillars and walls are full height [m], [2.5, 10].
  int walls = 5;                   ///< Walls across the channel, each with one gap, [5, 20].
  double wall_thickness_m = 0.10;  ///< [m], (0, 0.15].
  double wall_jitter_m = 3.0;      ///< Wall x positions: evenly spaced ± U[−jitter, jitter] [m].
  int pillars = 140;               ///< Box pillars to place (fewer if placement fails) [0, 2000].
  double pillar_size_min_m = 0.3;  ///< Pillar footprint side U[min, max] [m].
  double pillar_size_max_m = 1.2;
  double route_clearance_m = 1.0;  ///< Pillars keep this far (horizontally) from the guaranteed route [m].
  double wall_clearance_m = 1.5;   ///< Pillars keep this far (in x) from every wall [m].
  double approach_m = 1.5;         ///< The route meets each gap straight along its normal over this length [m].
  double end_margin_m = 2.0;       ///< Start at x = end_margin, goal at x = length − end_margin [m].
  double face_max_edge_m = 2.0;    ///< Large faces are split so no triangle edge exceeds this [m].
  GapOptions gap{.width_min_m = 0.36,
                 .width_max_m = 0.46,
                 .length_min_m = 0.7,
                 .length_max_m = 0.9,
                 .tilt_max_deg = 60.0,
                 .margin_m = 1.0};

  template <typename Fields>
  void fields(Fields& f) {
    f("length", length_m, Range::Closed(40, 1000), "m", "the channel spans x in [0, length]");
    f("half_width", half_width_m, Range::Closed(4, 6), "m", "y in [-half_width, half_width]");
    f("height", height_m, Range::Closed(2.5, 10), "m", "z in [0, height]");
    f("walls", walls, Range::Closed(5, 20), "", "walls across the channel, one gap each");
    f("wall_thickness", wall_thickness_m, Range::OpenClosed(0, 0.15), "m", "wall thickness");
    f("wall_jitter", wall_jitter_m, Range::Closed(0, 50), "m", "wall x: evenly spaced +- U[-jitter, jitter]");
    f("pillars", pillars, Range::Closed(0, 2000), "", "box pillars to place");
    f("pillar_size_min", pillar_size_min_m, Range::OpenClosed(0, 5), "m", "pillar side U[min, max]");
    f("pillar_size_max", pillar_size_max_m, Range::OpenClosed(0, 5), "m", "(>= pillar_size_min)");
    f("route_clearance", route_clearance_m, Range::Closed(0, 5), "m", "pillars keep this far from the route");
    f("wall_clearance", wall_clearance_m, Range::Closed(0, 10), "m", "pillars keep this far (in x) from walls");
    f("approach", approach_m, Range::Closed(0, 10), "m", "the route meets each gap along its normal");
    f("end_margin", end_margin_m, Range::Closed(0.5, 20), "m", "start and goal this far from the ends");
    f("face_max_edge", face_max_edge_m, Range::Closed(0, 100), "m", "large faces split to edges below this");
    f.group("gap", gap);
  }
  Status load(const ConfigNode& node) { return fields::load(*this, node); }
  Status validate(const VehicleConfig& vehicle = {}) const;
};

/// A closed corridor (floor, ceiling, side walls, end caps) crossed by `walls` walls perpendicular
/// to x, each spanning the whole section with ONE tilted rectangular through-gap. The corridor
/// starts at x = 0; start and goal at mid-height, y = 0.
Expected<World> make_maze(std::uint64_t seed, const MazeOptions& options = {});

/// A ≈160 m channel (floor, side walls, end caps; the bounds' top at `height` acts as the ceiling,
/// and walls and pillars reach it) through a forest of box pillars, crossed by ≥ 5 full-section
/// walls with one narrow tilted gap each. A route start → (approach, gap, exit)… → goal is kept
/// free of pillars by `route_clearance_m`. Stand-in for the paper's Zhangjiajie map.
Expected<World> make_forest(std::uint64_t seed, const ForestOptions& options = {});

/// The vendored Office mesh (data/worlds/office/office.stl, from sikang/mpl_ros, Apache-2.0),
/// start (8, 13, 1.3), goal (28.5, 14, 1.3), bounds = the mesh's bounding box. `stl_path` empty →
/// found with tn::find_repo_file.
Expected<World> make_office(const std::string& stl_path = "");

/// Writes <prefix>.stl (binary, exact mesh), <prefix>.pcd (binary, sample_surface at
/// `cloud_spacing_m`, covering radius 0.75·spacing) and <prefix>.yaml (kind, seed, start, goal,
/// bounds, file names, counts, parameters, gaps). Creates the parent directory if needed.
Status write_world(const World& world, const std::string& out_prefix, double cloud_spacing_m = 0.05);

/// Metadata read back from a world YAML file (the mesh/cloud paths are resolved next to it).
struct WorldInfo {
  std::string kind;
  std::uint64_t seed = 0;
  Eigen::Vector3d start = Eigen::Vector3d::Zero(), goal = Eigen::Vector3d::Zero();
  Aabb bounds;
  std::string mesh_path, cloud_path;  ///< Absolute or relative to the working directory.
  double cloud_spacing_m = 0.05;
  std::vector<Gap> gaps;
};
/// Reads a YAML file written by `write_world`; errors name the file and key.
Expected<WorldInfo> load_world_info(const std::string& yaml_path);

/// One wall perpendicular to x: the slab [x − t/2, x + t/2] × [y0, y1] × [z0, z1] with one
/// rectangular through-hole (centre (yc, zc), long side `length` at `tilt_rad` from the y axis,
/// narrow side `width`). A closed, consistently oriented 2-manifold: both faces (the holed
/// rectangle triangulated with its 8 corners only), the hole's four inner faces and the four rim
/// faces — 16 vertices, 32 triangles, no T-junctions. Fails if the hole does not fit strictly inside.
Expected<TriangleMesh> make_wall_with_gap(double x, double thickness, const Eigen::Vector2d& yz_min,
                                          const Eigen::Vector2d& yz_max, const Eigen::Vector2d& gap_center_yz,
                                          double length, double width, double tilt_rad);

}  // namespace tn::map
