// One MPC cycle (N = 20, dt = 20 ms) and one QP solve (80 variables, cold and warm).
//   build-control/bin/bench_control --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "tn/control/mpc.hpp"
#include "tn/control/qp.hpp"
#include "tn/trajectory/lqmt.hpp"

namespace {
using namespace tn;
using namespace tn::control;

traj::Trajectory gap_like() {
  traj::State a, g, b;
  a.p = {0, 0, 1.5};
  g.p = {2.5, 0, 1.5};
  g.v = {4, 0, 0};
  g.a = {0, 12, 0};
  b.p = {5, 0.6, 1.5};
  return traj::Trajectory({traj::min_snap_fixed_time(a, g, 1.3), traj::min_snap_fixed_time(g, b, 1.3)});
}

void BM_MpcCycle(benchmark::State& state) {
  MpcOptions mo;
  mo.horizon = static_cast<int>(state.range(0));
  auto mpc = Mpc::create(VehicleConfig{}, mo);
  const traj::Trajectory tr = gap_like();
  mpc->set_reference(tr, 0, 0.0);
  int i = 0;
  long iters = 0, cycles = 0;
  for (auto _ : state) {
    const double t = (i % 250) * 0.01;
    VehicleState s;
    s.p = tr.position(t) + Eigen::Vector3d(0.03, -0.02, 0.01);
    s.v = tr.velocity(t);
    const MpcCommand c = mpc->compute(s, tn::s_to_ns(i * 0.01));
    benchmark::DoNotOptimize(c.thrust_mps2);
    iters += c.qp.iterations;
    ++cycles;
    ++i;
  }
  state.counters["qp_iters"] = static_cast<double>(iters) / std::max(1L, cycles);
}
BENCHMARK(BM_MpcCycle)->Arg(20)->Arg(40)->Unit(benchmark::kMicrosecond);

void BM_QpSolve(benchmark::State& state) {
  const int n = 80;
  srand(1);
  Eigen::MatrixXd M = Eigen::MatrixXd::Random(n, n);
  const Eigen::MatrixXd H = M * M.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd g = 50.0 * Eigen::VectorXd::Random(n);
  const Eigen::VectorXd lb = Eigen::VectorXd::Constant(n, -0.2), ub = Eigen::VectorXd::Constant(n, 0.2);
  QpSolver qp(n);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  const bool warm = state.range(0) != 0;
  qp.solve(H, g, lb, ub, x);
  long iters = 0, solves = 0;
  // Warm: alternate between g and a nearby g' (as consecutive MPC cycles do) from the last solution.
  const Eigen::VectorXd g2 = g + 1.0 * Eigen::VectorXd::Random(n);
  int k = 0;
  for (auto _ : state) {
    if (!warm) x.setZero();
    const QpResult r = qp.solve(H, (k++ % 2) ? g2 : g, lb, ub, x);
    iters += r.iterations;
    ++solves;
    benchmark::DoNotOptimize(r.objective);
  }
  state.counters["iters"] = static_cast<double>(iters) / std::max(1L, solves);
}
BENCHMARK(BM_QpSolve)->Arg(0)->Arg(1)->ArgNames({"warm"})->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
