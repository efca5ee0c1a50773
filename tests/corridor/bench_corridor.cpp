// Corridor generation benchmarks (~2000 obstacle points in the local box).
//
//   build-search/bin/bench_corridor --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// * Point seed in a uniform random cloud: 2000 points in the 3 × 3 × 2 m local box.
// * Line seed through a 0.4 m gap (side walls every 5 cm, wall faces every 10 cm) plus 300 random
//   points (~2.2k points in the box): the situation of the paper's P2 corridor.
// * The Chebyshev ball of the overlap of the two polytopes (the 4-variable LP).
#include <benchmark/benchmark.h>

#include <random>

#include "tn/corridor/corridor.hpp"

namespace {

using tn::corridor::CorridorBuilder;
using tn::map::PointCloud;
using tn::map::PointIndex;

PointCloud uniform(std::mt19937& rng, int n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  std::uniform_real_distribution<double> u(0, 1);
  PointCloud p;
  for (int i = 0; i < n; ++i) {
    p.emplace_back(lo.x() + (hi.x() - lo.x()) * u(rng), lo.y() + (hi.y() - lo.y()) * u(rng),
                   lo.z() + (hi.z() - lo.z()) * u(rng));
  }
  return p;
}

const PointIndex& random_cloud() {
  static const PointIndex idx = [] {
    std::mt19937 rng(1);
    PointCloud p = uniform(rng, 2000, Eigen::Vector3d(-1.5, -1.5, -1.0), Eigen::Vector3d(1.5, 1.5, 1.0));
    // Keep a free pocket of 0.3 m around the seed (the origin).
    std::erase_if(p, [](const Eigen::Vector3d& q) { return q.norm() < 0.3; });
    return PointIndex(std::move(p), 0.25);
  }();
  return idx;
}

const PointIndex& gap_cloud() {
  static const PointIndex idx = [] {
    PointCloud p;
    for (double x = -0.4; x <= 0.4; x += 0.05)  // the gap's side walls, 0.8 m deep along x
      for (double z = -1.0; z <= 1.0; z += 0.05) {
        p.emplace_back(x, -0.2, z);
        p.emplace_back(x, 0.2, z);
      }
    for (double y = -1.5; y <= 1.5; y += 0.1)  // the wall faces around the gap
      for (double z = -1.0; z <= 1.0; z += 0.1) {
        if (std::abs(y) < 0.2) continue;
        p.emplace_back(-0.4, y, z);
        p.emplace_back(0.4, y, z);
      }
    std::mt19937 rng(2);
    for (const auto& q : uniform(rng, 300, Eigen::Vector3d(-2, -1.5, -1), Eigen::Vector3d(2, 1.5, 1))) {
      if (std::abs(q.y()) > 0.3 || std::abs(q.x()) < 0.4) p.push_back(q);
    }
    return PointIndex(std::move(p), 0.25);
  }();
  return idx;
}

/// The timed loop of one corridor build, with its obstacle points considered and planes kept.
template <class Build>
void build_repeatedly(benchmark::State& state, Build build) {
  int planes = 0, considered = 0;
  for (auto _ : state) {
    auto r = build();
    if (!r.ok() || !r->seed_inside) {
      state.SkipWithError("corridor failed");
      return;
    }
    planes = r->num_obstacle_planes;
    considered = r->num_obstacles_considered;
    benchmark::DoNotOptimize(r);
  }
  state.counters["points"] = considered;
  state.counters["planes"] = planes;
}

void BM_PointCorridor(benchmark::State& state) {
  const PointIndex& idx = random_cloud();
  CorridorBuilder b;
  build_repeatedly(state, [&] { return b.point(Eigen::Vector3d::Zero(), idx); });
}
BENCHMARK(BM_PointCorridor)->Unit(benchmark::kMicrosecond);

void BM_LineCorridor(benchmark::State& state) {
  const PointIndex& idx = gap_cloud();
  CorridorBuilder b;
  build_repeatedly(state, [&] { return b.line(Eigen::Vector3d(-0.6, 0, 0.05), Eigen::Vector3d(0.6, 0, -0.05), idx); });
}
BENCHMARK(BM_LineCorridor)->Unit(benchmark::kMicrosecond);

void BM_OverlapBallRadius(benchmark::State& state) {
  CorridorBuilder b;
  auto p1 = b.point(Eigen::Vector3d(-0.9, 0, 0), gap_cloud());
  auto p2 = b.line(Eigen::Vector3d(-0.6, 0, 0.05), Eigen::Vector3d(0.6, 0, -0.05), gap_cloud());
  if (!p1.ok() || !p2.ok()) {
    state.SkipWithError("corridor failed");
    return;
  }
  double r = 0;
  for (auto _ : state) {
    r = tn::corridor::overlap_ball_radius(p1->poly, p2->poly);
    benchmark::DoNotOptimize(r);
  }
  state.counters["radius_m"] = r;
  state.counters["rows"] = p1->poly.num_planes() + p2->poly.num_planes();
}
BENCHMARK(BM_OverlapBallRadius)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
