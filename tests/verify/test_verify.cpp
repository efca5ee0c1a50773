#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>

#include "../common/count_allocations.hpp"
#include "../common/options_yaml.hpp"
#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/poly.hpp"
#include "tn/verify/verify.hpp"

namespace tn::verify {
namespace {

using traj::Piece;
using traj::PieceKind;
using traj::State;
using traj::Trajectory;

// p(t) = p0 + v0 t + a t²/2 (jerk-free, so the body rates come from the yaw term only).
Piece quadratic_piece(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0, const Eigen::Vector3d& a, double T,
                      PieceKind kind = PieceKind::kR3) {
  Piece p;
  p.duration = T;
  p.kind = kind;
  p.coeffs.col(0) = p0;
  p.coeffs.col(1) = v0;
  p.coeffs.col(2) = a / 2;
  return p;
}

const VehicleConfig kVehicle{};  // r 0.25, h 0.08, v_max 6, a_max 20, j_max 100, thrust [0.5g, 3g]

TEST(Verify, AcceptsACleanTrajectory) {
  // Rest-to-rest LQMT-style move 10 m along a corridor whose walls are 1 m from the path.
  State a, b;
  a.p = {0, 0, 1.5};
  b.p = {10, 0, 1.5};
  traj::KinematicLimits lim;
  auto piece = traj::lqmt_feasible(a, b, lim);
  ASSERT_TRUE(piece.ok());
  map::PointCloud cloud;
  for (double x = -1; x <= 11; x += 0.05)
    for (double z = 0; z <= 3; z += 0.05) {
      cloud.push_back({x, -1.0, z});
      cloud.push_back({x, 1.0, z});
    }
  const map::PointIndex index(cloud);
  const VerifyReport rep = verify(Trajectory({*piece}), index, kVehicle);
  EXPECT_TRUE(rep.ok) << rep.summary();
  EXPECT_FALSE(rep.worst.has_value());
  EXPECT_GE(rep.samples, 1000);                       // ≥ one per centimetre of 10 m
  EXPECT_LT(rep.collision_queries, rep.samples / 4);  // 0.7 m clearance lets most queries be skipped
  EXPECT_TRUE(std::isinf(rep.min_clearance));         // nothing within the default 0.3 m look-ahead
  VerifierOptions far;
  far.clearance_lookahead_m = 1.0;
  EXPECT_NEAR(verify(Trajectory({*piece}), index, kVehicle, far).min_clearance, 1.0 - 0.29, 0.01);
  EXPECT_NEAR(rep.max_speed, traj::poly::max_derivative_norm(*piece, 1), 1e-12);
  EXPECT_EQ(rep.summary().rfind("ok: ", 0), 0u) << rep.summary();
}

TEST(Verify, CatchesAFiveMillisecondGraze) {
  // A straight pass at 5.9 m/s whose grown sphere (r + m = 0.29 m) clips a small point cluster for
  // ~5 ms (a 2.95 cm chord): only dense sampling sees it.
  const double v = 5.9, R = kVehicle.radius_m + 0.04;
  const double chord = v * 0.005;
  const double d = std::sqrt(R * R - chord * chord / 4);  // offset of the cluster from the path
  map::PointCloud cloud;
  for (int k = -1; k <= 1; ++k) cloud.push_back({5.1 + 0.001 * k, d, 1.0});
  cloud.push_back({5.1, d + 0.001, 1.0});
  const map::PointIndex index(cloud);
  const Trajectory line({quadratic_piece({0, 0, 1}, {v, 0, 0}, {0, 0, 0}, 2.0)});
  const VerifyReport rep = verify(line, index, kVehicle);
  ASSERT_FALSE(rep.ok);
  ASSERT_TRUE(rep.worst.has_value());
  EXPECT_EQ(rep.worst->kind, Violation::kCollision) << rep.summary();
  EXPECT_NEAR(rep.worst->t, 5.1 / v, 0.003);
  EXPECT_GT(rep.worst->amount, 0.0);
  EXPECT_LT(rep.worst->amount, 0.001);
  EXPECT_GE(rep.counts[Violation::kCollision], 2);
  EXPECT_NE(rep.summary().find("collision at t = "), std::string::npos);
  // The same check without dense sampling (20 instants, 62 cm apart) misses it: the test is meaningful.
  VerifierOptions coarse;
  coarse.max_step_m = 1.0;
  EXPECT_TRUE(verify(line, index, kVehicle, coarse).ok);
  // Clearance skipping does not change what is found.
  VerifierOptions noskip;
  noskip.clearance_skipping = false;
  const VerifyReport rep2 = verify(line, index, kVehicle, noskip);
  EXPECT_EQ(rep2.counts, rep.counts);
  EXPECT_EQ(rep2.worst->t, rep.worst->t);
}

TEST(Verify, RejectsOverSpeed) {
  const Trajectory line({quadratic_piece({0, 0, 1}, {7, 0, 0}, {0, 0, 0}, 1.0)});
  const VerifyReport rep = verify(line, map::PointIndex{}, kVehicle);
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.worst->kind, Violation::kSpeed);
  EXPECT_NEAR(rep.worst->amount, 1.0, 1e-12);
  EXPECT_NEAR(rep.max_speed, 7.0, 1e-12);
  // 1 % tolerance: 6.05 m/s passes, limits can be switched off.
  EXPECT_TRUE(
      verify(Trajectory({quadratic_piece({0, 0, 1}, {6.05, 0, 0}, {0, 0, 0}, 1.0)}), map::PointIndex{}, kVehicle).ok);
  VerifierOptions nolimits;
  nolimits.check_limits = false;
  EXPECT_TRUE(verify(line, map::PointIndex{}, kVehicle, nolimits).ok);
}

TEST(Verify, SpeedPeakBetweenSamplesIsFoundExactly) {
  // A speed peak narrower than the sample spacing is still caught from the roots of d|v|²/dt.
  State a, b;
  a.p = {0, 0, 1};
  b.p = {0.3, 0, 1};
  const Piece p = traj::min_snap_fixed_time(a, b, 0.2);  // peak 35/16·1.5 = 3.28 m/s at t = 0.1
  VehicleConfig veh = kVehicle;
  veh.v_max_mps = 3.2;
  veh.a_max_mps2 = 100;
  veh.j_max_mps3 = 5000;
  veh.thrust_max_mps2 = 500;
  veh.tilt_max_deg = 89.9;
  veh.body_rate_max_radps = 1000;
  VerifierOptions o;
  o.max_step_m = 1.0;  // grid: min_samples_per_piece (20) instants, none at the peak
  const VerifyReport rep = verify(Trajectory({p}), map::PointIndex{}, veh, o);
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.worst->kind, Violation::kSpeed);
  EXPECT_NEAR(rep.worst->t, 0.1, 1e-9);
  EXPECT_NEAR(rep.max_speed, 35.0 / 16.0 * 1.5, 1e-9);
}

