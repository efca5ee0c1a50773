// Simulator: sensor scheduling, hover in the Office, contact reporting when flown into a wall,
// ground plane, determinism, motion-distorted scans, options.
#include <gtest/gtest.h>

#include "../common/options_yaml.hpp"
#include "tn/map/mesh.hpp"
#include "tn/sim/world_sim.hpp"

namespace tn::sim {
namespace {

map::TriangleMesh corridor_room() {
  return map::make_room(map::Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(10, 4, 3)}, 1.0);
}

QuadState hover_at(const Eigen::Vector3d& p, const Eigen::Vector3d& v = Eigen::Vector3d::Zero()) {
  QuadState s;
  s.p = p;
  s.v = v;
  s.thrust_mps2 = kGravity;
  return s;
}

TEST(Simulator, HoverInOfficeEmitsSensorsAtTheirRates) {
  auto mesh = map::load_stl(std::string(TN_SOURCE_DIR) + "/data/worlds/office/office.stl");
  ASSERT_TRUE(mesh.ok()) << mesh.status().to_string();
  VehicleConfig v;
  v.drag_coeff_per_s = 0.1;
  auto sim = Simulator::create(v, SimulatorOptions{}, *mesh, hover_at({8.0, 13.0, 1.3}), 5 * kNsPerSec);
  ASSERT_TRUE(sim.ok()) << sim.status().to_string();
  ASSERT_TRUE(sim->set_command(QuadCommand{kGravity, Eigen::Vector3d::Zero(), true}).ok());
  SimEvents ev;
  ASSERT_TRUE(sim->advance_to(7 * kNsPerSec, ev).ok());
  EXPECT_EQ(sim->now(), 7 * kNsPerSec);
  EXPECT_EQ(ev.imu.size(), 400u);
  EXPECT_EQ(ev.odometry.size(), 200u);
  ASSERT_EQ(ev.lidar.size(), 20u);
  EXPECT_EQ(ev.imu.front().stamp, 5 * kNsPerSec + 5'000'000);
  EXPECT_EQ(ev.imu.back().stamp, 7 * kNsPerSec);
  EXPECT_EQ(ev.lidar.front().stamp, 5 * kNsPerSec + 100'000'000);
  for (std::size_t i = 1; i < ev.imu.size(); ++i) EXPECT_EQ(ev.imu[i].stamp - ev.imu[i - 1].stamp, 5'000'000);
  EXPECT_GT(ev.lidar.front().points.size(), 5000u);  // Office has no ceiling: the upper rays miss
  EXPECT_TRUE(ev.contacts_begun.empty());
  EXPECT_TRUE(sim->contacts().empty());
  EXPECT_LT((sim->state().p - Eigen::Vector3d(8.0, 13.0, 1.3)).norm(), 1e-9);
  EXPECT_NEAR(ev.imu.back().linear_acceleration.z(), kGravity, 0.2);
  EXPECT_FALSE(sim->last_contact_query().contact);
  EXPECT_FALSE(sim->advance_to(6 * kNsPerSec, ev).ok());
}

TEST(Simulator, ReportsContactWhenFlownIntoAWall) {
  VehicleConfig v;
  v.drag_coeff_per_s = 0.0;
  SimulatorOptions o;
  o.lidar_enabled = false;
  // Level flight at 2 m/s towards the wall x = 10 from x = 5.0005 (off the step grid, no ties):
  // the ellipsoid (r = 0.25) touches the wall when the centre passes x = 9.75 (t = 2.37475 s, so
  // the first step in contact is t = 2.375 s) and is through it (no collision response) after
  // x = 10.25 (t = 2.62475 s: the first clear step is 2.625 s).
  auto sim = Simulator::create(v, o, corridor_room(), hover_at({5.0005, 2.0, 1.5}, {2.0, 0, 0}));
  ASSERT_TRUE(sim.ok());
  ASSERT_TRUE(sim->set_command(QuadCommand{kGravity, Eigen::Vector3d::Zero(), true}).ok());
  SimEvents ev;
  ASSERT_TRUE(sim->advance_to(s_to_ns(2.3), ev).ok());
  EXPECT_TRUE(sim->contacts().empty());
  EXPECT_GT(sim->last_contact_query().scale, 1.0);
  ASSERT_TRUE(sim->advance_to(s_to_ns(2.5), ev).ok());
  ASSERT_EQ(ev.contacts_begun.size(), 1u);
  ASSERT_EQ(sim->contacts().size(), 1u);
  EXPECT_TRUE(sim->in_contact());
  const ContactEvent& c = sim->contacts().front();
  EXPECT_EQ(c.begin_ns, s_to_ns(2.375));  // exact to the physics step
  EXPECT_NEAR(c.position.x(), 9.7505, 1e-9);
  EXPECT_NEAR(ev.contacts_begun.front().max_penetration_m, 0.0005, 1e-9);  // at the first step: 0.5 mm
  EXPECT_NEAR(c.point.x(), 10.0, 1e-9);
  EXPECT_NEAR(c.velocity.x(), 2.0, 1e-9);
  EXPECT_EQ(c.end_ns, -1);
  EXPECT_NEAR(c.max_penetration_m, 0.25, 1e-3);  // the centre reached the wall (x = 10 at t = 2.49975 s)
  ASSERT_TRUE(sim->advance_to(s_to_ns(3.0), ev).ok());
  EXPECT_FALSE(sim->in_contact());
  const ContactEvent& done = sim->contacts().front();
  EXPECT_EQ(done.end_ns, s_to_ns(2.625));
  EXPECT_EQ(done.steps, 250);
  EXPECT_GT(done.max_penetration_m, 0.24);
  EXPECT_LT(done.min_scale, 0.05);
}

TEST(Simulator, GroundPlaneHoldsTheVehicleUntilTakeOff) {
  VehicleConfig v;
  SimulatorOptions o;
  o.lidar_enabled = false;
  QuadState s;
  s.p = {2, 2, 0.5};  // dropped from 0.5 m
  auto sim = Simulator::create(v, o, corridor_room(), s);
  ASSERT_TRUE(sim.ok());
  ASSERT_TRUE(sim->set_command(QuadCommand{0, Eigen::Vector3d::Zero(), false}).ok());
  SimEvents ev;
  ASSERT_TRUE(sim->advance_to(2 * kNsPerSec, ev).ok());
  EXPECT_TRUE(sim->on_ground());
  EXPECT_NEAR(sim->state().p.z(), o.ground_rest_height_m, 1e-12);
  EXPECT_TRUE(sim->contacts().empty());  // resting on its legs: the body clears the floor
  EXPECT_NEAR(ev.imu.back().linear_acceleration.z(), kGravity, 0.2);
  ASSERT_TRUE(sim->set_command(QuadCommand{1.5 * kGravity, Eigen::Vector3d::Zero(), true}).ok());
  ev.clear();
  ASSERT_TRUE(sim->advance_to(3 * kNsPerSec, ev).ok());
  EXPECT_FALSE(sim->on_ground());
  EXPECT_GT(sim->state().p.z(), 1.5);
}

TEST(Simulator, DeterministicForTheSameSeedAndCommands) {
  VehicleConfig v;
  SimulatorOptions o;
  o.seed = 99;
  const auto mesh = corridor_room();
  auto a = Simulator::create(v, o, mesh, hover_at({3, 2, 1.2}));
  auto b = Simulator::create(v, o, mesh, hover_at({3, 2, 1.2}));
  ASSERT_TRUE(a.ok() && b.ok());
  SimEvents ea, eb;
  for (int k = 0; k < 10; ++k) {
    const QuadCommand c{kGravity + 0.3 * k, Eigen::Vector3d(0.1 * k, -0.05 * k, 0.2), true};
    ASSERT_TRUE(a->set_command(c).ok());
    ASSERT_TRUE(b->set_command(c).ok());
    ASSERT_TRUE(a->advance_to((k + 1) * 50'000'000, ea).ok());
    ASSERT_TRUE(b->advance_to((k + 1) * 50'000'000, eb).ok());
  }
  ASSERT_EQ(ea.imu.size(), eb.imu.size());
  for (std::size_t i = 0; i < ea.imu.size(); ++i)
    EXPECT_EQ(ea.imu[i].linear_acceleration, eb.imu[i].linear_acceleration);
  ASSERT_EQ(ea.lidar.size(), 5u);
  ASSERT_EQ(ea.lidar.back().points.size(), eb.lidar.back().points.size());
  for (std::size_t i = 0; i < ea.lidar.back().points.size(); ++i)
    ASSERT_EQ(ea.lidar.back().points[i].x, eb.lidar.back().points[i].x);
  EXPECT_EQ(a->state().p, b->state().p);
}

TEST(Simulator, MotionDistortedScansAreStampedAtTheirStart) {
  VehicleConfig v;
  v.drag_coeff_per_s = 0.0;
  SimulatorOptions o;
  o.lidar_motion_distortion = true;
  o.lidar.range_noise_sigma_m = 0.0;
  o.ground_enabled = false;
  auto sim =
      Simulator::create(v, o, map::make_room(map::Aabb{Eigen::Vector3d(-20, -20, -5), Eigen::Vector3d(20, 20, 5)}),
                        hover_at({0, 0, 0}, {5.0, 0, 0}));
  ASSERT_TRUE(sim.ok());
  ASSERT_TRUE(sim->set_command(QuadCommand{kGravity, Eigen::Vector3d::Zero(), true}).ok());
  SimEvents ev;
  ASSERT_TRUE(sim->advance_to(200'000'000, ev).ok());
  ASSERT_EQ(ev.lidar.size(), 2u);
  const LidarScan& s = ev.lidar[1];
  EXPECT_EQ(s.stamp, 100'000'000);
  // Each point, placed from the body pose at its own time, lies on the room's walls.
  for (std::size_t i = 0; i < s.points.size(); i += 97) {
    const double t = ns_to_s(s.stamp + s.time_offset_ns[i]);
    const Eigen::Vector3d w =
        Eigen::Vector3d(5.0 * t, 0, 0) + Eigen::Vector3d(s.points[i].x, s.points[i].y, s.points[i].z);
    const double face = std::min((w - Eigen::Vector3d(-20, -20, -5)).cwiseAbs().minCoeff(),
                                 (w - Eigen::Vector3d(20, 20, 5)).cwiseAbs().minCoeff());
    EXPECT_LT(face, 1e-4) << i;
  }
}

TEST(Simulator, OptionsLoadFromYamlAndRejectUnknownKeys) {
  const char* yaml =
      "seed: 7\n"
      "contact_check: true\n"
      "ground: {enabled: false, z: -1.0}\n"
      "quadrotor: {physics_rate: 2000}\n"
      "lidar: {enabled: true, motion_distortion: true, points_per_scan: 5000, range_max: 30}\n"
      "imu: {rate: 400}\n"
      "odometry: {rate: 50, position_sigma: 0.02}\n";
  const auto o = tn::test::load_yaml<SimulatorOptions>(yaml, "sim.yaml");
  EXPECT_EQ(o.seed, 7);
  EXPECT_FALSE(o.ground_enabled);
  EXPECT_EQ(o.quadrotor.step_ns(), 500'000);
  EXPECT_TRUE(o.lidar_motion_distortion);
  EXPECT_EQ(o.lidar.points_per_scan, 5000);
  EXPECT_DOUBLE_EQ(o.imu.rate_hz, 400);
  EXPECT_DOUBLE_EQ(o.odometry.position_sigma_m, 0.02);
  const Status st = tn::test::load_yaml_status<SimulatorOptions>("lidar: {range_maxx: 3}\n", "sim.yaml");
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("range_maxx"), std::string::npos) << st.message();
}

TEST(Simulator, RejectsBadInputs) {
  map::TriangleMesh bad;
  bad.vertices = {Eigen::Vector3d::Zero()};
  bad.triangles = {Eigen::Vector3i(0, 0, 5)};
  EXPECT_FALSE(Simulator::create(VehicleConfig{}, SimulatorOptions{}, bad, QuadState{}).ok());
  QuadState nan_state;
  nan_state.p.x() = NAN;
  EXPECT_FALSE(Simulator::create(VehicleConfig{}, SimulatorOptions{}, corridor_room(), nan_state).ok());
  SimulatorOptions o;
  o.lidar.range_max_m = -1;
  EXPECT_FALSE(Simulator::create(VehicleConfig{}, o, corridor_room(), QuadState{}).ok());
}

}  // namespace
}  // namespace tn::sim
