#include "tn/map/world.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>

#include "file_util.hpp"
#include "tn/map/pcd.hpp"

namespace tn::map {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Deterministic uniform numbers: mt19937_64 is fully specified; the mapping to [0, 1) is ours.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : g_(seed) {}
  double u01() { return static_cast<double>(g_() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * u01(); }

 private:
  std::mt19937_64 g_;
};

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v == 0 ? 0.0 : v);
  return buf;
}
std::string vec(const Eigen::Vector3d& v) {
  char buf[128];
  auto z = [](double d) { return d == 0 ? 0.0 : d; };
  std::snprintf(buf, sizeof buf, "[%.9g, %.9g, %.9g]", z(v.x()), z(v.y()), z(v.z()));
  return buf;
}

// ------------------------------------------------------------------ 2-D triangulation of a holed rectangle

using V2 = Eigen::Vector2d;
double orient(const V2& a, const V2& b, const V2& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}
bool in_triangle_closed(const V2& p, const V2& a, const V2& b, const V2& c) {
  return orient(a, b, p) >= 0 && orient(b, c, p) >= 0 && orient(c, a, p) >= 0;
}

// pts[0..3]: outer rectangle CCW, pts[4..7]: hole CCW, strictly inside. Ear clipping of the polygon
// bridged from the hole's rightmost vertex to an outer corner on the right side (visible: every
// other point of that segment is right of the whole hole). Only the 8 corners are used.
Expected<std::vector<std::array<int, 3>>> triangulate_holed_quad(const std::array<V2, 8>& pts) {
  int m = 4;
  for (int i = 5; i < 8; ++i) {
    if (pts[i].x() > pts[m].x() || (pts[i].x() == pts[m].x() && pts[i].y() > pts[m].y())) m = i;
  }
  // Outer corner with max x and min y (pts ordered CCW from (min,min): 0 → 1 is along +x).
  int o = 0;
  for (int i = 1; i < 4; ++i) {
    if (pts[i].x() > pts[o].x() || (pts[i].x() == pts[o].x() && pts[i].y() < pts[o].y())) o = i;
  }
  // The bridged, weakly simple polygon (10 vertices, cyclic):
  //   [o+1, o+2, o+3, o, M, M-1, M-2, M-3, M, o]: the outer loop CCW ending at o, into the hole at
  //   M, around the hole clockwise, back to M and across the bridge to o.
  std::vector<int> poly;
  for (int k = 0; k < 4; ++k) poly.push_back((o + 1 + k) % 4);
  const int hm = m - 4;
  for (int k = 0; k <= 4; ++k) poly.push_back(4 + (hm - k + 8) % 4);
  poly.push_back(o);
  std::vector<std::array<int, 3>> tris;
  double scale = 0;
  for (const auto& p : pts) scale = std::max(scale, p.cwiseAbs().maxCoeff());
  const double eps = 1e-12 * std::max(1.0, scale * scale);
  int guard = 0;
  while (poly.size() > 3 && guard++ < 100) {
    const std::size_t n = poly.size();
    bool clipped = false;
    for (std::size_t i = 0; i < n; ++i) {
      const int ip = poly[(i + n - 1) % n], ic = poly[i], in = poly[(i + 1) % n];
      if (ip == in || orient(pts[ip], pts[ic], pts[in]) <= eps) continue;
      bool blocked = false;
      for (int j : poly) {
        if (j == ip || j == ic || j == in) continue;
        if (in_triangle_closed(pts[j], pts[ip], pts[ic], pts[in])) {
          blocked = true;
          break;
        }
      }
      if (blocked) continue;
      tris.push_back({ip, ic, in});
      poly.erase(poly.begin() + static_cast<std::ptrdiff_t>(i));
      clipped = true;
      break;
    }
    if (!clipped) return Error(ErrorCode::kInternal, "wall triangulation found no ear");
  }
  if (poly.size() == 3) {
    if (orient(pts[poly[0]], pts[poly[1]], pts[poly[2]]) <= eps)
      return Error(ErrorCode::kInternal, "wall triangulation left a degenerate triangle");
    tris.push_back({poly[0], poly[1], poly[2]});
  }
  // Self-check: positive triangles whose areas add up to the holed area.
  double sum = 0;
  for (const auto& t : tris) sum += 0.5 * orient(pts[t[0]], pts[t[1]], pts[t[2]]);
  double outer = 0, hole = 0;
  for (int i = 0; i < 4; ++i) {
    outer += 0.5 * (pts[i].x() * pts[(i + 1) % 4].y() - pts[(i + 1) % 4].x() * pts[i].y());
    hole += 0.5 * (pts[4 + i].x() * pts[4 + (i + 1) % 4].y() - pts[4 + (i + 1) % 4].x() * pts[4 + i].y());
  }
  if (tris.size() != 8 || std::fabs(sum - (outer - hole)) > 1e-9 * std::max(1.0, outer))
    return Error(ErrorCode::kInternal, "wall triangulation check failed (", tris.size(), " triangles, area ", sum,
                 " vs ", outer - hole, ")");
  return tris;
}

