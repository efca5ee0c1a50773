// LiDAR, IMU and odometry models: counts, FOV, range cap, noise statistics, extrinsics, determinism.
#include <gtest/gtest.h>

#include <cmath>

#include "../common/options_yaml.hpp"
#include "tn/map/mesh.hpp"
#include "tn/sim/imu.hpp"
#include "tn/sim/lidar.hpp"
#include "tn/sim/odometry.hpp"
#include "tn/sim/pose.hpp"

namespace tn::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

MeshBvh room(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  auto b = MeshBvh::build(map::make_room(map::Aabb{lo, hi}, 1.0));
  EXPECT_TRUE(b.ok());
  return std::move(*b);
}

struct Stats {
  double mean = 0, stddev = 0;
};
Stats stats(const std::vector<double>& x) {
  Stats s;
  for (double v : x) s.mean += v;
  s.mean /= x.size();
  for (double v : x) s.stddev += (v - s.mean) * (v - s.mean);
  s.stddev = std::sqrt(s.stddev / (x.size() - 1));
  return s;
}

TEST(Lidar, ClosedRoomReturnsEveryRayWithinTheFov) {
  const MeshBvh world = room({-6, -5, -3}, {7, 4, 5});
  Lidar lidar;
  const Pose body{Eigen::Vector3d(0.5, 0.2, 1.0), Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()))};
  const LidarScan scan = lidar.scan(world, body, 123);
  EXPECT_EQ(scan.stamp, 123);
  EXPECT_EQ(scan.rays_fired, 20000u);
  ASSERT_EQ(scan.points.size(), 20000u);
  ASSERT_EQ(scan.time_offset_ns.size(), 20000u);
  int octants[8] = {0};
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const auto& p = scan.points[i];
    const double r = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    const double el = std::asin(p.z / r);
    EXPECT_GE(el, -7.0 * kDeg - 1e-5);
    EXPECT_LE(el, 52.0 * kDeg + 1e-5);
    EXPECT_GE(p.intensity, 0.0f);
    EXPECT_LE(p.intensity, 100.0f);
    const double az = std::atan2(p.y, p.x);
    octants[static_cast<int>(std::floor((az + M_PI) / (M_PI / 4))) % 8]++;
    if (i > 0) {
      EXPECT_GE(scan.time_offset_ns[i], scan.time_offset_ns[i - 1]);
    }
  }
  EXPECT_LT(scan.time_offset_ns.back(), 100'000'000u);
  for (int o : octants) EXPECT_GT(o, 20000 / 8 * 0.9);  // uniform in azimuth
}

TEST(Lidar, RangeCapAndBlindZone) {
  // Walls at 30 m along ±y, 60 m along ±x; floor 5 m below, ceiling 20 m above.
  const MeshBvh world = room({-60, -30, -5}, {60, 30, 20});
  LidarOptions o;
  o.range_max_m = 40.0;
  o.range_noise_sigma_m = 0.0;
  Lidar lidar(o);
  const LidarScan scan = lidar.scan(world, Pose{}, 0);
  EXPECT_GT(scan.points.size(), 1000u);
  EXPECT_LT(scan.points.size(), 20000u);
  for (const auto& p : scan.points) EXPECT_LE(std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z), 40.0f + 1e-4f);
  // Everything within 0.1 m is dropped.
  const MeshBvh tiny = room({-0.05, -0.05, -0.05}, {0.05, 0.05, 0.05});
  EXPECT_TRUE(lidar.scan(tiny, Pose{}, 0).points.empty());
}

