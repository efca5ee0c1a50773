// A* and multi-resolution-search benchmarks.
//
//   build-search/bin/bench_search --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// * Synthetic: a 25 × 5 × 1.5 m map with 60 random boxes (seeded), rasterised at the LRM (0.25 m)
//   and HRM (0.08 m) resolutions and inflated by one cell; A* over the whole map, 1 → 24 m along x.
// * Office (if libs/map provides load_stl/sample_surface/build_dual_map): the Office world of Liu et
//   al. 2018, query (8, 13, 1.3) → (28.5, 14, 1.3), window margin 1 m.
// * Thread start: MrSearch on a trivial query (start = goal) with persistent workers, two
//   std::threads per call, and interleaved (no threads): the per-call overhead.
#include <benchmark/benchmark.h>

#include <random>

#include "tn/search/mr_search.hpp"

#if __has_include("tn/map/dual_map.hpp") && __has_include("tn/map/mesh.hpp")
#include "tn/core/vehicle.hpp"
#include "tn/map/dual_map.hpp"
#include "tn/map/mesh.hpp"
#define TN_BENCH_OFFICE 1
#endif

namespace {

using tn::map::VoxelGrid;
using tn::search::AStar;
using tn::search::IndexBox;
using tn::search::MrSearch;
using tn::search::SearchMode;
using tn::search::SearchOptions;

struct Synthetic {
  VoxelGrid lrm, hrm;
  Eigen::Vector3d start{1.0, 2.5, 0.75}, goal{24.0, 2.5, 0.75};
};

const Synthetic& synthetic() {
  static const Synthetic s = [] {
    Synthetic m;
    const Eigen::Vector3d lo(0, 0, 0), hi(25, 5, 1.5);
    VoxelGrid l(lo, hi, 0.25), h(lo, hi, 0.08);
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> ux(2.5, 22.5), uy(0, 5), uz(0, 1.5), us(0.2, 1.0);
    for (int k = 0; k < 60; ++k) {
      const Eigen::Vector3d c(ux(rng), uy(rng), uz(rng));
      const Eigen::Vector3d e(us(rng), us(rng), us(rng));
      for (VoxelGrid* g : {&l, &h}) {
        const tn::map::Index3 a = g->to_index(c - e / 2), b = g->to_index(c + e / 2);
        for (int z = a.z(); z <= b.z(); ++z)
          for (int y = a.y(); y <= b.y(); ++y)
            for (int x = a.x(); x <= b.x(); ++x) g->set(tn::map::Index3(x, y, z), true);
      }
    }
    m.lrm = l.inflated(1);
    m.hrm = h.inflated(1);
    return m;
  }();
  return s;
}

void run_astar(benchmark::State& state, const VoxelGrid& g, const Eigen::Vector3d& s, const Eigen::Vector3d& t,
               const IndexBox& w) {
  AStar a;
  a.reserve(w.num_cells());
  for (auto _ : state) {
    if (!a.start(g, g.to_index(s), g.to_index(t), w, tn::search::SearchBudget{50'000'000}).ok()) {
      state.SkipWithError("start failed");
      return;
    }
    const auto r = a.run();
    benchmark::DoNotOptimize(r);
  }
  state.counters["expanded"] = static_cast<double>(a.expanded());
  state.counters["found"] = a.state() == tn::search::SearchState::kFound;
  state.counters["cost_m"] = a.cost();
  state.counters["ns_per_expansion"] = benchmark::Counter(
      static_cast<double>(a.expanded()), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_AStar_Synthetic_LRS(benchmark::State& state) {
  const auto& m = synthetic();
  run_astar(state, m.lrm, m.start, m.goal, IndexBox::of(m.lrm));
}
BENCHMARK(BM_AStar_Synthetic_LRS)->Unit(benchmark::kMicrosecond);

void BM_AStar_Synthetic_HRS(benchmark::State& state) {
  const auto& m = synthetic();
  run_astar(state, m.hrm, m.start, m.goal, IndexBox::of(m.hrm));
}
BENCHMARK(BM_AStar_Synthetic_HRS)->Unit(benchmark::kMicrosecond);

void run_mr(benchmark::State& state, const VoxelGrid& hrm, const VoxelGrid& lrm, const Eigen::Vector3d& s,
            const Eigen::Vector3d& t, SearchMode mode, bool persistent, double margin) {
  SearchOptions o;
  o.mode = mode;
  o.persistent_workers = persistent;
  o.window_margin_m = margin;
  o.hrs_max_expansions = 50'000'000;
  o.lrs_max_expansions = 50'000'000;
  o.wall_cap_s = 10;
  MrSearch mr(o);
  int lrs_wins = 0, hrs_wins = 0;
  for (auto _ : state) {
    auto d = mr.search(hrm, lrm, s, t);
    if (!d.ok()) {
      state.SkipWithError(d.status().to_string().c_str());
      return;
    }
    lrs_wins += d->winner == tn::search::Winner::kLRS;
    hrs_wins += d->winner == tn::search::Winner::kHRS;
  }
  state.counters["lrs_wins"] = lrs_wins;
  state.counters["hrs_wins"] = hrs_wins;
}

void BM_MrSearch_Synthetic_Parallel(benchmark::State& state) {
  const auto& m = synthetic();
  run_mr(state, m.hrm, m.lrm, m.start, m.goal, SearchMode::kParallel, true, 5.0);
}
BENCHMARK(BM_MrSearch_Synthetic_Parallel)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_MrSearch_Synthetic_Interleaved(benchmark::State& state) {
  const auto& m = synthetic();
  run_mr(state, m.hrm, m.lrm, m.start, m.goal, SearchMode::kInterleaved, true, 5.0);
}
BENCHMARK(BM_MrSearch_Synthetic_Interleaved)->Unit(benchmark::kMicrosecond)->UseRealTime();

// Per-call overhead of the modes: a trivial query (start = goal, one expansion each).
void BM_MrSearch_Trivial(benchmark::State& state) {
  const auto& m = synthetic();
  const SearchMode mode = state.range(0) == 2 ? SearchMode::kInterleaved : SearchMode::kParallel;
  run_mr(state, m.hrm, m.lrm, m.start, m.start, mode, state.range(0) == 0, 0.5);
  state.SetLabel(state.range(0) == 0   ? "parallel, persistent workers"
                 : state.range(0) == 1 ? "parallel, std::thread per call"
                                       : "interleaved");
}
BENCHMARK(BM_MrSearch_Trivial)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

#ifdef TN_BENCH_OFFICE
struct Office {
  bool ok = false;
  std::string error;
  tn::map::DualMap map;
  Eigen::Vector3d start{8.0, 13.0, 1.3}, goal{28.5, 14.0, 1.3};
};

const Office& office() {
  static const Office o = [] {
    Office r;
    auto mesh = tn::map::load_stl(std::string(TN_SOURCE_DIR) + "/data/worlds/office/office.stl");
    if (!mesh.ok()) {
      r.error = mesh.status().to_string();
      return r;
    }
    const tn::map::PointCloud cloud = tn::map::sample_surface(*mesh, 0.05);
    auto dm = tn::map::build_dual_map(cloud, mesh->bounds(), tn::VehicleConfig{});
    if (!dm.ok()) {
      r.error = dm.status().to_string();
      return r;
    }
    r.map = std::move(*dm);
    r.ok = true;
    return r;
  }();
  return o;
}

void office_astar(benchmark::State& state, bool hrs) {
  const Office& o = office();
  if (!o.ok) {
    state.SkipWithError(o.error.c_str());
    return;
  }
  const VoxelGrid& g = hrs ? o.map.hrm : o.map.lrm;
  run_astar(state, g, o.start, o.goal, MrSearch::window_for(g, o.start, o.goal, 1.0));
}
void BM_AStar_Office_LRS(benchmark::State& state) { office_astar(state, false); }
void BM_AStar_Office_HRS(benchmark::State& state) { office_astar(state, true); }
BENCHMARK(BM_AStar_Office_LRS)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_AStar_Office_HRS)->Unit(benchmark::kMicrosecond);

void BM_MrSearch_Office(benchmark::State& state) {
  const Office& o = office();
  if (!o.ok) {
    state.SkipWithError(o.error.c_str());
    return;
  }
  run_mr(state, o.map.hrm, o.map.lrm, o.start, o.goal,
         state.range(0) == 0 ? SearchMode::kParallel : SearchMode::kInterleaved, true, 1.0);
  state.SetLabel(state.range(0) == 0 ? "parallel" : "interleaved");
}
BENCHMARK(BM_MrSearch_Office)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();
#endif

}  // namespace

BENCHMARK_MAIN();