// Appends quad a-b-c-d (a cycle) as two triangles whose normal points along `facing`.
void add_quad(TriangleMesh& mesh, int a, int b, int c, int d, const Eigen::Vector3d& facing) {
  const Eigen::Vector3d& pa = mesh.vertices[a];
  const Eigen::Vector3d n = (mesh.vertices[b] - pa).cross(mesh.vertices[c] - pa);
  if (n.dot(facing) >= 0) {
    mesh.triangles.emplace_back(a, b, c);
    mesh.triangles.emplace_back(a, c, d);
  } else {
    mesh.triangles.emplace_back(a, c, b);
    mesh.triangles.emplace_back(a, d, c);
  }
}

// ------------------------------------------------------------------ random gaps and layout helpers

Expected<Gap> sample_gap(Rng& rng, const GapOptions& g, double x, double thickness, double y0, double y1, double z0,
                         double z1) {
  Gap gap;
  gap.width = rng.uniform(g.width_min_m, g.width_max_m);
  gap.length = rng.uniform(g.length_min_m, g.length_max_m);
  gap.tilt_rad = rng.uniform(-g.tilt_max_deg, g.tilt_max_deg) * kDeg;
  gap.thickness = thickness;
  gap.normal = Eigen::Vector3d::UnitX();
  const double c = std::fabs(std::cos(gap.tilt_rad)), s = std::fabs(std::sin(gap.tilt_rad));
  const double ey = 0.5 * gap.length * c + 0.5 * gap.width * s;
  const double ez = 0.5 * gap.length * s + 0.5 * gap.width * c;
  const double ylo = y0 + g.margin_m + ey, yhi = y1 - g.margin_m - ey;
  const double zlo = z0 + g.margin_m + ez, zhi = z1 - g.margin_m - ez;
  if (ylo > yhi || zlo > zhi)
    return InvalidArgument("the wall section [", y0, ", ", y1, "] x [", z0, ", ", z1,
                           "] m is too small for a gap with margin ", g.margin_m, " m");
  gap.center = Eigen::Vector3d(x, rng.uniform(ylo, yhi), rng.uniform(zlo, zhi));
  return gap;
}

// Distance in the xy plane from segment [a, b] to the rectangle [lo, hi] (0 if they meet).
double segment_rect_distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& lo,
                             const Eigen::Vector2d& hi) {
  auto point_rect = [&](const Eigen::Vector2d& p) {
    const Eigen::Vector2d d = (lo - p).cwiseMax(p - hi).cwiseMax(Eigen::Vector2d::Zero());
    return d.norm();
  };
  // The distance along the segment is convex; golden-section would do, but a fine sampling plus the
  // rectangle corners' projections is exact enough and simple: check corners against the segment too.
  double best = std::min(point_rect(a), point_rect(b));
  const Eigen::Vector2d ab = b - a;
  const double l2 = ab.squaredNorm();
  const Eigen::Vector2d corners[4] = {lo, {hi.x(), lo.y()}, hi, {lo.x(), hi.y()}};
  for (const auto& c : corners) {
    if (l2 > 0) {
      const double t = std::clamp((c - a).dot(ab) / l2, 0.0, 1.0);
      best = std::min(best, point_rect(a + t * ab));
    }
  }
  // Segment crossing the rectangle: sample densely (rectangles are ≥ 0.2 m, steps 0.05 m).
  const int steps = std::max(1, static_cast<int>(std::ceil(std::sqrt(l2) / 0.05)));
  for (int i = 0; i <= steps; ++i) best = std::min(best, point_rect(a + (static_cast<double>(i) / steps) * ab));
  return best;
}