TEST(Lidar, RangeNoiseIsGaussianWithTheConfiguredSigma) {
  const MeshBvh world = room({-8, -8, -4}, {8, 8, 6});
  LidarOptions noisy;
  noisy.range_noise_sigma_m = 0.02;
  LidarOptions exact = noisy;
  exact.range_noise_sigma_m = 0.0;
  Lidar a(noisy), b(exact);
  const Pose body{Eigen::Vector3d(1, -2, 0.5), Eigen::Quaterniond::Identity()};
  const LidarScan sa = a.scan(world, body, 0), sb = b.scan(world, body, 0);
  ASSERT_EQ(sa.points.size(), sb.points.size());
  std::vector<double> err;
  for (std::size_t i = 0; i < sa.points.size(); ++i) {
    const auto &p = sa.points[i], &q = sb.points[i];
    err.push_back(std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z) -
                  std::sqrt(double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z));
  }
  const Stats s = stats(err);
  EXPECT_LT(std::abs(s.mean), 4 * 0.02 / std::sqrt(err.size()));
  EXPECT_NEAR(s.stddev, 0.02, 0.02 * 0.03);
}

TEST(Lidar, DeterministicPerSeedAndThePatternMovesBetweenScans) {
  const MeshBvh world = room({-5, -5, -2}, {5, 5, 3});
  LidarOptions o;
  o.seed = 42;
  Lidar a(o), b(o);
  o.seed = 43;
  Lidar c(o);
  const LidarScan s1 = a.scan(world, Pose{}, 0), s2 = b.scan(world, Pose{}, 0), s3 = c.scan(world, Pose{}, 0);
  ASSERT_EQ(s1.points.size(), s2.points.size());
  bool same = true, differ_seed = false;
  for (std::size_t i = 0; i < s1.points.size(); ++i) {
    same = same && s1.points[i].x == s2.points[i].x && s1.points[i].y == s2.points[i].y &&
           s1.points[i].z == s2.points[i].z && s1.points[i].intensity == s2.points[i].intensity;
    differ_seed = differ_seed || s1.points[i].x != s3.points[i].x;
  }
  EXPECT_TRUE(same);
  EXPECT_TRUE(differ_seed);
  // Coverage improves over scans: probe directions in the FOV find a nearer ray in the union of
  // scans 0..3 than in scan 0 alone (the lattice moves between scans).
  Rng probe_rng(5);
  double d_one = 0, d_four = 0;
  const double z0 = std::sin(-7 * kDeg), z1 = std::sin(52 * kDeg);
  for (int p = 0; p < 200; ++p) {
    const double z = z0 + (z1 - z0) * probe_rng.uniform();
    const double az = 2 * M_PI * probe_rng.uniform();
    const Eigen::Vector3d q(std::sqrt(1 - z * z) * std::cos(az), std::sqrt(1 - z * z) * std::sin(az), z);
    double best1 = 1e9, best4 = 1e9;
    for (std::uint64_t k = 0; k < 4; ++k)
      for (int j = 0; j < 20000; ++j) {
        const double d = (a.ray_direction(k, j) - q).squaredNorm();
        if (k == 0) best1 = std::min(best1, d);
        best4 = std::min(best4, d);
      }
    d_one += std::sqrt(best1);
    d_four += std::sqrt(best4);
  }
  EXPECT_LT(d_four, 0.7 * d_one);
  EXPECT_EQ(a.next_scan_index(), 1u);
}

TEST(Lidar, ExtrinsicAndPosePlacePointsOnTheMesh) {
  const Eigen::Vector3d lo(-4, -3, -1), hi(5, 6, 3);
  const MeshBvh world = room(lo, hi);
  LidarOptions o;
  o.range_noise_sigma_m = 0.0;
  o.translation_m = {0.1, -0.05, 0.2};
  o.rpy_deg = {180.0, 20.0, 45.0};  // mounted upside down, pitched and turned
  Lidar lidar(o);
  const Pose body{Eigen::Vector3d(0.3, 1.0, 0.7),
                  Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()))};
  const Pose sensor = body * o.extrinsic();
  const LidarScan scan = lidar.scan(world, body, 0);
  ASSERT_EQ(scan.points.size(), 20000u);
  int on_floor = 0;
  for (const auto& p : scan.points) {
    const Eigen::Vector3d w = sensor.transform(Eigen::Vector3d(p.x, p.y, p.z));
    const double face = std::min({(w - lo).cwiseAbs().minCoeff(), (w - hi).cwiseAbs().minCoeff()});
    EXPECT_LT(face, 1e-5);
    on_floor += std::abs(w.z() - lo.z()) < 1e-5;
  }
  EXPECT_GT(on_floor, 100);  // upside down: the "upward" FOV now sees the floor
}

