// OccupancyMap benchmarks at the default window (20 × 20 × 6 m at 0.08 m: 250 × 250 × 75 cells):
// inserting a 20k-point LiDAR scan (40 m range cap), sliding, snapshots and the planning DualMap.
// BM_Flight*: the same on tn-mapper's settings (24 × 24 × 5 m window, 20 m cap) in the middle of a
// flight through the forest world with the simulator's Mid-360-like LiDAR (flight_maps.hpp).
// BM_FlightIngest: the planner's ingestion of the flight's consecutive maps, from scratch (main's
// code, and this tree's dual_map_from_snapshot) against PlanningMapBuilder's incremental update.
// Apart from BM_FlightIngest's incremental mode (compiled only when tn/map/planning_map.hpp
// exists), this file uses only OccupancyMap's long-standing API, so that it also builds against an
// older tn::map as a baseline.
//   build-*/bin/bench_occupancy --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <malloc.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <random>
#include <vector>

#include "flight_maps.hpp"
#include "legacy_dual_map.hpp"
#include "tn/core/clock.hpp"
#include "tn/map/occupancy.hpp"
#if __has_include("tn/map/planning_map.hpp")
#include "tn/map/planning_map.hpp"
#define TN_BENCH_HAVE_PLANNING_MAP 1
#endif

