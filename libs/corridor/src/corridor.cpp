// RILS-style corridor generation: the idea (seed ellipsoid, then tangent half-spaces at the
// closest remaining obstacle points) is Liu et al., RA-L 2017; this implementation is our own.
#include "tn/corridor/corridor.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace tn::corridor {

namespace {
constexpr double kInsideEps = 1e-12;  // metric < 1 - eps counts as strictly inside the ellipsoid
constexpr double kOnSegment = 1e-9;   // [m]

// Frame for a segment direction d (unit): axis 1 = d, axis 2 horizontal, axis 3 = axis 1 × axis 2.
Eigen::Matrix3d segment_frame(const Eigen::Vector3d& d) {
  Eigen::Vector3d e2 = Eigen::Vector3d::UnitZ().cross(d);
  if (e2.norm() < 1e-6) {
    e2 = Eigen::Vector3d::UnitY();
  } else {
    e2.normalize();
  }
  Eigen::Matrix3d R;
  R.col(0) = d;
  R.col(1) = e2;
  R.col(2) = d.cross(e2);
  return R;
}
}  // namespace

Status CorridorOptions::validate() const { return fields::check(*this, "CorridorOptions"); }

Status CorridorOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(fields::load(*this, node));
  return validate();
}

Status CorridorBuilder::set_options(const CorridorOptions& options) {
  TN_RETURN_IF_ERROR(options.validate());
  opts_ = options;
  return Status::Ok();
}

void CorridorBuilder::gather(const map::PointIndex& obstacles, const Eigen::Matrix3d& Rb, const Eigen::Vector3d& c,
                             const Eigen::Vector3d& h) {
  // Points just outside the box still matter when they are balls of radius point_margin_m: a
  // ball centred outside can reach into the box. Gather from the box grown by the margin.
  const Eigen::Vector3d hm = h + Eigen::Vector3d::Constant(opts_.point_margin_m);
  const Eigen::Vector3d e = Rb.cwiseAbs() * hm;  // half-extents of the grown box's axis-aligned bounds
  obstacles.box_query(c - e, c + e, idx_);
  world_.clear();
  const auto& pts = obstacles.points();
  for (const std::uint32_t i : idx_) {
    const Eigen::Vector3d l = Rb.transpose() * (pts[i] - c);
    if ((l.cwiseAbs().array() <= hm.array()).all()) world_.push_back(pts[i]);
  }
}

Expected<CorridorResult> CorridorBuilder::point(const Eigen::Vector3d& seed, const map::PointIndex& obstacles) {
  TN_RETURN_IF_ERROR(opts_.validate());
  if (!seed.allFinite()) return InvalidArgument("point_corridor: seed (", seed.transpose(), ") is not finite");
  const Eigen::Matrix3d Rb = Eigen::Matrix3d::Identity();
  const Eigen::Vector3d& h = opts_.box_half_extents_m;
  gather(obstacles, Rb, seed, h);
  Ellipsoid E;
  E.center = seed;
  E.axes = Eigen::Vector3d::Ones();  // metric only: Euclidean distance
  q_.resize(world_.size());
  for (std::size_t j = 0; j < world_.size(); ++j) {
    q_[j] = world_[j] - seed;
    if (q_[j].squaredNorm() == 0) {
      return InvalidArgument("point_corridor: the seed (", seed.transpose(), ") is an obstacle point");
    }
  }
  double r2 = h.minCoeff() * h.minCoeff();  // the grown sphere: up to the nearest point (or the box)
  for (const auto& q : q_) r2 = std::min(r2, q.squaredNorm());
  CorridorResult out;
  cut(E, Rb, seed, h, out);
  E.axes.setConstant(std::sqrt(r2));
  out.ellipsoid = E;
  out.seed_inside = out.poly.contains(seed, 1e-9);
  return out;
}

