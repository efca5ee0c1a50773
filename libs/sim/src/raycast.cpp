#include "tn/sim/raycast.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

namespace tn::sim {

namespace {

constexpr int kStackSize = 128;
constexpr int kSahDepthLimit = 64;  // beyond this depth the builder splits at the median (depth ≤ 64 + log2 n)

// The one Möller–Trumbore kernel, shared by the BVH and the brute-force reference so that both give
// bit-identical distances. Two-sided; t in (0, t_max].
inline bool mt_hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& v0,
                   const Eigen::Vector3d& e1, const Eigen::Vector3d& e2, double t_max, double& t_out) {
  const Eigen::Vector3d pv = d.cross(e2);
  const double det = e1.dot(pv);
  if (det == 0.0) return false;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = o - v0;
  const double u = s.dot(pv) * inv;
  if (!(u >= 0.0 && u <= 1.0)) return false;
  const Eigen::Vector3d qv = s.cross(e1);
  const double v = d.dot(qv) * inv;
  if (!(v >= 0.0 && u + v <= 1.0)) return false;
  const double t = e2.dot(qv) * inv;
  if (!(t > 0.0 && t <= t_max)) return false;
  t_out = t;
  return true;
}

inline Eigen::Vector3d closest_on_segment(const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  if (l2 <= 0.0) return a;
  const double t = std::clamp((q - a).dot(ab) / l2, 0.0, 1.0);
  return a + t * ab;
}

// Closest point of the mapped triangle to the origin and its squared norm.
inline double mapped_triangle_dist2(const Eigen::Matrix3d& M, const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c, Eigen::Vector3d& y_closest) {
  const Eigen::Vector3d ya = M * (a - p), yb = M * (b - p), yc = M * (c - p);
  y_closest = closest_point_on_triangle(Eigen::Vector3d::Zero(), ya, yb, yc);
  return y_closest.squaredNorm();
}

struct Prim {
  Eigen::Vector3d lo, hi, centroid;
  std::uint32_t id;
};

double half_area(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const Eigen::Vector3d e = (hi - lo).cwiseMax(0.0);
  return e.x() * e.y() + e.y() * e.z() + e.z() * e.x();
}

struct Bin {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  std::uint32_t n = 0;
};

class Builder {
 public:
  Builder(std::vector<Prim>& prims, std::vector<MeshBvh::Node>& nodes, const BvhOptions& o)
      : prims_(prims), nodes_(nodes), opt_(o) {}

  int build(std::uint32_t begin, std::uint32_t end, int depth) {
    const std::uint32_t index = static_cast<std::uint32_t>(nodes_.size());
    nodes_.emplace_back();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo, clo = lo, chi = -lo;
    for (std::uint32_t i = begin; i < end; ++i) {
      lo = lo.cwiseMin(prims_[i].lo);
      hi = hi.cwiseMax(prims_[i].hi);
      clo = clo.cwiseMin(prims_[i].centroid);
      chi = chi.cwiseMax(prims_[i].centroid);
    }
    // Pad the box so that hit points computed with rounding never fall just outside it.
    const Eigen::Vector3d pad = (1e-7 + 1e-12 * lo.cwiseAbs().cwiseMax(hi.cwiseAbs()).array()).matrix();
    for (int k = 0; k < 3; ++k) {
      nodes_[index].lo[k] = lo[k] - pad[k];
      nodes_[index].hi[k] = hi[k] + pad[k];
    }
    const std::uint32_t n = end - begin;
    if (n <= static_cast<std::uint32_t>(opt_.max_leaf_triangles)) {
      make_leaf(index, begin, n);
      return depth;
    }
    std::uint32_t mid = begin;
    if (depth < kSahDepthLimit) mid = sah_split(begin, end, clo, chi);
    if (mid == begin || mid == end) {
      // Median split on the widest centroid axis.
      int axis = 0;
      (chi - clo).maxCoeff(&axis);
      mid = begin + n / 2;
      std::nth_element(prims_.begin() + begin, prims_.begin() + mid, prims_.begin() + end,
                       [axis](const Prim& a, const Prim& b) { return a.centroid[axis] < b.centroid[axis]; });
    }
    const int dl = build(begin, mid, depth + 1);
    nodes_[index].right_or_first = static_cast<std::uint32_t>(nodes_.size());
    nodes_[index].count = 0;
    const int dr = build(mid, end, depth + 1);
    return std::max(dl, dr);
  }

