// Map benchmarks: dual-map build from the Office cloud, PointIndex build, nearest queries.
//   build-*/bin/bench_map --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <random>

#include "tn/map/dual_map.hpp"
#include "tn/map/mesh.hpp"
#include "tn/map/world.hpp"

namespace {

struct Office {
  tn::map::World world;
  tn::map::PointCloud cloud;
};

const Office& office() {
  static const Office o = [] {
    auto w = tn::map::make_office(std::string(TN_SOURCE_DIR) + "/data/worlds/office/office.stl");
    if (!w) {
      std::fprintf(stderr, "bench_map: %s\n", w.status().to_string().c_str());
      std::exit(1);
    }
    Office r{std::move(*w), {}};
    r.cloud = tn::map::sample_surface(r.world.mesh, 0.05);  // once, outside the timed loops
    return r;
  }();
  return o;
}

void BM_DualMapBuildOffice(benchmark::State& state) {
  const Office& o = office();
  const tn::VehicleConfig v;
  for (auto _ : state) {
    auto m = tn::map::build_dual_map(o.cloud, o.world.bounds, v);
    benchmark::DoNotOptimize(m);
  }
  state.counters["points"] = static_cast<double>(o.cloud.size());
}
BENCHMARK(BM_DualMapBuildOffice)->Unit(benchmark::kMillisecond);

void BM_DualMapBuildOfficeMoved(benchmark::State& state) {
  const Office& o = office();
  const tn::VehicleConfig v;
  for (auto _ : state) {
    state.PauseTiming();
    tn::map::PointCloud copy = o.cloud;
    state.ResumeTiming();
    auto m = tn::map::build_dual_map(std::move(copy), o.world.bounds, v);
    benchmark::DoNotOptimize(m);
  }
}
BENCHMARK(BM_DualMapBuildOfficeMoved)->Unit(benchmark::kMillisecond);

// The benchmark query's search region of the published planners: origin (6, 12, 0), 25 x 5 x 1.5 m.
void BM_DualMapBuildOfficeRegion(benchmark::State& state) {
  const Office& o = office();
  const tn::VehicleConfig v;
  const tn::map::Aabb region{Eigen::Vector3d(6, 12, 0), Eigen::Vector3d(31, 17, 1.5)};
  for (auto _ : state) {
    auto m = tn::map::build_dual_map(o.cloud, region, v);
    benchmark::DoNotOptimize(m);
  }
}
BENCHMARK(BM_DualMapBuildOfficeRegion)->Unit(benchmark::kMillisecond);

void BM_InflateHrmOffice(benchmark::State& state) {
  const Office& o = office();
  auto m = tn::map::build_dual_map(o.cloud, o.world.bounds, tn::VehicleConfig{});
  for (auto _ : state) {
    auto g = m->hrm_raw.inflated(1);
    benchmark::DoNotOptimize(g);
  }
  state.counters["cells"] = static_cast<double>(m->hrm_raw.num_cells());
}
BENCHMARK(BM_InflateHrmOffice)->Unit(benchmark::kMillisecond);

void BM_PointIndexBuildOffice(benchmark::State& state) {
  const Office& o = office();
  for (auto _ : state) {
    tn::map::PointIndex idx(o.cloud, 0.25);
    benchmark::DoNotOptimize(idx);
  }
}
BENCHMARK(BM_PointIndexBuildOffice)->Unit(benchmark::kMillisecond);

void BM_SampleOffice(benchmark::State& state) {
  const Office& o = office();
  for (auto _ : state) {
    auto c = tn::map::sample_surface(o.world.mesh, 0.05);
    benchmark::DoNotOptimize(c);
  }
}
BENCHMARK(BM_SampleOffice)->Unit(benchmark::kMillisecond);

void BM_PointIndexNearest(benchmark::State& state) {
  const Office& o = office();
  const tn::map::PointIndex idx(o.cloud, 0.25);
  std::mt19937_64 rng(1);
  std::vector<Eigen::Vector3d> q;
  const auto b = o.world.bounds;
  for (int i = 0; i < 4096; ++i) {
    const Eigen::Vector3d u(static_cast<double>(rng() >> 11) * 0x1.0p-53, static_cast<double>(rng() >> 11) * 0x1.0p-53,
                            static_cast<double>(rng() >> 11) * 0x1.0p-53);
    q.push_back(b.min + u.cwiseProduct(b.size()));
  }
  std::size_t i = 0;
  for (auto _ : state) {
    std::uint32_t k;
    double d;
    benchmark::DoNotOptimize(idx.nearest(q[i++ & 4095], 1.0, k, d));
  }
}
BENCHMARK(BM_PointIndexNearest);

void BM_NearestOccupiedHrm(benchmark::State& state) {
  const Office& o = office();
  auto m = tn::map::build_dual_map(o.cloud, o.world.bounds, tn::VehicleConfig{});
  std::mt19937_64 rng(2);
  std::vector<tn::map::Index3> q;
  const auto s = m->hrm_raw.size();
  for (int i = 0; i < 4096; ++i)
    q.emplace_back(static_cast<int>(rng() % s.x()), static_cast<int>(rng() % s.y()), static_cast<int>(rng() % s.z()));
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(tn::map::nearest_occupied(m->hrm_raw, q[i++ & 4095], 7));
}
BENCHMARK(BM_NearestOccupiedHrm);

void BM_RayHrm(benchmark::State& state) {
  const Office& o = office();
  auto m = tn::map::build_dual_map(o.cloud, o.world.bounds, tn::VehicleConfig{});
  std::mt19937_64 rng(3);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> q;
  const auto b = o.world.bounds;
  auto u = [&] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  for (int i = 0; i < 4096; ++i)
    q.emplace_back(b.min + Eigen::Vector3d(u(), u(), u()).cwiseProduct(b.size()),
                   Eigen::Vector3d(u() - 0.5, u() - 0.5, u() - 0.5));
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& [p, d] = q[i++ & 4095];
    benchmark::DoNotOptimize(tn::map::first_occupied_on_ray(m->hrm_raw, p, d, 0.5));
  }
}
BENCHMARK(BM_RayHrm);

}  // namespace

BENCHMARK_MAIN();