namespace {

using V3 = Eigen::Vector3d;

// A spinning-LiDAR-like scan (32 beams over ±22.5° × 625 azimuths = 20 000 rays) from `o` in a
// 30 × 30 m hall with a floor 1.5 m below the sensor, no ceiling (upward rays return nothing: they
// are given as points 100 m away, beyond the cap) and a few pillars; returns are ray-cast analytically.
tn::map::PointCloud lidar_scan(const V3& o, double yaw0) {
  tn::map::PointCloud pts;
  pts.reserve(20000);
  const double floor_z = o.z() - 1.5;
  const V3 pillars[] = {{3, 2, 0}, {-4, 5, 0}, {6, -6, 0}, {-7, -3, 0}, {1, -8, 0}};
  for (int b = 0; b < 32; ++b) {
    const double el = (-22.5 + 45.0 * b / 31) * M_PI / 180;
    for (int a = 0; a < 625; ++a) {
      const double az = yaw0 + 2 * M_PI * a / 625;
      const V3 d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      double t = 100.0;
      for (int ax = 0; ax < 2; ++ax)  // hall walls at ±15 m
        if (d[ax] != 0) t = std::min(t, ((d[ax] > 0 ? 15.0 : -15.0) - o[ax]) / d[ax]);
      if (d.z() < 0) t = std::min(t, (floor_z - o.z()) / d.z());
      for (const V3& p : pillars) {  // vertical cylinders of radius 0.4 m
        const double dx = o.x() - p.x(), dy = o.y() - p.y();
        const double A = d.x() * d.x() + d.y() * d.y(), B = 2 * (dx * d.x() + dy * d.y()), C = dx * dx + dy * dy - 0.16;
        const double disc = B * B - 4 * A * C;
        if (A > 0 && disc >= 0) {
          const double tc = (-B - std::sqrt(disc)) / (2 * A);
          if (tc > 0) t = std::min(t, tc);
        }
      }
      pts.push_back(o + t * d);
    }
  }
  return pts;
}

tn::map::OccupancyMap make_map(int early_stop_cells = 0) {
  tn::map::OccupancyOptions o;
  o.ray_early_stop_cells = early_stop_cells;
  auto m = tn::map::OccupancyMap::create(o);
  if (!m) {
    std::fprintf(stderr, "bench_occupancy: %s\n", m.status().to_string().c_str());
    std::exit(1);
  }
  return std::move(*m);
}

// A map that has seen a few scans (steady state).
const tn::map::OccupancyMap& warm_map() {
  static const tn::map::OccupancyMap m = [] {
    tn::map::OccupancyMap r = make_map();
    for (int k = 0; k < 5; ++k) {
      const V3 o(0.1 * k, 0.05 * k, 0.02);
      (void)r.insert_scan(o, lidar_scan(o, 0.01 * k), k);
    }
    return r;
  }();
  return m;
}

// Cells of each state after the warm-up scans.
std::array<std::size_t, 3> census(const tn::map::OccupancyMap& m) {
  const tn::map::OccupancySnapshot s = m.snapshot();
  std::array<std::size_t, 3> c{};
  for (std::size_t w = 0; w < s.known.size(); ++w) {
    c[2] += std::popcount(s.occupied[w]);
    c[0] += std::popcount(s.known[w] & ~s.occupied[w]);
  }
  c[1] = static_cast<std::size_t>(s.dims.prod()) - c[0] - c[2];
  return c;
}

// state.range(0): ray_early_stop_cells (0: exact Amanatides–Woo on every ray).
void BM_InsertScan20k(benchmark::State& state) {
  tn::map::OccupancyMap m = make_map(static_cast<int>(state.range(0)));
  for (int k = 0; k < 5; ++k) {
    const V3 o(0.1 * k, 0.05 * k, 0.02);
    (void)m.insert_scan(o, lidar_scan(o, 0.01 * k), k);
  }
  const auto c = census(m);
  state.counters["free_after_5"] = static_cast<double>(c[0]);
  state.counters["occ_after_5"] = static_cast<double>(c[2]);
  std::vector<V3> origins;
  std::vector<tn::map::PointCloud> scans;
  for (int k = 0; k < 4; ++k) {
    origins.emplace_back(0.03 * k, -0.02 * k, 0.01 * k);
    scans.push_back(lidar_scan(origins.back(), 0.003 * k));
  }
  std::size_t i = 0, visited = 0, updated = 0;
  for (auto _ : state) {
    const std::size_t k = i % scans.size();
    auto st = m.insert_scan(origins[k], scans[k], static_cast<tn::TimeNs>(i));
    visited = st->cells_visited;
    updated = st->cells_updated;
    benchmark::DoNotOptimize(st);
    ++i;
  }
  state.counters["rays"] = 20000;
  state.counters["cells_visited"] = static_cast<double>(visited);
  state.counters["cells_updated"] = static_cast<double>(updated);
}
BENCHMARK(BM_InsertScan20k)->Arg(0)->Arg(1)->Arg(4)->Arg(16)->Unit(benchmark::kMillisecond);

// One cell along x (the common case while flying), back and forth.
void BM_SlideOneCell(benchmark::State& state) {
  tn::map::OccupancyMap m = warm_map();
  int k = 0;
  for (auto _ : state) {
    auto r = m.slide_to(V3((k & 1) ? 0.08 : 0.0, 0.0, 0.0) + V3(0.04, 0.04, 0.04));
    benchmark::DoNotOptimize(r);
    ++k;
  }
}
BENCHMARK(BM_SlideOneCell)->Unit(benchmark::kMicrosecond);

// 0.5 m diagonally on all three axes (6 cells each), back and forth.
void BM_SlideHalfMetreDiagonal(benchmark::State& state) {
  tn::map::OccupancyMap m = warm_map();
  int k = 0;
  for (auto _ : state) {
    auto r = m.slide_to(V3::Constant((k & 1) ? 0.5 : 0.0));
    benchmark::DoNotOptimize(r);
    ++k;
  }
}
BENCHMARK(BM_SlideHalfMetreDiagonal)->Unit(benchmark::kMicrosecond);

void BM_Snapshot(benchmark::State& state) {
  const tn::map::OccupancyMap& m = warm_map();
  tn::map::OccupancySnapshot s;
  m.snapshot(s);
  for (auto _ : state) {
    m.snapshot(s);
    benchmark::DoNotOptimize(s.occupied.data());
  }
  state.counters["bytes"] =
      static_cast<double>(8 * (s.occupied.size() + s.known.size() + s.lrm_occupied.size() + s.lrm_known.size()));
}
BENCHMARK(BM_Snapshot)->Unit(benchmark::kMillisecond);

void BM_ToDualMap(benchmark::State& state) {
  const tn::map::OccupancyMap& m = warm_map();
  const tn::VehicleConfig v;
  std::size_t points = 0;
  for (auto _ : state) {
    auto d = m.to_dual_map(v);
    points = d->points.points().size();
    benchmark::DoNotOptimize(d);
  }
  state.counters["points"] = static_cast<double>(points);
}
BENCHMARK(BM_ToDualMap)->Unit(benchmark::kMillisecond);

void BM_DualMapFromSnapshot(benchmark::State& state) {
  const tn::map::OccupancySnapshot s = warm_map().snapshot();
  const tn::VehicleConfig v;
  for (auto _ : state) {
    auto d = tn::map::dual_map_from_snapshot(s, v);
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_DualMapFromSnapshot)->Unit(benchmark::kMillisecond);

// A forest flight 6 s in (30 scans integrated; the window has slid ~10 times), and the next 8
// scans, not yet inserted.
struct FlightState {
  std::optional<tn::maptest::Flight> flight;
  std::vector<tn::maptest::Flight::Scan> next;
};
FlightState& flight_state() {
  static FlightState f = [] {
    FlightState r;
    auto fl = tn::maptest::Flight::create({});
    if (!fl) {
      std::fprintf(stderr, "bench_occupancy: %s\n", fl.status().to_string().c_str());
      std::exit(1);
    }
    r.flight.emplace(std::move(*fl));
    for (int k = 0; k < 30; ++k) (void)r.flight->step();
    for (int k = 0; k < 8; ++k) r.next.push_back(r.flight->next_scan());
    return r;
  }();
  return f;
}

// Insertion of the flight's next scans (≈ 19.5k returns of 20k rays each; the window stays put).
void BM_FlightInsertScan(benchmark::State& state) {
  FlightState& f = flight_state();
  tn::map::OccupancyMap m = f.flight->map();
  std::size_t i = 0, visited = 0, updated = 0, points = 0;
  for (auto _ : state) {
    const auto& s = f.next[i % f.next.size()];
    auto st = m.insert_scan(s.sensor.p, s.sensor.q, s.points, s.stamp);
    visited = st->cells_visited;
    updated = st->cells_updated;
    points = s.points.size();
    benchmark::DoNotOptimize(st);
    ++i;
  }
  state.counters["points"] = static_cast<double>(points);
  state.counters["cells_visited"] = static_cast<double>(visited);
  state.counters["cells_updated"] = static_cast<double>(updated);
}
BENCHMARK(BM_FlightInsertScan)->Unit(benchmark::kMillisecond);

// The mapper's snapshot of the flight's window (what tn-mapper does before every tn/map).
void BM_FlightSnapshot(benchmark::State& state) {
  const tn::map::OccupancyMap& m = flight_state().flight->map();
  tn::map::OccupancySnapshot s;
  m.snapshot(s);
  for (auto _ : state) {
    m.snapshot(s);
    benchmark::DoNotOptimize(s.occupied.data());
  }
  state.counters["occupied"] = static_cast<double>(s.surface.size() / 3);
}
BENCHMARK(BM_FlightSnapshot)->Unit(benchmark::kMillisecond);

// 40 consecutive snapshots of a forest flight (tn-mapper's settings, 10 Hz, the window sliding
// every few maps), from 3 s in.
struct IngestRecording {
  std::vector<tn::map::OccupancySnapshot> snaps;
  std::size_t slides = 0;
};
const IngestRecording& ingest_recording() {
  static const IngestRecording r = [] {
    IngestRecording rec;
    auto fl = tn::maptest::Flight::create({});
    if (!fl) {
      std::fprintf(stderr, "bench_occupancy: %s\n", fl.status().to_string().c_str());
      std::exit(1);
    }
    for (int k = 0; k < 30; ++k) (void)fl->step();
    for (int k = 0; k < 40; ++k) {
      (void)fl->step();
      rec.snaps.push_back(fl->map().snapshot());
      if (k > 0) rec.slides += rec.snaps[k].origin_cell != rec.snaps[k - 1].origin_cell;
    }
    return rec;
  }();
  return r;
}

// The planner's per-map work on its map thread: a snapshot to the planning DualMap it hands to the
// planning thread (the previous one dropped). The snapshots are played forth and back, so that
// consecutive maps are always neighbours in the flight. Modes: 0 = main's from-scratch build
// (legacy_dual_map.hpp), 1 = dual_map_from_snapshot (from scratch), 2 = PlanningMapBuilder::update
// plus the copy of its map into a recycled map (as tn-planner does now), 3 = mode 0 on fresh memory:
// the previous map is dropped and malloc_trim(0) returns free memory to the OS before each build
// (untimed), so the build pays its page faults, as a from-scratch build does whenever the allocator
// hands it new pages. Counters: the median and max of the per-map times [ms] over all iterations
// (the planner's map_ms; mode 2 also the update alone), points in the last map, slides in the
// recording.
void BM_FlightIngest(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(0));
  const IngestRecording& rec = ingest_recording();
  const std::size_t n = rec.snaps.size();
  const tn::VehicleConfig v;
#ifdef TN_BENCH_HAVE_PLANNING_MAP
  auto builder = tn::map::PlanningMapBuilder::create({});
  if (!builder) {
    state.SkipWithError("PlanningMapBuilder::create failed");
    return;
  }
  (void)builder->update(rec.snaps[0]);  // the steady state: a map already held
#else
  if (mode == 2) {
    state.SkipWithError("no tn/map/planning_map.hpp in this tn::map");
    return;
  }
#endif
  std::optional<tn::map::DualMap> handed;
  std::vector<double> ms, update_ms;  // per map: all the work; mode 2: the update alone
  std::size_t i = 1, points = 0, changed = 0;
  for (auto _ : state) {
    const std::size_t k = i++ % (2 * n - 2);
    const tn::map::OccupancySnapshot& s = rec.snaps[k < n ? k : 2 * n - 2 - k];
    if (mode == 3) {  // untimed: drop the previous map and give free memory back to the OS
      state.PauseTiming();
      handed.reset();
      malloc_trim(0);
      state.ResumeTiming();
    }
    const tn::Stopwatch sw;
    if (mode == 0 || mode == 3) {
      auto d = tn::legacy::legacy_dual_map_from_snapshot(s, v, {});
      handed = std::move(*d);
    } else if (mode == 1) {
      auto d = tn::map::dual_map_from_snapshot(s, v);
      handed = std::move(*d);
    } else {
#ifdef TN_BENCH_HAVE_PLANNING_MAP
      if (!builder->update(s).ok()) state.SkipWithError("update failed");
      update_ms.push_back(sw.elapsed_s() * 1e3);
      changed += builder->last_update().inserted + builder->last_update().removed;
      if (handed) {
        *handed = builder->map();  // the daemon's recycled map: copy-assignment reuses its storage
      } else {
        handed.emplace(builder->map());
      }
#endif
    }
    ms.push_back(sw.elapsed_s() * 1e3);
    points = handed->points.points().size();
    benchmark::DoNotOptimize(handed->hrm.words().data());
  }
  std::sort(ms.begin(), ms.end());
  if (!ms.empty()) {
    state.counters["median_ms"] = ms[ms.size() / 2];
    state.counters["max_ms"] = ms.back();
  }
  if (!update_ms.empty()) {
    std::sort(update_ms.begin(), update_ms.end());
    state.counters["update_median_ms"] = update_ms[update_ms.size() / 2];
    state.counters["changed_points"] = static_cast<double>(changed) / static_cast<double>(update_ms.size());
  }
  state.counters["points"] = static_cast<double>(points);
  state.counters["slides"] = static_cast<double>(rec.slides);
}
BENCHMARK(BM_FlightIngest)->ArgName("mode")->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