 private:
  void make_leaf(std::uint32_t index, std::uint32_t first, std::uint32_t n) {
    nodes_[index].right_or_first = first;
    nodes_[index].count = n;
  }

  // Binned SAH (after Wald 2007): returns the partition point, or begin when no split helps.
  std::uint32_t sah_split(std::uint32_t begin, std::uint32_t end, const Eigen::Vector3d& clo,
                          const Eigen::Vector3d& chi) {
    const int nb = opt_.sah_bins;
    double best_cost = std::numeric_limits<double>::infinity();
    int best_axis = -1, best_bin = -1;
    std::vector<Bin>& bins = bins_;
    std::vector<double>& right_cost = right_cost_;
    bins.resize(nb);
    right_cost.resize(nb);
    for (int axis = 0; axis < 3; ++axis) {
      const double extent = chi[axis] - clo[axis];
      if (!(extent > 0)) continue;
      std::fill(bins.begin(), bins.end(), Bin{});
      const double scale = nb / extent;
      for (std::uint32_t i = begin; i < end; ++i) {
        const int b = std::min(nb - 1, static_cast<int>((prims_[i].centroid[axis] - clo[axis]) * scale));
        bins[b].n++;
        bins[b].lo = bins[b].lo.cwiseMin(prims_[i].lo);
        bins[b].hi = bins[b].hi.cwiseMax(prims_[i].hi);
      }
      // Sweep from the right: cost of bins [b, nb).
      Bin acc;
      for (int b = nb - 1; b > 0; --b) {
        acc.n += bins[b].n;
        acc.lo = acc.lo.cwiseMin(bins[b].lo);
        acc.hi = acc.hi.cwiseMax(bins[b].hi);
        right_cost[b] = acc.n ? acc.n * half_area(acc.lo, acc.hi) : 0.0;
      }
      Bin left;
      for (int b = 0; b < nb - 1; ++b) {
        left.n += bins[b].n;
        left.lo = left.lo.cwiseMin(bins[b].lo);
        left.hi = left.hi.cwiseMax(bins[b].hi);
        if (left.n == 0 || left.n == end - begin) continue;
        const double cost = left.n * half_area(left.lo, left.hi) + right_cost[b + 1];
        if (cost < best_cost) {
          best_cost = cost;
          best_axis = axis;
          best_bin = b;
        }
      }
    }
    if (best_axis < 0) return begin;
    const double scale = nb / (chi[best_axis] - clo[best_axis]);
    const double c0 = clo[best_axis];
    auto it = std::partition(prims_.begin() + begin, prims_.begin() + end, [&](const Prim& p) {
      return std::min(nb - 1, static_cast<int>((p.centroid[best_axis] - c0) * scale)) <= best_bin;
    });
    return static_cast<std::uint32_t>(it - prims_.begin());
  }

  std::vector<Prim>& prims_;
  std::vector<MeshBvh::Node>& nodes_;
  BvhOptions opt_;
  std::vector<Bin> bins_;
  std::vector<double> right_cost_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// Reference kernels

std::optional<double> ray_triangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                                   const Eigen::Vector3d& b, const Eigen::Vector3d& c, double t_max) {
  double t;
  if (mt_hit(o, d, a, b - a, c - a, t_max, t)) return t;
  return std::nullopt;
}

Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& q, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c) {
  // Classify q against the Voronoi regions of the vertices, edges and face.
  const Eigen::Vector3d ab = b - a, ac = c - a, aq = q - a;
  const double d1 = ab.dot(aq), d2 = ac.dot(aq);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bq = q - b;
  const double d3 = ab.dot(bq), d4 = ac.dot(bq);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cq = q - c;
  const double d5 = ab.dot(cq), d6 = ac.dot(cq);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double sum = va + vb + vc;
  if (!(sum > 0) || !std::isfinite(sum)) {
    // Degenerate (collinear) triangle: the closest of its three edges.
    const Eigen::Vector3d p1 = closest_on_segment(q, a, b), p2 = closest_on_segment(q, b, c),
                          p3 = closest_on_segment(q, c, a);
    const double s1 = (p1 - q).squaredNorm(), s2 = (p2 - q).squaredNorm(), s3 = (p3 - q).squaredNorm();
    return s1 <= s2 ? (s1 <= s3 ? p1 : p3) : (s2 <= s3 ? p2 : p3);
  }
  const double v = vb / sum, w = vc / sum;
  return a + v * ab + w * ac;
}