double route_rect_distance(const std::vector<Eigen::Vector2d>& route, const Eigen::Vector2d& lo,
                           const Eigen::Vector2d& hi) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < route.size(); ++i)
    best = std::min(best, segment_rect_distance(route[i], route[i + 1], lo, hi));
  return best;
}

Status check_range(const char* what, double v, double lo, double hi, const char* unit) {
  if (!(v >= lo && v <= hi)) return InvalidArgument(what, " = ", v, " ", unit, " is outside [", lo, ", ", hi, "]");
  return Status::Ok();
}

void add_gap_parameters(World& w, const GapOptions& g) {
  w.parameters.emplace_back("gap_width_min", num(g.width_min_m));
  w.parameters.emplace_back("gap_width_max", num(g.width_max_m));
  w.parameters.emplace_back("gap_length_min", num(g.length_min_m));
  w.parameters.emplace_back("gap_length_max", num(g.length_max_m));
  w.parameters.emplace_back("gap_tilt_max_deg", num(g.tilt_max_deg));
  w.parameters.emplace_back("gap_margin", num(g.margin_m));
}

}  // namespace

// ------------------------------------------------------------------ Gap

Eigen::Vector3d Gap::long_axis() const {
  Eigen::Vector3d h = Eigen::Vector3d::UnitZ().cross(normal);
  if (h.norm() < 1e-9) h = Eigen::Vector3d::UnitY();
  h.normalize();
  const Eigen::Vector3d up = normal.cross(h).normalized();
  return std::cos(tilt_rad) * h + std::sin(tilt_rad) * up;
}
Eigen::Vector3d Gap::short_axis() const { return normal.normalized().cross(long_axis()).normalized(); }

// ------------------------------------------------------------------ options

// Each options struct's bounds are its fields(); validate() adds what ties fields together.

Status GapOptions::validate(const VehicleConfig& v) const {
  TN_RETURN_IF_ERROR(fields::check(*this, "gap"));
  if (!(width_min_m <= width_max_m))
    return InvalidArgument("gap width range [", width_min_m, ", ", width_max_m, "] m is empty or not positive");
  if (!(length_min_m <= length_max_m))
    return InvalidArgument("gap length range [", length_min_m, ", ", length_max_m, "] m is empty");
  if (!(width_max_m < 2 * v.radius_m))
    return InvalidArgument("gap width_max = ", width_max_m, " m must be < 2r = ", 2 * v.radius_m,
                           " m (a sphere of radius r must not pass)");
  if (!(width_min_m > 2 * v.half_height_m))
    return InvalidArgument("gap width_min = ", width_min_m, " m must be > 2h = ", 2 * v.half_height_m,
                           " m (the tilted body must fit)");
  if (!(length_min_m >= 2 * v.radius_m + 0.2 - 1e-12))
    return InvalidArgument("gap length_min = ", length_min_m, " m must be >= 2r + 0.2 = ", 2 * v.radius_m + 0.2, " m");
  if (!(length_min_m >= width_max_m))
    return InvalidArgument("gap length_min = ", length_min_m, " m must be >= width_max = ", width_max_m, " m");
  return Status::Ok();
}

Status MazeOptions::validate(const VehicleConfig& v) const {
  TN_RETURN_IF_ERROR(fields::check(*this, "maze"));
  TN_RETURN_IF_ERROR(check_range("maze goal_after_max", goal_after_max_m, goal_after_min_m, 10, "m"));
  if (!(pillar_size_min_m <= pillar_size_max_m))
    return InvalidArgument("maze pillar size range [", pillar_size_min_m, ", ", pillar_size_max_m, "] m is invalid");
  return gap.validate(v);
}

