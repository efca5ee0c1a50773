// tn::sim benchmarks: BVH build on the Office mesh, ray casts, a full LiDAR scan, the ellipsoid
// contact check, one physics step and one simulated second with all sensors.
//   build-sim/bin/bench_sim --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <random>

#include "tn/map/mesh.hpp"
#include "tn/sim/lidar.hpp"
#include "tn/sim/quadrotor.hpp"
#include "tn/sim/raycast.hpp"
#include "tn/sim/world_sim.hpp"

namespace {

const tn::map::TriangleMesh& office_mesh() {
  static const tn::map::TriangleMesh m = [] {
    auto r = tn::map::load_stl(std::string(TN_SOURCE_DIR) + "/data/worlds/office/office.stl");
    if (!r) {
      std::fprintf(stderr, "bench_sim: %s\n", r.status().to_string().c_str());
      std::exit(1);
    }
    return std::move(*r);
  }();
  return m;
}

const tn::sim::MeshBvh& office_bvh() {
  static const tn::sim::MeshBvh b = *tn::sim::MeshBvh::build(office_mesh());
  return b;
}

struct Ray {
  Eigen::Vector3d o, d;
};

// Rays from random points of the planners' search region (origin (6, 12, 0), 25 x 5 x 1.5 m).
const std::vector<Ray>& office_rays() {
  static const std::vector<Ray> rays = [] {
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> ux(6, 31), uy(12, 17), uz(0.2, 1.5);
    std::normal_distribution<double> n;
    std::vector<Ray> r(1 << 16);
    for (auto& ray : r) {
      ray.o = {ux(rng), uy(rng), uz(rng)};
      ray.d = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    }
    return r;
  }();
  return rays;
}

void BM_BvhBuildOffice(benchmark::State& state) {
  const auto& m = office_mesh();
  for (auto _ : state) {
    auto b = tn::sim::MeshBvh::build(m);
    benchmark::DoNotOptimize(b);
  }
  state.counters["triangles"] = static_cast<double>(m.num_triangles());
  state.counters["nodes"] = static_cast<double>(office_bvh().num_nodes());
  state.counters["depth"] = office_bvh().depth();
}
BENCHMARK(BM_BvhBuildOffice)->Unit(benchmark::kMillisecond);

void BM_RaycastOffice(benchmark::State& state) {
  const auto& b = office_bvh();
  const auto& rays = office_rays();
  const double range = static_cast<double>(state.range(0));
  std::size_t i = 0, hits = 0;
  for (auto _ : state) {
    const Ray& r = rays[i++ & (rays.size() - 1)];
    auto h = b.raycast(r.o, r.d, range);
    hits += h.has_value();
    benchmark::DoNotOptimize(h);
  }
  state.SetItemsProcessed(state.iterations());  // items/s = rays/s
  state.counters["hit_fraction"] = static_cast<double>(hits) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_RaycastOffice)->Arg(40)->Arg(1000);

// Ray throughput against the BVH leaf size (max triangles per leaf), range 40 m.
void BM_RaycastOfficeLeafSize(benchmark::State& state) {
  tn::sim::BvhOptions o;
  o.max_leaf_triangles = static_cast<int>(state.range(0));
  const auto b = *tn::sim::MeshBvh::build(office_mesh(), o);
  const auto& rays = office_rays();
  std::size_t i = 0;
  for (auto _ : state) {
    const Ray& r = rays[i++ & (rays.size() - 1)];
    auto h = b.raycast(r.o, r.d, 40.0);
    benchmark::DoNotOptimize(h);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RaycastOfficeLeafSize)->Arg(1)->Arg(2)->Arg(4)->Arg(8);

void BM_LidarScanOffice(benchmark::State& state) {
  const auto& b = office_bvh();
  tn::sim::Lidar lidar;
  tn::sim::LidarScan scan;
  const tn::sim::Pose pose{Eigen::Vector3d(8.0, 13.0, 1.3), Eigen::Quaterniond::Identity()};
  for (auto _ : state) {
    lidar.scan_into(b, pose, 0, scan);
    benchmark::DoNotOptimize(scan.points.data());
  }
  state.SetItemsProcessed(state.iterations() * lidar.options().points_per_scan);
  state.counters["points"] = static_cast<double>(scan.points.size());
}
BENCHMARK(BM_LidarScanOffice)->Unit(benchmark::kMillisecond);

void BM_EllipsoidContactOffice(benchmark::State& state) {
  const auto& b = office_bvh();
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> ux(6, 31), uy(12, 17), uz(0.0, 1.5);
  std::normal_distribution<double> n;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Matrix3d>> poses(1024);
  for (auto& p : poses)
    p = {Eigen::Vector3d(ux(rng), uy(rng), uz(rng)),
         Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix()};
  const Eigen::Vector3d axes(0.25, 0.25, 0.08);
  std::size_t i = 0, contacts = 0;
  for (auto _ : state) {
    const auto& p = poses[i++ & 1023];
    auto c = b.ellipsoid_contact(p.first, p.second, axes);
    contacts += c.contact;
    benchmark::DoNotOptimize(c);
  }
  state.counters["contact_fraction"] = static_cast<double>(contacts) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_EllipsoidContactOffice);

void BM_PhysicsStep(benchmark::State& state) {
  tn::sim::Quadrotor q;
  (void)q.set_command(tn::sim::QuadCommand{tn::kGravity, Eigen::Vector3d(0.1, 0.2, 0.3), true});
  for (auto _ : state) {
    q.rk4_step(1e-3);
    benchmark::DoNotOptimize(q.state());
  }
}
BENCHMARK(BM_PhysicsStep);

// One simulated second in the Office: 1000 physics steps with contact checks, 200 IMU, 100
// odometry samples and 10 LiDAR scans.
void BM_SimulatorOneSecondOffice(benchmark::State& state) {
  tn::sim::QuadState s;
  s.p = {8.0, 13.0, 1.3};
  s.thrust_mps2 = tn::kGravity;
  auto sim = tn::sim::Simulator::create(tn::VehicleConfig{}, tn::sim::SimulatorOptions{}, office_mesh(), s);
  if (!sim) {
    state.SkipWithError(sim.status().to_string().c_str());
    return;
  }
  (void)sim->set_command(tn::sim::QuadCommand{tn::kGravity, Eigen::Vector3d::Zero(), true});
  tn::sim::SimEvents ev;
  for (auto _ : state) {
    ev.clear();
    (void)sim->advance_to(sim->now() + tn::kNsPerSec, ev);
    benchmark::DoNotOptimize(ev.lidar.data());
  }
  state.counters["realtime_factor"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimulatorOneSecondOffice)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