TEST(Lidar, MotionDistortionCastsEachRayFromItsOwnPose) {
  const MeshBvh world = room({-10, -10, -2}, {10, 10, 3});
  LidarOptions o;
  o.range_noise_sigma_m = 0.0;
  Lidar still(o), moving(o), fixed_fn(o);
  const Pose p0{};
  const LidarScan a = still.scan(world, p0, 1000);
  const LidarScan b = fixed_fn.scan(
      world, [&](TimeNs) { return p0; }, 1000);
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) ASSERT_EQ(a.points[i].x, b.points[i].x);
  // Moving at 5 m/s along x: the last rays are cast ~0.5 m further on.
  const LidarScan c = moving.scan(
      world,
      [&](TimeNs t) {
        return Pose{Eigen::Vector3d(5.0 * ns_to_s(t - 1000), 0, 0), Eigen::Quaterniond::Identity()};
      },
      1000);
  ASSERT_EQ(c.points.size(), a.points.size());
  const std::size_t last = c.points.size() - 1;
  const Eigen::Vector3d body_at_last(5.0 * c.time_offset_ns[last] * 1e-9, 0, 0);
  const Eigen::Vector3d w = body_at_last + Eigen::Vector3d(c.points[last].x, c.points[last].y, c.points[last].z);
  const auto truth = world.raycast(body_at_last, moving.ray_direction(0, static_cast<int>(last)));
  ASSERT_TRUE(truth);
  EXPECT_LT((w - truth->point).norm(), 1e-4);
}

TEST(Lidar, OptionsLoadAndReject) {
  const auto o = tn::test::load_yaml<LidarOptions>(
      "range_max: 30\npoints_per_scan: 1000\nextrinsic:\n  translation: [0, 0, 0.1]\n  rpy: [180, 0, 0]\n", "l.yaml");
  EXPECT_EQ(o.points_per_scan, 1000);
  EXPECT_DOUBLE_EQ(o.range_max_m, 30.0);
  EXPECT_DOUBLE_EQ(o.translation_m.z(), 0.1);
  auto bad = ConfigNode::parse("vertical_min: 60\nvertical_max: 50\n", "l.yaml");
  ASSERT_TRUE(bad.ok());
  LidarOptions o2;
  EXPECT_FALSE(o2.load(*bad).ok());
  EXPECT_FALSE(Lidar::create(o2).ok());
}

TEST(Imu, HoverReadsPlusGOnBodyZWithTheConfiguredNoise) {
  ImuOptions o;
  o.gyro_bias_random_walk = 0.0;
  o.accel_bias_random_walk = 0.0;
  Imu imu(o);
  QuadState s;  // level, at rest
  std::vector<double> ax, az, gx;
  for (int i = 0; i < 4000; ++i) {
    const ImuSample m = imu.sample(s, Eigen::Vector3d::Zero(), i * o.period_ns());
    ax.push_back(m.linear_acceleration.x());
    az.push_back(m.linear_acceleration.z());
    gx.push_back(m.angular_velocity.x());
  }
  const double sa = o.accel_noise_density * std::sqrt(o.rate_hz), sg = o.gyro_noise_density * std::sqrt(o.rate_hz);
  EXPECT_NEAR(stats(az).mean, kGravity, 4 * sa / std::sqrt(4000.0));
  EXPECT_NEAR(stats(ax).mean, 0.0, 4 * sa / std::sqrt(4000.0));
  EXPECT_NEAR(stats(ax).stddev, sa, 0.05 * sa);
  EXPECT_NEAR(stats(gx).stddev, sg, 0.05 * sg);
}