Expected<CorridorResult> CorridorBuilder::line(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                               const map::PointIndex& obstacles) {
  TN_RETURN_IF_ERROR(opts_.validate());
  if (!a.allFinite() || !b.allFinite()) {
    return InvalidArgument("line_corridor: segment (", a.transpose(), ") → (", b.transpose(), ") is not finite");
  }
  const double len = (b - a).norm();
  if (len < 1e-9) return point(0.5 * (a + b), obstacles);
  const Eigen::Vector3d mid = 0.5 * (a + b);
  const Eigen::Matrix3d Rb = segment_frame((b - a) / len);
  const Eigen::Vector3d h = opts_.box_half_extents_m + Eigen::Vector3d(0.5 * len, 0, 0);
  gather(obstacles, Rb, mid, h);

  Ellipsoid E;
  E.center = mid;
  E.R = Rb;
  E.axes = Eigen::Vector3d::Constant(0.5 * len);
  q_.resize(world_.size());
  for (std::size_t j = 0; j < world_.size(); ++j) {
    q_[j] = Rb.transpose() * (world_[j] - mid);
    const Eigen::Vector3d& q = q_[j];
    const double ax = std::max(0.0, std::abs(q.x()) - E.axes.x());
    if (ax * ax + q.y() * q.y() + q.z() * q.z() < kOnSegment * kOnSegment) {
      return InvalidArgument("line_corridor: obstacle point (", world_[j].transpose(), ") lies on the seed segment");
    }
  }
  TN_RETURN_IF_ERROR(shrink_line_ellipsoid(E));
  CorridorResult out;
  cut(E, Rb, mid, h, out);
  out.ellipsoid = E;
  out.seed_inside = out.poly.contains(a, 1e-9) && out.poly.contains(b, 1e-9);
  return out;
}

Status CorridorBuilder::shrink_line_ellipsoid(Ellipsoid& E) {
  const double s1 = E.axes.x();
  double s2 = E.axes.y();
  const double s3_init = E.axes.z();
  // Stage 1: both short axes together (rotation about axis 1 irrelevant), remember the roll of the
  // point that shrank them last.
  alive_.clear();
  const double i1 = 1 / (s1 * s1);
  double i2 = 1 / (s2 * s2), i3 = 0;
  for (std::uint32_t j = 0; j < q_.size(); ++j) alive_.push_back(j);
  // Each pass filters with the current axes and finds the closest remaining point at once.
  const auto filter_and_argmin = [&](auto&& metric_fn, std::uint32_t& best) {
    std::size_t k = 0;
    double bm = std::numeric_limits<double>::infinity();
    for (const std::uint32_t j : alive_) {
      const double m = metric_fn(q_[j]);
      if (m >= 1 - kInsideEps) continue;
      alive_[k++] = j;
      if (m < bm) {
        bm = m;
        best = j;
      }
    }
    alive_.resize(k);
  };
  double roll = 0;
  std::uint32_t best = 0;
  const auto m12 = [&](const Eigen::Vector3d& q) { return q.x() * q.x() * i1 + (q.y() * q.y() + q.z() * q.z()) * i2; };
  filter_and_argmin(m12, best);
  // Each pass removes at least the chosen point (now on the boundary); the bound is a safety net.
  for (std::size_t it = 0; !alive_.empty() && it <= q_.size(); ++it) {
    const Eigen::Vector3d& q = q_[best];
    const double denom = 1 - q.x() * q.x() * i1;
    s2 = std::sqrt((q.y() * q.y() + q.z() * q.z()) / denom);
    if (!(s2 > kOnSegment)) return InvalidArgument("line_corridor: an obstacle point touches the seed segment");
    i2 = 1 / (s2 * s2);
    roll = std::atan2(q.z(), q.y());
    filter_and_argmin(m12, best);
  }
  // Roll the frame so that the last shrinking point lies in the (axis 1, axis 2) plane.
  const double c = std::cos(roll), s = std::sin(roll);
  const Eigen::Vector3d e2 = c * E.R.col(1) + s * E.R.col(2);
  const Eigen::Vector3d e3 = -s * E.R.col(1) + c * E.R.col(2);
  E.R.col(1) = e2;
  E.R.col(2) = e3;
  for (auto& q : q_) q = Eigen::Vector3d(q.x(), c * q.y() + s * q.z(), -s * q.y() + c * q.z());
  // Stage 2: restore the third axis and shrink it alone.
  double s3 = std::max(s3_init, s2);
  i3 = 1 / (s3 * s3);
  const auto metric = [&](const Eigen::Vector3d& q) {
    return q.x() * q.x() * i1 + q.y() * q.y() * i2 + q.z() * q.z() * i3;
  };
  alive_.clear();
  for (std::uint32_t j = 0; j < q_.size(); ++j) alive_.push_back(j);
  filter_and_argmin(metric, best);
  for (std::size_t it = 0; !alive_.empty() && it <= q_.size(); ++it) {
    const Eigen::Vector3d& q = q_[best];
    const double rad = 1 - q.x() * q.x() * i1 - q.y() * q.y() * i2;
    s3 = std::max(s2, std::abs(q.z()) / std::sqrt(std::max(rad, 1e-300)));
    i3 = 1 / (s3 * s3);
    filter_and_argmin(metric, best);
  }
  E.axes = Eigen::Vector3d(s1, s2, s3);
  return Status::Ok();
}