Eigen::Vector3d ellipsoid_half_extents(const Eigen::Matrix3d& R, const Eigen::Vector3d& semi_axes) {
  // Support of R·diag(a) along world axis i: ‖row_i(R)·diag(a)‖.
  return (R * semi_axes.asDiagonal()).rowwise().norm();
}

std::optional<RayHit> raycast_brute_force(const map::TriangleMesh& mesh, const Eigen::Vector3d& origin,
                                          const Eigen::Vector3d& dir, double max_range) {
  const double n = dir.norm();
  if (!(n > 0) || !std::isfinite(n) || !origin.allFinite()) return std::nullopt;
  const Eigen::Vector3d d = dir / n;
  double best = max_range;
  std::int64_t best_t = -1;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3d& a = mesh.corner(t, 0);
    double dist;
    if (mt_hit(origin, d, a, mesh.corner(t, 1) - a, mesh.corner(t, 2) - a, best, dist) && (best_t < 0 || dist < best)) {
      best = dist;
      best_t = static_cast<std::int64_t>(t);
    }
  }
  if (best_t < 0) return std::nullopt;
  RayHit h;
  h.distance = best;
  h.point = origin + best * d;
  h.triangle = static_cast<std::uint32_t>(best_t);
  const auto t = static_cast<std::size_t>(best_t);
  h.normal = (mesh.corner(t, 1) - mesh.corner(t, 0)).cross(mesh.corner(t, 2) - mesh.corner(t, 0)).normalized();
  return h;
}

namespace {

void finish_contact(EllipsoidContact& r, const Eigen::Matrix3d& R, const Eigen::Vector3d& semi_axes,
                    const Eigen::Vector3d& p, double best2, const Eigen::Vector3d& y_best) {
  if (r.triangle < 0) return;
  r.scale = std::sqrt(best2);
  r.contact = r.scale <= 1.0;
  r.closest_point = p + R * semi_axes.cwiseProduct(y_best);
  if (r.scale > 0) {
    const Eigen::Vector3d u = y_best / r.scale;
    r.radial_gap_m = (r.scale - 1.0) * semi_axes.cwiseProduct(u).norm();
  } else {
    r.radial_gap_m = -semi_axes.minCoeff();  // the centre lies on the mesh: direction undefined
  }
}

}  // namespace

EllipsoidContact ellipsoid_contact_brute_force(const map::TriangleMesh& mesh, const Eigen::Vector3d& p,
                                               const Eigen::Matrix3d& R, const Eigen::Vector3d& semi_axes) {
  EllipsoidContact r;
  const Eigen::Matrix3d M = semi_axes.cwiseInverse().asDiagonal() * R.transpose();
  double best2 = std::numeric_limits<double>::infinity();
  Eigen::Vector3d y_best = Eigen::Vector3d::Zero(), y;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const double d2 = mapped_triangle_dist2(M, p, mesh.corner(t, 0), mesh.corner(t, 1), mesh.corner(t, 2), y);
    if (d2 < best2) {
      best2 = d2;
      y_best = y;
      r.triangle = static_cast<std::int64_t>(t);
    }
  }
  finish_contact(r, R, semi_axes, p, best2, y_best);
  return r;
}

// ---------------------------------------------------------------------------------------------
// MeshBvh