TEST(Imu, SpecificForceIsRotatedIntoTheBodyFrame) {
  ImuOptions o;
  o.gyro_noise_density = o.accel_noise_density = o.gyro_bias_random_walk = o.accel_bias_random_walk = 0.0;
  Imu imu(o);
  QuadState s;
  s.q = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));  // body y points up
  s.w = {0.1, 0.2, 0.3};
  const ImuSample m = imu.sample(s, Eigen::Vector3d(1.0, 0, 0), 0);
  EXPECT_LT((m.linear_acceleration - Eigen::Vector3d(1.0, kGravity, 0)).norm(), 1e-12);
  EXPECT_LT((m.angular_velocity - s.w).norm(), 1e-15);
  // Free fall reads zero.
  const ImuSample f = imu.sample(QuadState{}, Eigen::Vector3d(0, 0, -kGravity), 5'000'000);
  EXPECT_LT(f.linear_acceleration.norm(), 1e-12);
}

TEST(Imu, BiasRandomWalkGrowsAsSqrtTimeAndIsDeterministic) {
  ImuOptions o;
  o.seed = 77;
  std::vector<double> finals;
  for (int run = 0; run < 200; ++run) {
    o.seed = 1000 + run;
    Imu imu(o);
    for (int i = 0; i < 200; ++i) (void)imu.sample(QuadState{}, Eigen::Vector3d::Zero(), i * o.period_ns());
    finals.push_back(imu.accel_bias().x());
  }
  // 200 samples at 200 Hz: σ_b = 0.006·√(1 s) (the first sample walks by the nominal period too).
  EXPECT_NEAR(stats(finals).stddev, o.accel_bias_random_walk, 0.25 * o.accel_bias_random_walk);
  ImuOptions d;
  Imu a(d), b(d);
  for (int i = 0; i < 10; ++i) {
    const auto ma = a.sample(QuadState{}, Eigen::Vector3d::Zero(), i * d.period_ns());
    const auto mb = b.sample(QuadState{}, Eigen::Vector3d::Zero(), i * d.period_ns());
    EXPECT_EQ(ma.linear_acceleration, mb.linear_acceleration);
    EXPECT_EQ(ma.angular_velocity, mb.angular_velocity);
  }
}

TEST(Odometry, NoiseMatchesTheConfiguredSigmas) {
  OdometryOptions o;
  Odometry odom(o);
  QuadState s;
  s.p = {1, 2, 3};
  s.v = {0.5, 0, 0};
  s.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
  std::vector<double> px, vy, th_x;
  for (int i = 0; i < 5000; ++i) {
    const OdometrySample m = odom.sample(s, i * o.period_ns());
    px.push_back(m.position.x() - s.p.x());
    vy.push_back(m.linear_velocity.y() - s.v.y());
    const Eigen::AngleAxisd e(m.orientation * s.q.conjugate());  // world-frame error rotation
    th_x.push_back((e.angle() * e.axis()).x());
    if (i == 0) {
      EXPECT_DOUBLE_EQ(m.pose_variance[0], 1e-4);
      EXPECT_NEAR(m.pose_variance[3], std::pow(0.2 * kDeg, 2), 1e-15);
      EXPECT_DOUBLE_EQ(m.twist_variance[0], 4e-4);
    }
  }
  EXPECT_NEAR(stats(px).stddev, 0.01, 0.0005);
  EXPECT_NEAR(stats(vy).stddev, 0.02, 0.001);
  EXPECT_NEAR(stats(th_x).stddev, 0.2 * kDeg, 0.05 * 0.2 * kDeg);
  EXPECT_NEAR(stats(px).mean, 0.0, 4 * 0.01 / std::sqrt(5000.0));
}

TEST(Odometry, DeterministicPerSeedAndExactWithoutNoise) {
  OdometryOptions o;
  Odometry a(o), b(o);
  QuadState s;
  s.p = {3, 2, 1};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(a.sample(s, i).position, b.sample(s, i).position);
  OdometryOptions z;
  z.position_sigma_m = z.velocity_sigma_mps = z.attitude_sigma_deg = z.angular_velocity_sigma_radps = 0;
  Odometry c(z);
  const auto m = c.sample(s, 0);
  EXPECT_EQ(m.position, s.p);
  EXPECT_EQ(m.orientation.coeffs(), s.q.coeffs());
}

}  // namespace
}  // namespace tn::sim