Status ForestOptions::validate(const VehicleConfig& v) const {
  TN_RETURN_IF_ERROR(fields::check(*this, "forest"));
  if (!(pillar_size_min_m <= pillar_size_max_m))
    return InvalidArgument("forest pillar size range [", pillar_size_min_m, ", ", pillar_size_max_m, "] m is invalid");
  const double spacing = (length_m - 2 * end_margin_m) / (walls + 1);
  if (!(spacing - 2 * wall_jitter_m >= 2 * approach_m + 1.0))
    return InvalidArgument("forest: walls ", spacing, " m apart with jitter ", wall_jitter_m, " m and approach ",
                           approach_m, " m do not fit; fewer walls, less jitter or a longer course");
  return gap.validate(v);
}

// ------------------------------------------------------------------ walls

Expected<TriangleMesh> make_wall_with_gap(double x, double thickness, const Eigen::Vector2d& yz_min,
                                          const Eigen::Vector2d& yz_max, const Eigen::Vector2d& gap_center_yz,
                                          double length, double width, double tilt_rad) {
  if (!(thickness > 0) || !(length > 0) || !(width > 0) || !std::isfinite(x) || !std::isfinite(tilt_rad) ||
      !yz_min.allFinite() || !yz_max.allFinite() || !gap_center_yz.allFinite())
    return InvalidArgument("wall with gap: non-positive or non-finite parameters");
  std::array<V2, 8> p;
  p[0] = yz_min;
  p[1] = V2(yz_max.x(), yz_min.y());
  p[2] = yz_max;
  p[3] = V2(yz_min.x(), yz_max.y());
  const V2 ax(std::cos(tilt_rad), std::sin(tilt_rad)), ay(-std::sin(tilt_rad), std::cos(tilt_rad));
  const double hl = 0.5 * length, hw = 0.5 * width;
  p[4] = gap_center_yz + hl * ax - hw * ay;
  p[5] = gap_center_yz + hl * ax + hw * ay;
  p[6] = gap_center_yz - hl * ax + hw * ay;
  p[7] = gap_center_yz - hl * ax - hw * ay;
  for (int i = 4; i < 8; ++i) {
    if (!((p[i].array() > yz_min.array()).all() && (p[i].array() < yz_max.array()).all()))
      return InvalidArgument("wall with gap: the gap corner (", p[i].x(), ", ", p[i].y(),
                             ") is not strictly inside the wall");
  }
  auto tris = triangulate_holed_quad(p);
  if (!tris) return tris.status();
  TriangleMesh m;
  const double xf = x - 0.5 * thickness, xb = x + 0.5 * thickness;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(xf, p[i].x(), p[i].y());
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(xb, p[i].x(), p[i].y());
  for (const auto& t : *tris) {
    m.triangles.emplace_back(t[0], t[2], t[1]);              // front face, normal −x
    m.triangles.emplace_back(8 + t[0], 8 + t[1], 8 + t[2]);  // back face, normal +x
  }
  for (int i = 0; i < 4; ++i) {
    const int j = (i + 1) % 4;
    // Hole inner faces: normal into the hole (left of the CCW hole edge).
    const V2 e = p[4 + j] - p[4 + i];
    add_quad(m, 4 + i, 4 + j, 12 + j, 12 + i, Eigen::Vector3d(0, -e.y(), e.x()));
    // Rim faces: normal out of the wall (right of the CCW outer edge).
    const V2 f = p[j] - p[i];
    add_quad(m, i, j, 8 + j, 8 + i, Eigen::Vector3d(0, f.y(), -f.x()));
  }
  return m;
}

// ------------------------------------------------------------------ maze

