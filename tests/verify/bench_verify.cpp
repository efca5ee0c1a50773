// Verifier speed: a 20 m multi-piece trajectory against ~100k obstacle points (a synthetic corridor
// sampled at 5 cm, like `tn world` clouds), and a 20.5 m pass through the Office benchmark cloud.
//   bench_verify --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <string>

#include "tn/map/mesh.hpp"
#include "tn/trajectory/lqmt.hpp"
#include "tn/verify/verify.hpp"

namespace {

using tn::traj::Piece;
using tn::traj::State;
using tn::traj::Trajectory;

// Corridor x ∈ [0, 22], y ∈ [−1.2, 1.2], z ∈ [0, 3] (walls, floor, ceiling) plus two pillars.
const tn::map::PointIndex& corridor() {
  static const tn::map::PointIndex index = [] {
    tn::map::PointCloud c;
    const double s = 0.05;
    for (double x = 0; x <= 22 + 1e-9; x += s) {
      for (double z = 0; z <= 3 + 1e-9; z += s) {
        c.push_back({x, -1.2, z});
        c.push_back({x, 1.2, z});
      }
      for (double y = -1.2; y <= 1.2 + 1e-9; y += s) {
        c.push_back({x, y, 0.0});
        c.push_back({x, y, 3.0});
      }
    }
    for (double cx : {8.5, 13.5})  // 0.3 m square pillars on the centre line
      for (double z = 0; z <= 3 + 1e-9; z += s)
        for (double u = -0.15; u <= 0.15 + 1e-9; u += s) {
          c.push_back({cx + u, -0.15, z});
          c.push_back({cx + u, 0.15, z});
          c.push_back({cx - 0.15, u, z});
          c.push_back({cx + 0.15, u, z});
        }
    return tn::map::PointIndex(std::move(c));
  }();
  return index;
}

// 20 m weaving around the pillars: x 1 → 21, y 0 → ±0.6, z 1.5; continuous up to jerk.
Trajectory corridor_trajectory(tn::traj::PieceKind kind) {
  const double xs[] = {1, 6, 8.5, 11, 13.5, 16, 21};
  const double ys[] = {0, 0, 0.65, 0, -0.65, 0, 0};
  std::vector<Piece> pieces;
  State s;
  s.p = {xs[0], ys[0], 1.5};
  for (int k = 1; k < 7; ++k) {
    State e;
    e.p = {xs[k], ys[k], 1.5};
    if (k < 6) e.v = {3.0, 0, 0};
    const double T = (k == 1 || k == 6) ? 2.6 : 1.15 * (xs[k] - xs[k - 1]) / 3.0;
    pieces.push_back(tn::traj::min_snap_fixed_time(s, e, T));
    pieces.back().kind = kind;
    s = e;
  }
  return Trajectory(pieces);
}

void run(benchmark::State& state, const Trajectory& t, const tn::map::PointIndex& index,
         const tn::verify::VerifierOptions& o) {
  const tn::VehicleConfig veh;
  tn::verify::VerifyReport rep;
  for (auto _ : state) {
    rep = tn::verify::verify(t, index, veh, o);
    benchmark::DoNotOptimize(rep.ok);
  }
  state.counters["ok"] = rep.ok;
  state.counters["samples"] = rep.samples;
  state.counters["queries"] = rep.collision_queries;
  state.counters["length_m"] = t.length();
  state.counters["points"] = static_cast<double>(index.points().size());
  state.SetLabel(rep.summary().substr(0, 120));
}

void BM_VerifyCorridorR3(benchmark::State& state) {
  run(state, corridor_trajectory(tn::traj::PieceKind::kR3), corridor(), {});
}
void BM_VerifyCorridorSE3(benchmark::State& state) {
  run(state, corridor_trajectory(tn::traj::PieceKind::kSE3), corridor(), {});
}
void BM_VerifyCorridorR3NoSkipping(benchmark::State& state) {
  tn::verify::VerifierOptions o;
  o.clearance_skipping = false;
  run(state, corridor_trajectory(tn::traj::PieceKind::kR3), corridor(), o);
}
void BM_VerifyCorridorR3Lookahead(benchmark::State& state) {
  tn::verify::VerifierOptions o;
  o.clearance_lookahead_m = static_cast<double>(state.range(0)) / 100.0;
  run(state, corridor_trajectory(tn::traj::PieceKind::kR3), corridor(), o);
}
void BM_VerifyCorridorGeometryOnly(benchmark::State& state) {
  tn::verify::VerifierOptions o;
  o.check_limits = false;
  run(state, corridor_trajectory(tn::traj::PieceKind::kR3), corridor(), o);
}

// Office (Liu et al.'s mpl_ros map), sampled at 5 cm: the LQMT start → goal pass of the benchmark
// query, which ignores obstacles (it is the trajectory the planner checks for colliding segments).
void BM_VerifyOfficeLqmt(benchmark::State& state) {
  static const tn::map::PointIndex* index = []() -> const tn::map::PointIndex* {
    auto mesh = tn::map::load_stl("/work/shared/maps/office.stl");
    if (!mesh.ok()) return nullptr;
    return new tn::map::PointIndex(tn::map::sample_surface(*mesh, 0.05));
  }();
  if (!index) {
    state.SkipWithError("office.stl not available");
    return;
  }
  State a, b;
  a.p = {8.0, 13.0, 1.3};
  b.p = {28.5, 14.0, 1.3};
  auto p = tn::traj::lqmt_feasible(a, b, tn::traj::KinematicLimits{});
  if (!p.ok()) {
    state.SkipWithError(p.status().to_string().c_str());
    return;
  }
  run(state, Trajectory({*p}), *index, {});
}

BENCHMARK(BM_VerifyCorridorR3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VerifyCorridorSE3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VerifyCorridorR3NoSkipping)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VerifyCorridorR3Lookahead)->Arg(10)->Arg(30)->Arg(60)->Arg(100)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VerifyCorridorGeometryOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VerifyOfficeLqmt)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