Expected<MeshBvh> MeshBvh::build(const map::TriangleMesh& mesh, const BvhOptions& options) {
  TN_RETURN_IF_ERROR(mesh.validate().with_context("MeshBvh::build"));
  if (options.max_leaf_triangles < 1 || options.max_leaf_triangles > 64)
    return InvalidArgument("bvh.max_leaf_triangles = ", options.max_leaf_triangles, " is outside [1, 64]");
  if (options.sah_bins < 2 || options.sah_bins > 64)
    return InvalidArgument("bvh.sah_bins = ", options.sah_bins, " is outside [2, 64]");
  if (mesh.triangles.size() >= (1ULL << 31)) return InvalidArgument("MeshBvh::build: too many triangles");
  MeshBvh bvh;
  const std::size_t n = mesh.triangles.size();
  if (n == 0) return bvh;
  std::vector<Prim> prims(n);
  for (std::size_t t = 0; t < n; ++t) {
    const Eigen::Vector3d &a = mesh.corner(t, 0), &b = mesh.corner(t, 1), &c = mesh.corner(t, 2);
    prims[t].lo = a.cwiseMin(b).cwiseMin(c);
    prims[t].hi = a.cwiseMax(b).cwiseMax(c);
    prims[t].centroid = 0.5 * (prims[t].lo + prims[t].hi);
    prims[t].id = static_cast<std::uint32_t>(t);
  }
  bvh.nodes_.reserve(2 * n);
  Builder builder(prims, bvh.nodes_, options);
  bvh.depth_ = builder.build(0, static_cast<std::uint32_t>(n), 1);
  bvh.tris_.resize(n);
  bvh.verts_.resize(n);
  bvh.tri_ids_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t t = prims[i].id;
    const Eigen::Vector3d &a = mesh.corner(t, 0), &b = mesh.corner(t, 1), &c = mesh.corner(t, 2);
    bvh.tris_[i] = Tri{a, b - a, c - a};
    bvh.verts_[i] = {a, b, c};
    bvh.tri_ids_[i] = prims[i].id;
  }
  return bvh;
}

map::Aabb MeshBvh::bounds() const {
  map::Aabb b;
  if (nodes_.empty()) return b;
  b.min = Eigen::Vector3d(nodes_[0].lo[0], nodes_[0].lo[1], nodes_[0].lo[2]);
  b.max = Eigen::Vector3d(nodes_[0].hi[0], nodes_[0].hi[1], nodes_[0].hi[2]);
  return b;
}

namespace {

// Slab test (after Kay & Kajiya); NaNs from 0·∞ drop out of the min/max by argument order.
inline double box_entry(const MeshBvh::Node& n, const double o[3], const double inv[3], double t_max) {
  double t0 = 0.0, t1 = t_max;
  for (int k = 0; k < 3; ++k) {
    const double a = (n.lo[k] - o[k]) * inv[k];
    const double b = (n.hi[k] - o[k]) * inv[k];
    const double lo = a < b ? a : b;
    const double hi = a < b ? b : a;
    t0 = lo > t0 ? lo : t0;
    t1 = hi < t1 ? hi : t1;
  }
  return t0 <= t1 ? t0 : std::numeric_limits<double>::infinity();
}

}  // namespace

template <bool kAnyHit>
bool MeshBvh::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range, RayHit* hit) const {
  if (nodes_.empty() || !(max_range > 0)) return false;
  const double len = dir.norm();
  if (!(len > 0) || !std::isfinite(len) || !origin.allFinite()) return false;
  const Eigen::Vector3d d = dir / len;
  const double o[3] = {origin.x(), origin.y(), origin.z()};
  const double inv[3] = {1.0 / d.x(), 1.0 / d.y(), 1.0 / d.z()};
  double best = max_range;
  std::int64_t best_i = -1;
  struct Entry {
    std::uint32_t node;
    double t;
  };
  Entry stack[kStackSize];
  int sp = 0;
  const double t_root = box_entry(nodes_[0], o, inv, best);
  if (!(t_root <= best)) return false;
  std::uint32_t node = 0;
  for (;;) {
    const Node& n = nodes_[node];
    if (n.count) {
      for (std::uint32_t i = n.right_or_first, e = n.right_or_first + n.count; i < e; ++i) {
        const Tri& tr = tris_[i];
        double t;
        if (mt_hit(origin, d, tr.v0, tr.e1, tr.e2, best, t)) {
          if (kAnyHit) return true;
          // Ties: the lower mesh index wins, as in the brute-force reference.
          if (t < best || best_i < 0 || (t == best && tri_ids_[i] < tri_ids_[best_i])) {
            best = t;
            best_i = i;
          }
        }
      }
    } else {
      const std::uint32_t l = node + 1, r = n.right_or_first;
      const double tl = box_entry(nodes_[l], o, inv, best);
      const double tr = box_entry(nodes_[r], o, inv, best);
      const bool hl = tl <= best, hr = tr <= best;
      if (hl && hr) {
        if (tl <= tr) {
          stack[sp++] = {r, tr};
          node = l;
        } else {
          stack[sp++] = {l, tl};
          node = r;
        }
        continue;
      }
      if (hl) {
        node = l;
        continue;
      }
      if (hr) {
        node = r;
        continue;
      }
    }
    // Pop the next node still in front of the best hit.
    bool found = false;
    while (sp > 0) {
      const Entry e = stack[--sp];
      if (e.t <= best) {
        node = e.node;
        found = true;
        break;
      }
    }
    if (!found) break;
  }
  if (best_i < 0) return false;
  if (hit) {
    const Tri& tr = tris_[best_i];
    hit->distance = best;
    hit->point = origin + best * d;
    hit->triangle = tri_ids_[best_i];
    hit->normal = tr.e1.cross(tr.e2).normalized();
  }
  return true;
}