Expected<World> make_maze(std::uint64_t seed, const MazeOptions& o) {
  TN_RETURN_IF_ERROR(o.validate());
  Rng rng(seed);
  World w;
  w.kind = "maze";
  w.seed = seed;
  const double x_first = o.end_margin_m + o.start_before_m;
  const double x_last = x_first + (o.walls - 1) * o.wall_spacing_m;
  const double hw = o.half_width_m, H = o.height_m;
  for (int i = 0; i < o.walls; ++i) {
    auto gap = sample_gap(rng, o.gap, x_first + i * o.wall_spacing_m, o.wall_thickness_m, -hw, hw, 0, H);
    if (!gap) return gap.status().with_context(str("maze wall ", i));
    w.gaps.push_back(*gap);
  }
  const double goal_after = rng.uniform(o.goal_after_min_m, o.goal_after_max_m);
  w.start = Eigen::Vector3d(o.end_margin_m, 0, 0.5 * H);
  w.goal = Eigen::Vector3d(x_last + goal_after, 0, 0.5 * H);
  if (o.end_offset_m > 0) {
    // Start and goal anywhere in the cross-section (within end_offset of its centre line, at least
    // 0.6 m from its faces): off the gaps' axes. Drawn only then, so other worlds stay as they were.
    const double ay = std::max(0.0, std::min(o.end_offset_m, hw - 0.6));
    const double az = std::max(0.0, std::min(o.end_offset_m, 0.5 * H - 0.6));
    for (Eigen::Vector3d* e : {&w.start, &w.goal}) {
      e->y() = rng.uniform(-ay, ay);
      e->z() = 0.5 * H + rng.uniform(-az, az);
    }
  }
  w.bounds = Aabb{Eigen::Vector3d(0, -hw, 0), Eigen::Vector3d(w.goal.x() + o.end_margin_m, hw, H)};
  w.mesh = make_room(w.bounds, o.face_max_edge_m);
  for (const Gap& g : w.gaps) {
    auto wall = make_wall_with_gap(g.center.x(), g.thickness, Eigen::Vector2d(-hw, 0), Eigen::Vector2d(hw, H),
                                   g.center.tail<2>(), g.length, g.width, g.tilt_rad);
    if (!wall) return wall.status();
    w.mesh.append(*wall);
  }
  // Optional pillars between consecutive walls, off the straight route through the gaps.
  if (o.pillars_per_bay > 0 && o.walls > 1) {
    std::vector<Eigen::Vector2d> route{w.start.head<2>()};
    const double approach = std::min(1.0, 0.3 * o.wall_spacing_m);
    for (const Gap& g : w.gaps) {
      route.emplace_back(g.center.x() - approach, g.center.y());
      route.emplace_back(g.center.x() + approach, g.center.y());
    }
    route.push_back(w.goal.head<2>());
    for (int bay = 0; bay + 1 < o.walls; ++bay) {
      const double xa = w.gaps[bay].center.x() + approach, xb = w.gaps[bay + 1].center.x() - approach;
      int placed = 0;
      for (int attempt = 0; attempt < 60 && placed < o.pillars_per_bay; ++attempt) {
        const double s = rng.uniform(o.pillar_size_min_m, o.pillar_size_max_m);
        const double cx = rng.uniform(xa + 0.5 * s, xb - 0.5 * s);
        const double cy = rng.uniform(-hw + 0.5 * s, hw - 0.5 * s);
        const Eigen::Vector2d lo(cx - 0.5 * s, cy - 0.5 * s), hi(cx + 0.5 * s, cy + 0.5 * s);
        if (!(xb - xa > s) || route_rect_distance(route, lo, hi) < o.route_clearance_m) continue;
        const Aabb box{Eigen::Vector3d(lo.x(), lo.y(), 0), Eigen::Vector3d(hi.x(), hi.y(), H)};
        bool overlaps = false;
        for (const Aabb& q : w.pillars) overlaps = overlaps || box.expanded(0.3).intersects(q);
        if (overlaps) continue;
        w.pillars.push_back(box);
        ++placed;
      }
    }
    for (const Aabb& q : w.pillars) w.mesh.append(make_box(q, o.face_max_edge_m));
  }
  w.parameters = {{"walls", std::to_string(o.walls)},
                  {"wall_spacing", num(o.wall_spacing_m)},
                  {"wall_thickness", num(o.wall_thickness_m)},
                  {"half_width", num(o.half_width_m)},
                  {"height", num(o.height_m)},
                  {"start_before", num(o.start_before_m)},
                  {"goal_after", num(goal_after)},
                  {"end_margin", num(o.end_margin_m)},
                  {"end_offset", num(o.end_offset_m)},
                  {"pillars_per_bay", std::to_string(o.pillars_per_bay)},
                  {"pillars", std::to_string(w.pillars.size())}};
  add_gap_parameters(w, o.gap);
  return w;
}