TEST(Verify, RejectsAnAccelerationJump) {
  State a, m, b;
  a.p = {0, 0, 1};
  m.p = {2, 0, 1};
  m.v = {2, 0, 0};
  m.a = {1, 0, 0};
  b.p = {4, 0, 1};
  State m2 = m;
  m2.a = {3, 0, 0};  // the second piece starts with a different acceleration
  const Trajectory t({traj::min_snap_fixed_time(a, m, 2.0), traj::min_snap_fixed_time(m2, b, 2.0)});
  const VerifyReport rep = verify(t, map::PointIndex{}, kVehicle);
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.worst->kind, Violation::kContinuity) << rep.summary();
  EXPECT_NEAR(rep.worst->amount, 2.0, 1e-9);
  EXPECT_NEAR(rep.worst->t, 2.0, 1e-12);
  EXPECT_EQ(rep.worst->piece, 1);
  EXPECT_NE(rep.worst->message.find("acceleration jumps"), std::string::npos);
  // Continuous version passes.
  const Trajectory ok({traj::min_snap_fixed_time(a, m, 2.0), traj::min_snap_fixed_time(m, b, 2.0)});
  EXPECT_TRUE(verify(ok, map::PointIndex{}, kVehicle).ok) << verify(ok, map::PointIndex{}, kVehicle).summary();
}

