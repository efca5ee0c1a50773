#include "tn/transport/trajectory_msg.hpp"

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <tuple>
#include <type_traits>

namespace tn::transport {

namespace {

bool finite_positive(double v) { return std::isfinite(v) && v > 0; }

Status field_error(std::string_view topic, const std::string& field, double value, const char* rule) {
  return InvalidArgument(topic, ": ", field, " = ", value, " (", rule, ")");
}

std::string g17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

}  // namespace

Status validate_trajectory(const tn_msgs::Trajectory& msg, std::string_view topic) {
  if (msg.header().frame_id() != "world")
    return InvalidArgument(topic, ": header.frame_id = '", msg.header().frame_id(), "' (must be 'world')");
  if (!finite_positive(msg.body_radius_m()) || msg.body_radius_m() > 5.0)
    return field_error(topic, "body_radius_m", msg.body_radius_m(), "must be in (0, 5] m");
  if (!finite_positive(msg.body_half_height_m()) || msg.body_half_height_m() > msg.body_radius_m())
    return field_error(topic, "body_half_height_m", msg.body_half_height_m(), "must be in (0, body_radius_m] m");
  if (!finite_positive(msg.v_max_mps()))
    return field_error(topic, "v_max_mps", msg.v_max_mps(), "must be finite and > 0 m/s");
  if (!finite_positive(msg.a_max_mps2()))
    return field_error(topic, "a_max_mps2", msg.a_max_mps2(), "must be finite and > 0 m/s^2");
  if (!finite_positive(msg.j_max_mps3()))
    return field_error(topic, "j_max_mps3", msg.j_max_mps3(), "must be finite and > 0 m/s^3");
  const auto& pieces = msg.pieces();
  if (pieces.empty()) return InvalidArgument(topic, ": pieces is empty (a trajectory needs at least one piece)");
  if (pieces.size() > kMaxTrajectoryPieces)
    return InvalidArgument(topic, ": pieces has ", pieces.size(), " entries (at most ", kMaxTrajectoryPieces, ")");
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    const auto& p = pieces[i];
    if (!finite_positive(p.duration_s()))
      return field_error(topic, str("pieces[", i, "].duration_s"), p.duration_s(), "must be finite and > 0 s");
    if (p.kind() != tn_msgs::PIECE_KIND_R3 && p.kind() != tn_msgs::PIECE_KIND_SE3)
      return InvalidArgument(topic, ": pieces[", i, "].kind = ", static_cast<std::uint32_t>(p.kind()),
                             " (must be PIECE_KIND_R3 or PIECE_KIND_SE3)");
    // coeffs is a fixed array of 24 in the IDL; a wrong count cannot be decoded at all.
    static_assert(std::tuple_size_v<std::decay_t<decltype(p.coeffs())>> == 3 * traj::kNumCoeffs);
    for (std::size_t c = 0; c < p.coeffs().size(); ++c)
      if (!std::isfinite(p.coeffs()[c]))
        return field_error(topic, str("pieces[", i, "].coeffs[", c, "]"), p.coeffs()[c], "must be finite");
  }
  return Status::Ok();
}

Expected<tn_msgs::Trajectory> to_msg(const traj::Trajectory& trajectory, const TrajectoryMeta& meta) {
  tn_msgs::Trajectory msg;
  msg.header().stamp_ns(meta.stamp_ns);
  msg.header().frame_id("world");
  msg.plan_id(meta.plan_id);
  msg.start_time_ns(meta.start_time_ns);
  msg.body_radius_m(meta.body_radius_m);
  msg.body_half_height_m(meta.body_half_height_m);
  msg.v_max_mps(meta.v_max_mps);
  msg.a_max_mps2(meta.a_max_mps2);
  msg.j_max_mps3(meta.j_max_mps3);
  msg.pieces().reserve(trajectory.size());
  for (const auto& piece : trajectory.pieces()) {
    tn_msgs::TrajectoryPiece p;
    p.duration_s(piece.duration);
    p.kind(piece.kind == traj::PieceKind::kSE3 ? tn_msgs::PIECE_KIND_SE3 : tn_msgs::PIECE_KIND_R3);
    for (int axis = 0; axis < 3; ++axis)
      for (int k = 0; k < traj::kNumCoeffs; ++k) p.coeffs()[axis * traj::kNumCoeffs + k] = piece.coeffs(axis, k);
    msg.pieces().push_back(std::move(p));
  }
  TN_RETURN_IF_ERROR(validate_trajectory(msg, str(topics::kTrajectory, " (outgoing)")));
  return msg;
}

Expected<traj::Trajectory> from_msg(const tn_msgs::Trajectory& msg, TrajectoryMeta* meta, std::string_view topic) {
  TN_RETURN_IF_ERROR(validate_trajectory(msg, topic));
  std::vector<traj::Piece> pieces(msg.pieces().size());
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    const auto& p = msg.pieces()[i];
    pieces[i].duration = p.duration_s();
    pieces[i].kind = p.kind() == tn_msgs::PIECE_KIND_SE3 ? traj::PieceKind::kSE3 : traj::PieceKind::kR3;
    for (int axis = 0; axis < 3; ++axis)
      for (int k = 0; k < traj::kNumCoeffs; ++k) pieces[i].coeffs(axis, k) = p.coeffs()[axis * traj::kNumCoeffs + k];
  }
  if (meta != nullptr) {
    meta->stamp_ns = msg.header().stamp_ns();
    meta->plan_id = msg.plan_id();
    meta->start_time_ns = msg.start_time_ns();
    meta->body_radius_m = msg.body_radius_m();
    meta->body_half_height_m = msg.body_half_height_m();
    meta->v_max_mps = msg.v_max_mps();
    meta->a_max_mps2 = msg.a_max_mps2();
    meta->j_max_mps3 = msg.j_max_mps3();
  }
  return traj::Trajectory(std::move(pieces));
}

std::string canonical_dump(const tn_msgs::Trajectory& msg) {
  std::string out;
  auto line = [&](const std::string& key, const std::string& value) { out += key + ' ' + value + '\n'; };
  line("header.stamp_ns", std::to_string(msg.header().stamp_ns()));
  line("header.frame_id", msg.header().frame_id());
  line("plan_id", std::to_string(msg.plan_id()));
  line("start_time_ns", std::to_string(msg.start_time_ns()));
  line("body_radius_m", g17(msg.body_radius_m()));
  line("body_half_height_m", g17(msg.body_half_height_m()));
  line("v_max_mps", g17(msg.v_max_mps()));
  line("a_max_mps2", g17(msg.a_max_mps2()));
  line("j_max_mps3", g17(msg.j_max_mps3()));
  line("pieces.size", std::to_string(msg.pieces().size()));
  for (std::size_t i = 0; i < msg.pieces().size(); ++i) {
    const auto& p = msg.pieces()[i];
    const std::string prefix = str("pieces[", i, "].");
    line(prefix + "duration_s", g17(p.duration_s()));
    line(prefix + "kind", p.kind() == tn_msgs::PIECE_KIND_SE3  ? "SE3"
                          : p.kind() == tn_msgs::PIECE_KIND_R3 ? "R3"
                                                               : str("?", static_cast<std::uint32_t>(p.kind())));
    for (std::size_t c = 0; c < p.coeffs().size(); ++c) line(str(prefix, "coeffs[", c, "]"), g17(p.coeffs()[c]));
  }
  return out;
}

}  // namespace tn::transport