// ------------------------------------------------------------------ forest

Expected<World> make_forest(std::uint64_t seed, const ForestOptions& o) {
  TN_RETURN_IF_ERROR(o.validate());
  Rng rng(seed);
  World w;
  w.kind = "forest";
  w.seed = seed;
  const double hw = o.half_width_m, H = o.height_m, L = o.length_m;
  w.start = Eigen::Vector3d(o.end_margin_m, 0, 0.5 * H);
  w.goal = Eigen::Vector3d(L - o.end_margin_m, 0, 0.5 * H);
  w.bounds = Aabb{Eigen::Vector3d(0, -hw, 0), Eigen::Vector3d(L, hw, H)};
  const double spacing = (L - 2 * o.end_margin_m) / (o.walls + 1);
  for (int i = 0; i < o.walls; ++i) {
    const double x = o.end_margin_m + spacing * (i + 1) + rng.uniform(-o.wall_jitter_m, o.wall_jitter_m);
    auto gap = sample_gap(rng, o.gap, x, o.wall_thickness_m, -hw, hw, 0, H);
    if (!gap) return gap.status().with_context(str("forest wall ", i));
    w.gaps.push_back(*gap);
  }
  // The guaranteed free route (xy): start, then straight through each gap along its normal.
  std::vector<Eigen::Vector2d> route{w.start.head<2>()};
  for (const Gap& g : w.gaps) {
    route.emplace_back(g.center.x() - o.approach_m, g.center.y());
    route.emplace_back(g.center.x() + o.approach_m, g.center.y());
  }
  route.push_back(w.goal.head<2>());
  for (int attempt = 0; attempt < 40 * o.pillars && static_cast<int>(w.pillars.size()) < o.pillars; ++attempt) {
    const double sx = rng.uniform(o.pillar_size_min_m, o.pillar_size_max_m);
    const double sy = rng.uniform(o.pillar_size_min_m, o.pillar_size_max_m);
    const double cx = rng.uniform(0.5 * sx, L - 0.5 * sx);
    const double cy = rng.uniform(-hw + 0.5 * sy, hw - 0.5 * sy);
    const Eigen::Vector2d lo(cx - 0.5 * sx, cy - 0.5 * sy), hi(cx + 0.5 * sx, cy + 0.5 * sy);
    bool ok = true;
    for (const Gap& g : w.gaps) ok = ok && std::fabs(cx - g.center.x()) >= o.wall_clearance_m + 0.5 * sx;
    if (!ok) continue;
    const Aabb box{Eigen::Vector3d(lo.x(), lo.y(), 0), Eigen::Vector3d(hi.x(), hi.y(), H)};
    for (const Aabb& q : w.pillars) ok = ok && !box.expanded(0.5).intersects(q);
    if (!ok) continue;
    if (route_rect_distance(route, lo, hi) < o.route_clearance_m) continue;
    w.pillars.push_back(box);
  }
  w.mesh = make_room(w.bounds, o.face_max_edge_m, /*closed_x=*/true, /*ceiling=*/false);
  for (const Gap& g : w.gaps) {
    auto wall = make_wall_with_gap(g.center.x(), g.thickness, Eigen::Vector2d(-hw, 0), Eigen::Vector2d(hw, H),
                                   g.center.tail<2>(), g.length, g.width, g.tilt_rad);
    if (!wall) return wall.status();
    w.mesh.append(*wall);
  }
  for (const Aabb& q : w.pillars) w.mesh.append(make_box(q, o.face_max_edge_m));
  double route_len = 0;
  for (std::size_t i = 0; i + 1 < route.size(); ++i) route_len += (route[i + 1] - route[i]).norm();
  w.parameters = {{"length", num(L)},
                  {"half_width", num(hw)},
                  {"height", num(H)},
                  {"ceiling", "none  # the bounds' top acts as the ceiling"},
                  {"walls", std::to_string(o.walls)},
                  {"wall_thickness", num(o.wall_thickness_m)},
                  {"pillars_requested", std::to_string(o.pillars)},
                  {"pillars", std::to_string(w.pillars.size())},
                  {"pillar_size_min", num(o.pillar_size_min_m)},
                  {"pillar_size_max", num(o.pillar_size_max_m)},
                  {"route_clearance", num(o.route_clearance_m)},
                  {"route_length", num(route_len)}};
  add_gap_parameters(w, o.gap);
  return w;
}