// A 0.4 s pass along +x with constant lateral acceleration g: the body is rolled by 45° about x
// (z_b = (0, 1, 1)/√2, constant), and at t* = 0.2 s its lateral velocity is zero.
constexpr double kTs = 0.2;
Piece rolled_pass(PieceKind kind) {
  const double g = kGravity;
  return quadratic_piece({0, 0, 1.5}, {4, -g * kTs, 0}, {0, g, 0}, 2 * kTs, kind);
}

// A slot in the wall x = c.x at rolled_pass's t*: two rows of points ±half_width from the path along
// the rolled body's thin axis z_b = (0, 1, 1)/√2.
map::PointCloud slot_at_rolled_pass(double half_width) {
  const Eigen::Vector3d c = rolled_pass(PieceKind::kSE3).position(kTs);
  const Eigen::Vector3d n = Eigen::Vector3d(0, 1, 1).normalized(), l = Eigen::Vector3d(0, 1, -1).normalized();
  map::PointCloud cloud;
  for (double u = -0.5; u <= 0.5; u += 0.01) {
    cloud.push_back(c + half_width * n + u * l);
    cloud.push_back(c - half_width * n + u * l);
  }
  return cloud;
}

TEST(Verify, TiltedEllipsoidClipsAPointTheUprightOneMisses) {
  const Piece rolled = rolled_pass(PieceKind::kSE3);
  const Eigen::Vector3d c = rolled.position(kTs);
  const Eigen::Vector3d wide = Eigen::Vector3d(0, 1, -1).normalized();  // in the rolled disc's plane
  const map::PointIndex index(map::PointCloud{c + 0.2 * wide});
  const VerifyReport rep = verify(Trajectory({rolled}), index, kVehicle);
  ASSERT_FALSE(rep.ok) << rep.summary();
  EXPECT_EQ(rep.worst->kind, Violation::kCollision);
  EXPECT_NEAR(rep.worst->t, kTs, 0.03);
  // An upright body (constant velocity, no tilt) through the same centre at the same time misses it:
  // the point is 0.141 m below the disc plane, more than h + m = 0.12 m.
  const Piece upright =
      quadratic_piece(c - Eigen::Vector3d(4 * kTs, 0, 0), {4, 0, 0}, {0, 0, 0}, 2 * kTs, PieceKind::kSE3);
  const VerifyReport up = verify(Trajectory({upright}), index, kVehicle);
  EXPECT_TRUE(up.ok) << up.summary();
  // ... while the sphere model of the same upright pass does hit it (0.2 m < 0.29 m).
  Piece upright_r3 = upright;
  upright_r3.kind = PieceKind::kR3;
  EXPECT_FALSE(verify(Trajectory({upright_r3}), index, kVehicle).ok);
}

TEST(Verify, TiltedBodyPassesASlotTheSphereWouldHit) {
  // A slot ±0.19 m along the rolled body's thin axis: the ellipsoid (h + m = 0.12 m) fits; the
  // sphere (0.29 m) does not.
  const Piece rolled = rolled_pass(PieceKind::kSE3);
  const map::PointIndex index(slot_at_rolled_pass(0.19));
  const VerifyReport rep = verify(Trajectory({rolled}), index, kVehicle);
  EXPECT_TRUE(rep.ok) << rep.summary();
  EXPECT_LT(rep.min_clearance, 0.0);  // the bounding sphere did overlap the slot's points
  Piece as_r3 = rolled;
  as_r3.kind = PieceKind::kR3;
  const VerifyReport r3 = verify(Trajectory({as_r3}), index, kVehicle);
  ASSERT_FALSE(r3.ok);
  EXPECT_EQ(r3.worst->kind, Violation::kCollision);
  EXPECT_NEAR(r3.worst->amount, 0.29 - 0.19, 0.005);
  // A narrower slot (±0.10 m) is too tight even for the rolled ellipsoid.
  EXPECT_FALSE(verify(Trajectory({rolled}), map::PointIndex(slot_at_rolled_pass(0.10)), kVehicle).ok);
}

