// tn::traj::Trajectory <-> tn_msgs::Trajectory: exact round trip, coefficient layout, and
// validation errors that name the topic and the field.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "tn/transport/trajectory_msg.hpp"

namespace tn::transport {
namespace {

traj::Trajectory random_trajectory(std::mt19937& rng, int pieces) {
  std::uniform_real_distribution<double> coeff(-3.0, 3.0), dur(0.2, 2.0);
  traj::Trajectory t;
  for (int i = 0; i < pieces; ++i) {
    traj::Piece p;
    p.duration = dur(rng);
    p.kind = i % 2 ? traj::PieceKind::kSE3 : traj::PieceKind::kR3;
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < traj::kNumCoeffs; ++k) p.coeffs(a, k) = coeff(rng);
    t.append(p);
  }
  return t;
}

TrajectoryMeta meta() {
  TrajectoryMeta m;
  m.stamp_ns = 1'700'000'000'123'456'789;
  m.plan_id = 42;
  m.start_time_ns = m.stamp_ns + 50'000'000;
  m.body_radius_m = 0.25;
  m.body_half_height_m = 0.08;
  m.v_max_mps = 5.5;
  m.a_max_mps2 = 18.0;
  m.j_max_mps3 = 90.0;
  return m;
}

TEST(TrajectoryMsg, RoundTripIsExactAndUsesAxisMajorLayout) {
  std::mt19937 rng(7);
  const traj::Trajectory t = random_trajectory(rng, 5);
  auto msg = to_msg(t, meta());
  ASSERT_TRUE(msg.ok()) << msg.status().to_string();
  ASSERT_EQ(msg->pieces().size(), 5u);
  EXPECT_EQ(msg->header().frame_id(), "world");
  EXPECT_EQ(msg->plan_id(), 42u);
  // coeffs[axis * 8 + k] multiplies t^k on that axis.
  EXPECT_EQ(msg->pieces()[3].coeffs()[2 * 8 + 5], t.pieces()[3].coeffs(2, 5));
  EXPECT_EQ(msg->pieces()[1].coeffs()[1 * 8 + 0], t.pieces()[1].coeffs(1, 0));
  EXPECT_EQ(msg->pieces()[1].kind(), tn_msgs::PIECE_KIND_SE3);
  EXPECT_EQ(msg->pieces()[0].kind(), tn_msgs::PIECE_KIND_R3);

  TrajectoryMeta back_meta;
  auto back = from_msg(*msg, &back_meta);
  ASSERT_TRUE(back.ok()) << back.status().to_string();
  ASSERT_EQ(back->size(), t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(back->pieces()[i].duration, t.pieces()[i].duration);
    EXPECT_EQ(back->pieces()[i].kind, t.pieces()[i].kind);
    EXPECT_TRUE(back->pieces()[i].coeffs == t.pieces()[i].coeffs) << "piece " << i;
  }
  EXPECT_EQ(back_meta.stamp_ns, meta().stamp_ns);
  EXPECT_EQ(back_meta.plan_id, 42u);
  EXPECT_EQ(back_meta.start_time_ns, meta().start_time_ns);
  EXPECT_EQ(back_meta.v_max_mps, 5.5);
  EXPECT_EQ(back_meta.a_max_mps2, 18.0);
  EXPECT_EQ(back_meta.j_max_mps3, 90.0);
  EXPECT_EQ(back_meta.body_half_height_m, 0.08);
  // Same positions along the whole trajectory.
  for (double s = 0; s < t.duration(); s += 0.1) EXPECT_EQ(back->position(s), t.position(s));
}

/// Expects `msg` invalid with a message naming the topic and `field`.
void expect_invalid(const tn_msgs::Trajectory& msg, const std::string& field) {
  Status s = validate_trajectory(msg);
  ASSERT_FALSE(s.ok()) << field;
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("tn/trajectory"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(field), std::string::npos) << s.message();
  EXPECT_FALSE(from_msg(msg).ok()) << field;
}

TEST(TrajectoryMsg, ValidationNamesTopicAndField) {
  std::mt19937 rng(11);
  const auto good = *to_msg(random_trajectory(rng, 3), meta());
  ASSERT_TRUE(validate_trajectory(good).ok());

  auto m = good;
  m.pieces()[1].coeffs()[13] = std::numeric_limits<double>::quiet_NaN();
  expect_invalid(m, "pieces[1].coeffs[13]");

  m = good;
  m.pieces()[2].coeffs()[0] = std::numeric_limits<double>::infinity();
  expect_invalid(m, "pieces[2].coeffs[0]");

  m = good;
  m.pieces()[2].duration_s(-0.5);
  expect_invalid(m, "pieces[2].duration_s");

  m = good;
  m.pieces()[0].duration_s(0.0);
  expect_invalid(m, "pieces[0].duration_s");

  m = good;
  m.pieces()[0].duration_s(std::numeric_limits<double>::quiet_NaN());
  expect_invalid(m, "pieces[0].duration_s");

  m = good;
  m.pieces()[1].kind(static_cast<tn_msgs::PieceKind>(7));
  expect_invalid(m, "pieces[1].kind");

  m = good;
  m.pieces().clear();
  expect_invalid(m, "pieces");

  m = good;
  m.header().frame_id("body");
  expect_invalid(m, "header.frame_id");

  m = good;
  m.body_half_height_m(0.3);  // > radius
  expect_invalid(m, "body_half_height_m");

  m = good;
  m.body_radius_m(-1);
  expect_invalid(m, "body_radius_m");

  m = good;
  m.v_max_mps(0);
  expect_invalid(m, "v_max_mps");

  m = good;
  m.j_max_mps3(std::numeric_limits<double>::infinity());
  expect_invalid(m, "j_max_mps3");
}

TEST(TrajectoryMsg, ToMsgRejectsBadInputAndEmpty) {
  traj::Trajectory empty;
  EXPECT_FALSE(to_msg(empty, meta()).ok());
  std::mt19937 rng(3);
  auto t = random_trajectory(rng, 2);
  t.pieces()[1].duration = -1;
  auto m = to_msg(t, meta());
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("pieces[1].duration_s"), std::string::npos) << m.status().message();
}

TEST(TrajectoryMsg, CanonicalDumpListsEveryFieldExactly) {
  std::mt19937 rng(5);
  const auto msg = *to_msg(random_trajectory(rng, 2), meta());
  const std::string d = canonical_dump(msg);
  EXPECT_NE(d.find("plan_id 42\n"), std::string::npos);
  EXPECT_NE(d.find("pieces.size 2\n"), std::string::npos);
  EXPECT_NE(d.find("pieces[1].kind SE3\n"), std::string::npos);
  EXPECT_NE(d.find("pieces[1].coeffs[23] "), std::string::npos);
  EXPECT_EQ(d.find("pieces[1].coeffs[24]"), std::string::npos);
  // 10 header lines + per piece (duration, kind, 24 coeffs).
  EXPECT_EQ(std::count(d.begin(), d.end(), '\n'), 10 + 2 * 26);
  // 17 significant digits round-trip.
  const std::string key = "pieces[0].coeffs[5] ";
  const auto pos = d.find(key);
  ASSERT_NE(pos, std::string::npos);
  EXPECT_EQ(std::strtod(d.c_str() + pos + key.size(), nullptr), msg.pieces()[0].coeffs()[5]);
}

}  // namespace
}  // namespace tn::transport
