// Benchmarks of libs/optim. Run: build/bin/bench_optim --benchmark_repetitions=5 --benchmark_report_aggregates_only
#include <benchmark/benchmark.h>

#include "../../tests/optim/scenes.hpp"

namespace tn::optim {
namespace {

/// The timed loop of a full solve, with the last solve's iterations, evaluations and convergence.
void solve_repeatedly(benchmark::State& state, const OptimProblem& p) {
  OptimSummary last;
  for (auto _ : state) {
    const OptimResult r = optimize(p);
    benchmark::DoNotOptimize(r.traj.size());
    last = r.summary;
  }
  state.counters["iters"] = last.iterations;
  state.counters["evals"] = last.evaluations;
  state.counters["converged"] = last.converged;
}

/// The timed loop of one cost-and-gradient evaluation at the initial guess.
void evaluate_cost_repeatedly(benchmark::State& state, const OptimProblem& p) {
  TrajectoryOptimizer opt;
  if (!opt.setup(p, OptimOptions{}).ok()) state.SkipWithError("setup");
  Eigen::VectorXd x = opt.initial_x(), g(opt.dimension());
  for (auto _ : state) benchmark::DoNotOptimize(opt.cost(x, g));
}

void BM_SE3_Slot(benchmark::State& state) { solve_repeatedly(state, test::SlotScene().problem(traj::PieceKind::kSE3)); }
BENCHMARK(BM_SE3_Slot)->Unit(benchmark::kMillisecond);

void BM_SE3_Slot_FreeEnds(benchmark::State& state) {
  OptimProblem p = test::SlotScene().problem(traj::PieceKind::kSE3);
  p.free_head_vaj = p.free_tail_vaj = true;
  solve_repeatedly(state, p);
}
BENCHMARK(BM_SE3_Slot_FreeEnds)->Unit(benchmark::kMillisecond);

void BM_SE3_NarrowSlot_121(benchmark::State& state) {
  test::SlotScene scene;
  scene.half_width = 0.15;  // 0.30 m: needs a real roll
  OptimProblem p = scene.problem(traj::PieceKind::kSE3);
  p.pieces_per_corridor = {1, 2, 1};
  solve_repeatedly(state, p);
}
BENCHMARK(BM_SE3_NarrowSlot_121)->Unit(benchmark::kMillisecond);

void BM_R3_TenBoxes(benchmark::State& state) { solve_repeatedly(state, test::bent_corridor_problem()); }
BENCHMARK(BM_R3_TenBoxes)->Unit(benchmark::kMillisecond);

void BM_CostEval_SE3(benchmark::State& state) {
  evaluate_cost_repeatedly(state, test::SlotScene().problem(traj::PieceKind::kSE3));
}
BENCHMARK(BM_CostEval_SE3)->Unit(benchmark::kMicrosecond);

void BM_CostEval_R3_TenBoxes(benchmark::State& state) {
  evaluate_cost_repeatedly(state, test::bent_corridor_problem());
}
BENCHMARK(BM_CostEval_R3_TenBoxes)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace tn::optim

BENCHMARK_MAIN();