// ------------------------------------------------------------------ office

Expected<World> make_office(const std::string& stl_path) {
  std::string path = stl_path;
  if (path.empty()) path = find_repo_file("data/worlds/office/office.stl");
  if (path.empty())
    return Error(ErrorCode::kNotFound,
                 "data/worlds/office/office.stl not found from the working directory or the "
                 "executable's directory");
  auto mesh = load_stl(path);
  if (!mesh) return mesh.status();
  World w;
  w.kind = "office";
  w.seed = 0;
  w.mesh = std::move(*mesh);
  w.bounds = w.mesh.bounds();
  w.start = Eigen::Vector3d(8.0, 13.0, 1.3);
  w.goal = Eigen::Vector3d(28.5, 14.0, 1.3);
  w.parameters = {{"source", "\"sikang/mpl_ros mpl_test_node/maps/office/office.stl (Apache-2.0)\""}};
  return w;
}

// ------------------------------------------------------------------ files

Status write_world(const World& world, const std::string& out_prefix, double cloud_spacing_m) {
  namespace fs = std::filesystem;
  if (out_prefix.empty()) return InvalidArgument("write_world: empty output prefix");
  if (!(cloud_spacing_m > 0) || !std::isfinite(cloud_spacing_m))
    return InvalidArgument("write_world: cloud spacing ", cloud_spacing_m, " m must be > 0");
  const fs::path prefix(out_prefix);
  std::error_code ec;
  if (prefix.has_parent_path() && !fs::exists(prefix.parent_path(), ec)) {
    fs::create_directories(prefix.parent_path(), ec);
    if (ec) return Error(ErrorCode::kIo, prefix.parent_path().string(), ": cannot create directory: ", ec.message());
  }
  const std::string stl = out_prefix + ".stl", pcd = out_prefix + ".pcd", yaml = out_prefix + ".yaml";
  TN_RETURN_IF_ERROR(save_stl(stl, world.mesh));
  const PointCloud cloud = sample_surface(world.mesh, cloud_spacing_m);
  TN_RETURN_IF_ERROR(save_pcd(pcd, cloud, /*binary=*/true));

  std::string y;
  y += "# threadneedle world, written by tn::map::write_world. Units: metres, ENU world frame.\n";
  y += "kind: " + world.kind + "\n";
  y += "seed: " + std::to_string(world.seed) + "\n";
  y += "mesh: " + prefix.filename().string() + ".stl   # exact geometry (binary STL), next to this file\n";
  y += "cloud: " + prefix.filename().string() + ".pcd  # surface samples (binary PCD), next to this file\n";
  y += "cloud_spacing: " + num(cloud_spacing_m) + "   # [m]\n";
  y += "covering_radius: " + num(surface_sampling_covering_radius(cloud_spacing_m)) +
       "   # [m] every mesh point is within this of a cloud point\n";
  y += "triangles: " + std::to_string(world.mesh.num_triangles()) + "\n";
  y += "points: " + std::to_string(cloud.size()) + "\n";
  y += "start: " + vec(world.start) + "\n";
  y += "goal: " + vec(world.goal) + "\n";
  y += "bounds:\n  min: " + vec(world.bounds.min) + "\n  max: " + vec(world.bounds.max) + "\n";
  y += "parameters:\n";
  if (world.parameters.empty()) y.resize(y.size() - 1), y += " {}\n";
  for (const auto& [k, v] : world.parameters) y += "  " + k + ": " + v + "\n";
  y += "gaps:";
  if (world.gaps.empty()) y += " []";
  y += "\n";
  for (const Gap& g : world.gaps) {
    y += "  - center: " + vec(g.center) + "\n";
    y += "    normal: " + vec(g.normal) + "\n";
    y += "    width: " + num(g.width) + "\n";
    y += "    length: " + num(g.length) + "\n";
    y += "    tilt_deg: " + num(g.tilt_rad / kDeg) + "\n";
    y += "    thickness: " + num(g.thickness) + "\n";
  }
  return detail::write_whole_file(yaml, y);
}