TEST(Verify, DoesNotAllocateOnceWarm) {
  // The SE3 slot case exercises the radius query buffer; an accepted trajectory builds no message.
  const map::PointIndex index(slot_at_rolled_pass(0.19));
  const Trajectory t({rolled_pass(PieceKind::kSE3)});
  ASSERT_TRUE(verify(t, index, kVehicle).ok);  // warm-up
  const long before = tn::test::allocations.load();
  const VerifyReport rep = verify(t, index, kVehicle);
  const long after = tn::test::allocations.load();
  EXPECT_TRUE(rep.ok);
  EXPECT_EQ(after - before, 0);
  void* probe = ::operator new(64);  // the counter itself works (explicit calls are not elided)
  ::operator delete(probe);
  EXPECT_EQ(tn::test::allocations.load() - after, 1);
}

TEST(Verify, MalformedTrajectories) {
  const map::PointIndex none;
  VerifyReport rep = verify(Trajectory{}, none, kVehicle);
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.worst->kind, Violation::kMalformed);
  Piece p = quadratic_piece({0, 0, 1}, {1, 0, 0}, {0, 0, 0}, 1.0);
  Piece bad = p;
  bad.duration = -1;
  rep = verify(Trajectory({p, bad}), none, kVehicle);
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.worst->kind, Violation::kMalformed);
  EXPECT_EQ(rep.worst->piece, 1);
  bad = p;
  bad.coeffs(1, 3) = std::nan("");
  rep = verify(Trajectory({bad}), none, kVehicle);
  ASSERT_FALSE(rep.ok);
  EXPECT_NE(rep.worst->message.find("non-finite"), std::string::npos);
  bad = p;
  bad.duration = 1e9;  // would need 1e11 samples
  rep = verify(Trajectory({bad}), none, kVehicle);
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.worst->kind, Violation::kMalformed);
}

TEST(Verify, OutOfBoundsAndThrust) {
  const map::VoxelGrid grid({0, 0, 0}, {10, 10, 3}, 0.1);
  const Trajectory up({quadratic_piece({5, 5, 2}, {0, 0, 2}, {0, 0, 0}, 1.0)});  // climbs to z = 4
  VerifyReport rep = verify(up, map::PointIndex{}, kVehicle, {}, &grid);
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.worst->kind, Violation::kOutOfBounds);
  EXPECT_NEAR(rep.worst->amount, 1.0, 1e-9);
  EXPECT_TRUE(verify(up, map::PointIndex{}, kVehicle).ok);  // no grid: no bounds
  // Dropping at 0.8 g: thrust 0.2 g < thrust_min 0.5 g.
  const Trajectory drop({quadratic_piece({5, 5, 2}, {0, 0, 0}, {0, 0, -0.8 * kGravity}, 0.5)});
  rep = verify(drop, map::PointIndex{}, kVehicle);
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.worst->kind, Violation::kThrust);
  EXPECT_NEAR(rep.min_thrust, 0.2 * kGravity, 1e-9);
}

TEST(Verify, ThrustAxisTiltLimit) {
  // A braking dive: a = (18, 0, -6) m/s^2 keeps |a| < a_max and the thrust |a + g e3| = 18.4 m/s^2
  // within [0.5 g, 3 g], but tilts the thrust axis atan(18 / 3.81) = 78.0 deg from the vertical.
  const Trajectory dive({quadratic_piece({5, 5, 2}, {0, 0, 0}, {18, 0, -6}, 0.3)});
  VerifyReport rep = verify(dive, map::PointIndex{}, kVehicle);  // tilt_max 75 deg
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.worst->kind, Violation::kThrust) << rep.summary();
  EXPECT_NE(rep.worst->message.find("tilt"), std::string::npos) << rep.summary();
  EXPECT_NEAR(rep.max_tilt_deg, std::atan2(18.0, kGravity - 6.0) * 180.0 / M_PI, 1e-9);
  VehicleConfig veh = kVehicle;
  veh.tilt_max_deg = 80.0;
  EXPECT_TRUE(verify(dive, map::PointIndex{}, veh).ok) << verify(dive, map::PointIndex{}, veh).summary();
}