std::optional<RayHit> MeshBvh::raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                       double max_range) const {
  RayHit h;
  if (cast<false>(origin, dir, max_range, &h)) return h;
  return std::nullopt;
}

bool MeshBvh::occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range) const {
  return cast<true>(origin, dir, max_range, nullptr);
}

template <bool kAnyHit>
EllipsoidContact MeshBvh::ellipsoid_query(const Eigen::Vector3d& p, const Eigen::Matrix3d& R,
                                          const Eigen::Vector3d& semi_axes, double margin) const {
  EllipsoidContact r;
  if (nodes_.empty() || !p.allFinite() || !R.allFinite() || !(semi_axes.array() > 0).all()) return r;
  const Eigen::Vector3d h = ellipsoid_half_extents(R, semi_axes).array() + std::max(0.0, margin);
  const Eigen::Vector3d qlo = p - h, qhi = p + h;
  const Eigen::Matrix3d M = semi_axes.cwiseInverse().asDiagonal() * R.transpose();
  double best2 = std::numeric_limits<double>::infinity();
  Eigen::Vector3d y_best = Eigen::Vector3d::Zero(), y;
  std::uint32_t best_id = 0;
  std::uint32_t stack[kStackSize];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const Node& n = nodes_[stack[--sp]];
    if (n.lo[0] > qhi.x() || n.hi[0] < qlo.x() || n.lo[1] > qhi.y() || n.hi[1] < qlo.y() || n.lo[2] > qhi.z() ||
        n.hi[2] < qlo.z())
      continue;
    if (n.count) {
      for (std::uint32_t i = n.right_or_first, e = n.right_or_first + n.count; i < e; ++i) {
        const auto& v = verts_[i];
        const double d2 = mapped_triangle_dist2(M, p, v[0], v[1], v[2], y);
        if (d2 < best2 || (d2 == best2 && r.triangle >= 0 && tri_ids_[i] < best_id)) {
          best2 = d2;
          y_best = y;
          best_id = tri_ids_[i];
          r.triangle = best_id;
          if (kAnyHit && d2 <= 1.0) {
            finish_contact(r, R, semi_axes, p, best2, y_best);
            return r;
          }
        }
      }
    } else {
      const std::uint32_t self = static_cast<std::uint32_t>(&n - nodes_.data());
      stack[sp++] = n.right_or_first;
      stack[sp++] = self + 1;
    }
  }
  finish_contact(r, R, semi_axes, p, best2, y_best);
  return r;
}

EllipsoidContact MeshBvh::ellipsoid_contact(const Eigen::Vector3d& p, const Eigen::Matrix3d& R,
                                            const Eigen::Vector3d& semi_axes, double search_margin_m) const {
  return ellipsoid_query<false>(p, R, semi_axes, search_margin_m);
}

bool MeshBvh::ellipsoid_intersects(const Eigen::Vector3d& p, const Eigen::Matrix3d& R,
                                   const Eigen::Vector3d& semi_axes) const {
  return ellipsoid_query<true>(p, R, semi_axes, 0.0).contact;
}

}  // namespace tn::sim