Expected<WorldInfo> load_world_info(const std::string& yaml_path) {
  auto root = ConfigNode::load_file(yaml_path);
  if (!root) return root.status();
  const ConfigNode& c = *root;
  WorldInfo info;
  TN_RETURN_IF_ERROR(c.get("kind", info.kind));
  if (info.kind.empty()) return InvalidArgument(yaml_path, ": missing 'kind' (not a world file?)");
  std::string seed;
  TN_RETURN_IF_ERROR(c.get("seed", seed));
  if (!seed.empty()) {
    char* end = nullptr;
    info.seed = std::strtoull(seed.c_str(), &end, 10);
    if (!end || *end != '\0') return InvalidArgument(c.where("seed"), ": seed = ", seed, " is not an integer");
  }
  std::string mesh, cloud;
  TN_RETURN_IF_ERROR(c.get("mesh", mesh));
  TN_RETURN_IF_ERROR(c.get("cloud", cloud));
  const auto dir = std::filesystem::path(yaml_path).parent_path();
  if (!mesh.empty()) info.mesh_path = (dir / mesh).string();
  if (!cloud.empty()) info.cloud_path = (dir / cloud).string();
  TN_RETURN_IF_ERROR(c.get("cloud_spacing", info.cloud_spacing_m, Range::OpenClosed(0, 10), "m"));
  if (!c.has("start") || !c.has("goal") || !c.has("bounds.min") || !c.has("bounds.max"))
    return InvalidArgument(yaml_path, ": a world file needs start, goal, bounds.min and bounds.max");
  TN_RETURN_IF_ERROR(c.get("start", info.start, Range::Any(), "m"));
  TN_RETURN_IF_ERROR(c.get("goal", info.goal, Range::Any(), "m"));
  TN_RETURN_IF_ERROR(c.get("bounds.min", info.bounds.min, Range::Any(), "m"));
  TN_RETURN_IF_ERROR(c.get("bounds.max", info.bounds.max, Range::Any(), "m"));
  auto gaps = c.sequence("gaps");
  if (!gaps) return gaps.status();
  for (const ConfigNode& g : *gaps) {
    Gap gap;
    double tilt_deg = 0;
    TN_RETURN_IF_ERROR(g.get("center", gap.center, Range::Any(), "m"));
    TN_RETURN_IF_ERROR(g.get("normal", gap.normal, Range::Closed(-1, 1), ""));
    TN_RETURN_IF_ERROR(g.get("width", gap.width, Range::OpenClosed(0, 100), "m"));
    TN_RETURN_IF_ERROR(g.get("length", gap.length, Range::OpenClosed(0, 100), "m"));
    TN_RETURN_IF_ERROR(g.get("tilt_deg", tilt_deg, Range::Closed(-90, 90), "deg"));
    TN_RETURN_IF_ERROR(g.get("thickness", gap.thickness, Range::Closed(0, 100), "m"));
    gap.tilt_rad = tilt_deg * kDeg;
    info.gaps.push_back(gap);
  }
  return info;
}

}  // namespace tn::map