TEST(Verify, BodyRateLimit) {
  // A tight fast turn: constant speed 5 m/s on a circle of radius 0.5 m → yaw rate 10 rad/s > 8.
  // Approximated by a 7th-order piece through the circle's state at both ends.
  State a, b;
  const double w = 10.0, r = 0.5, T = 0.3;
  a.p = {r, 0, 1};
  a.v = {0, r * w, 0};
  a.a = {-r * w * w, 0, 0};
  a.j = {0, -r * w * w * w, 0};
  b.p = {r * std::cos(w * T), r * std::sin(w * T), 1};
  b.v = {-r * w * std::sin(w * T), r * w * std::cos(w * T), 0};
  b.a = -w * w * (b.p - Eigen::Vector3d(0, 0, 1));
  b.j = -w * w * b.v;
  VehicleConfig veh = kVehicle;
  veh.a_max_mps2 = 100;
  veh.j_max_mps3 = 2000;
  veh.thrust_max_mps2 = 100;
  veh.tilt_max_deg = 89.9;
  const VerifyReport rep = verify(Trajectory({traj::min_snap_fixed_time(a, b, T)}), map::PointIndex{}, veh);
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.worst->kind, Violation::kBodyRate) << rep.summary();
  EXPECT_GT(rep.max_body_rate, 8.0);
}

TEST(Verify, ClearanceSkippingIsExact) {
  // Random multi-piece trajectories through a random cloud: skipping must find exactly the same
  // colliding instants as querying every sample.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  map::PointCloud cloud;
  for (int i = 0; i < 3000; ++i) cloud.push_back({10 * u(rng), 4 * u(rng) - 2, 3 * u(rng)});
  const map::PointIndex index(cloud);
  VerifierOptions skip, noskip;
  noskip.clearance_skipping = false;
  skip.check_limits = noskip.check_limits = false;
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<Piece> pieces;
    State s;
    s.p = {0, 0, 1.5};
    for (int k = 0; k < 4; ++k) {
      State e;
      e.p = s.p + Eigen::Vector3d(2.5, u(rng) - 0.5, 0.5 * (u(rng) - 0.5));
      e.v = {2 + u(rng), u(rng) - 0.5, 0};
      pieces.push_back(traj::min_snap_fixed_time(s, e, 1.0 + u(rng)));
      pieces.back().kind = (k % 2) ? PieceKind::kSE3 : PieceKind::kR3;
      s = e;
    }
    const Trajectory t(pieces);
    const VerifyReport a = verify(t, index, kVehicle, skip), b = verify(t, index, kVehicle, noskip);
    EXPECT_EQ(a.counts, b.counts) << trial;
    EXPECT_EQ(a.samples, b.samples);
    EXPECT_LE(a.collision_queries, b.collision_queries);
    ASSERT_EQ(a.worst.has_value(), b.worst.has_value());
    if (a.worst) {
      EXPECT_EQ(a.worst->t, b.worst->t);
      EXPECT_EQ(a.worst->amount, b.worst->amount);
    }
  }
}

TEST(Verify, StopAtFirstViolation) {
  const Trajectory line({quadratic_piece({0, 0, 1}, {7, 0, 0}, {0, 0, 0}, 1.0)});
  VerifierOptions o;
  o.stop_at_first_violation = true;
  const VerifyReport rep = verify(line, map::PointIndex{}, kVehicle, o);
  ASSERT_FALSE(rep.ok);
  EXPECT_EQ(rep.samples, 1);
}

TEST(Verify, OptionsLoadFromYaml) {
  auto node = ConfigNode::parse("verify:\n  safety_margin: 0.05\n  max_step: 0.02\n  check_limits: false\n", "v.yaml");
  ASSERT_TRUE(node.ok());
  auto child = node->child("verify");
  ASSERT_TRUE(child.ok());
  VerifierOptions o;
  ASSERT_TRUE(o.load(*child).ok());
  EXPECT_EQ(o.safety_margin_m, 0.05);
  EXPECT_EQ(o.max_step_m, 0.02);
  EXPECT_FALSE(o.check_limits);
  EXPECT_TRUE(node->finish().ok());
  const Status st = tn::test::load_yaml_status<VerifierOptions>("max_step: -1\n", "v.yaml");
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("max_step"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace tn::verify
