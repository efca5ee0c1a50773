#include "tn/transport/map_msgs.hpp"

#include <cmath>

#include "tn/transport/validate.hpp"

namespace tn::transport {

namespace {

void fill_layer(tn_msgs::OccupancyLayer& l, const Eigen::Vector3d& origin, double res, const Eigen::Vector3i& dims,
                const std::vector<std::uint64_t>& occ, const std::vector<std::uint64_t>& known) {
  l.origin().x(origin.x());
  l.origin().y(origin.y());
  l.origin().z(origin.z());
  l.resolution(res);
  l.size_x(static_cast<std::uint32_t>(dims.x()));
  l.size_y(static_cast<std::uint32_t>(dims.y()));
  l.size_z(static_cast<std::uint32_t>(dims.z()));
  l.inflation_cells(0);
  l.occupied().assign(occ.begin(), occ.end());
  l.known().assign(known.begin(), known.end());
}

Eigen::Vector3d vec(const tn_msgs::Vector3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }
Eigen::Vector3i dims_of(const tn_msgs::OccupancyLayer& l) {
  return Eigen::Vector3i(static_cast<int>(l.size_x()), static_cast<int>(l.size_y()), static_cast<int>(l.size_z()));
}

}  // namespace

Status to_msg(const map::OccupancySnapshot& s, std::uint64_t map_seq, const Eigen::Vector3d& window_center,
              tn_msgs::OccupancyMap& out) {
  TN_RETURN_IF_ERROR(s.validate());
  out.header().stamp_ns(s.stamp);
  out.header().frame_id("world");
  out.map_seq(map_seq);
  out.window_center().x(window_center.x());
  out.window_center().y(window_center.y());
  out.window_center().z(window_center.z());
  fill_layer(out.high_res(), s.origin, s.resolution_m, s.dims, s.occupied, s.known);
  fill_layer(out.low_res(), s.origin, s.lrm_resolution_m, s.lrm_dims, s.lrm_occupied, s.lrm_known);
  auto& surf = out.high_res_surface();
  surf.resize(s.surface.size());
  for (std::size_t i = 0; i < s.surface.size(); ++i) surf[i] = static_cast<std::uint8_t>(s.surface[i] + 127);
  return Status::Ok();
}

Status from_msg(const tn_msgs::OccupancyMap& msg, map::OccupancySnapshot& s, std::string_view topic) {
  TN_RETURN_IF_ERROR(validate(msg, topic));
  const auto& hi = msg.high_res();
  const auto& lo = msg.low_res();
  if (hi.inflation_cells() != 0 || lo.inflation_cells() != 0)
    return InvalidArgument(topic, ": inflation_cells = ", hi.inflation_cells(), " / ", lo.inflation_cells(),
                           " (the planner needs raw layers, 0)");
  s.stamp = msg.header().stamp_ns();
  s.resolution_m = hi.resolution();
  s.origin = vec(hi.origin());
  const Eigen::Vector3d cells = s.origin / s.resolution_m;
  s.origin_cell = cells.array().round().cast<int>();
  if (((cells - s.origin_cell.cast<double>()).cwiseAbs().array() > 1e-6).any())
    return InvalidArgument(topic, ": high_res.origin (", s.origin.transpose(), ") is not on the ", s.resolution_m,
                           " m lattice");
  s.origin = s.origin_cell.cast<double>() * s.resolution_m;
  if ((vec(lo.origin()) - s.origin).cwiseAbs().maxCoeff() > 1e-6)
    return InvalidArgument(topic, ": low_res.origin (", vec(lo.origin()).transpose(),
                           ") differs from high_res.origin (", s.origin.transpose(), ")");
  s.dims = dims_of(hi);
  s.lrm_resolution_m = lo.resolution();
  s.lrm_dims = dims_of(lo);
  // assign() reuses the snapshot's buffers.
  s.occupied.assign(hi.occupied().begin(), hi.occupied().end());
  s.known.assign(hi.known().begin(), hi.known().end());
  s.lrm_occupied.assign(lo.occupied().begin(), lo.occupied().end());
  s.lrm_known.assign(lo.known().begin(), lo.known().end());
  const auto& surf = msg.high_res_surface();
  s.surface.resize(surf.size());
  for (std::size_t i = 0; i < surf.size(); ++i)
    s.surface[i] = static_cast<std::int8_t>(static_cast<int>(surf[i]) - 127);
  Status v = s.validate();
  if (!v.ok()) return InvalidArgument(topic, ": ", v.message());
  return Status::Ok();
}

Expected<map::OccupancySnapshot> from_msg(const tn_msgs::OccupancyMap& msg, std::string_view topic) {
  map::OccupancySnapshot s;
  TN_RETURN_IF_ERROR(from_msg(msg, s, topic));
  return s;
}

void to_pose(const tn_msgs::Odometry& m, Eigen::Vector3d& p, Eigen::Quaterniond& q) {
  p = vec(m.position());
  q = Eigen::Quaterniond(m.orientation().w(), m.orientation().x(), m.orientation().y(), m.orientation().z());
  q.normalize();
}

void fill_node_heartbeat(TimeNs stamp, std::string_view node, tn_msgs::NodeState state, std::uint64_t seq,
                         std::string_view detail, tn_msgs::Heartbeat& msg) {
  msg.header().stamp_ns(stamp);
  msg.header().frame_id().clear();
  msg.node_name().assign(node.data(), node.size());
  msg.state(state);
  msg.seq(seq);
  msg.detail().assign(detail.data(), detail.size());
}

traj::State to_state(const tn_msgs::Odometry& m) {
  traj::State s;
  s.p = vec(m.position());
  s.v = vec(m.linear_velocity());
  return s;
}

Status to_points(const tn_msgs::PointCloud& msg, map::PointCloud& out, std::string_view topic) {
  out.clear();
  TN_RETURN_IF_ERROR(validate(msg, topic));
  const std::size_t stride = msg.point_stride();
  const auto& d = msg.data();
  out.reserve(msg.point_count());
  for (std::size_t i = 0; i < msg.point_count(); ++i)
    out.emplace_back(d[i * stride], d[i * stride + 1], d[i * stride + 2]);
  return Status::Ok();
}

}  // namespace tn::transport