void CorridorBuilder::cut(const Ellipsoid& E, const Eigen::Matrix3d& Rb, const Eigen::Vector3d& c,
                          const Eigen::Vector3d& h, CorridorResult& out) {
  const Eigen::Vector3d inv2 = E.axes.cwiseInverse().cwiseAbs2();
  const auto metric = [&](const Eigen::Vector3d& q) { return q.cwiseAbs2().dot(inv2); };
  planes_n_.clear();
  planes_b_.clear();
  alive_.resize(q_.size());
  std::uint32_t best = 0;
  double bm = std::numeric_limits<double>::infinity();
  for (std::uint32_t j = 0; j < q_.size(); ++j) {
    alive_[j] = j;
    const double m = metric(q_[j]);
    if (m < bm) {
      bm = m;
      best = j;
    }
  }
  while (!alive_.empty() && static_cast<int>(planes_n_.size()) < opts_.max_planes) {
    const Eigen::Vector3d& qs = q_[best];
    const Eigen::Vector3d nl = qs.cwiseProduct(inv2).normalized();  // tangent plane normal (frame)
    const double off = nl.dot(qs);
    const Eigen::Vector3d n = E.R * nl;
    planes_n_.push_back(n);
    planes_b_.push_back(n.dot(E.center) + off - opts_.point_margin_m);
    // Drop points on or beyond the unpushed plane; find the next closest among the rest.
    const double thr = off - 1e-12 * (1 + std::abs(off));
    std::size_t k = 0;
    bm = std::numeric_limits<double>::infinity();
    for (const std::uint32_t j : alive_) {
      if (nl.dot(q_[j]) >= thr) continue;
      alive_[k++] = j;
      const double m = metric(q_[j]);
      if (m < bm) {
        bm = m;
        best = j;
      }
    }
    alive_.resize(k);
  }
  const int np = static_cast<int>(planes_n_.size());
  out.num_obstacles_considered = static_cast<int>(q_.size());
  out.num_obstacle_planes = np;
  out.num_uncovered = static_cast<int>(alive_.size());
  out.poly.A.resize(np + 6, 3);
  out.poly.b.resize(np + 6);
  for (int i = 0; i < np; ++i) {
    out.poly.A.row(i) = planes_n_[i].transpose();
    out.poly.b(i) = planes_b_[i];
  }
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3d e = Rb.col(a);
    out.poly.A.row(np + 2 * a) = e.transpose();
    out.poly.b(np + 2 * a) = e.dot(c) + h[a];
    out.poly.A.row(np + 2 * a + 1) = -e.transpose();
    out.poly.b(np + 2 * a + 1) = -e.dot(c) + h[a];
  }
}

Expected<CorridorResult> point_corridor(const Eigen::Vector3d& seed, const map::PointIndex& obstacles,
                                        const CorridorOptions& options) {
  CorridorBuilder b(options);
  return b.point(seed, obstacles);
}

Expected<CorridorResult> line_corridor(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const map::PointIndex& obstacles, const CorridorOptions& options) {
  CorridorBuilder builder(options);
  return builder.line(a, b, obstacles);
}

}  // namespace tn::corridor
