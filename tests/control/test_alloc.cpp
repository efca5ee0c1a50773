// After warm-up neither the QP solver nor an MPC cycle allocates: global operator new is counted.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include "../common/count_allocations.hpp"
#include "tn/control/mpc.hpp"
#include "tn/control/qp.hpp"
#include "tn/trajectory/lqmt.hpp"

namespace tn::control {
namespace {

TEST(NoAllocation, QpSolve) {
  const int n = 80;
  std::mt19937 rng(5);
  Eigen::MatrixXd M = Eigen::MatrixXd::Random(n, n);
  const Eigen::MatrixXd H = M * M.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd g = 50.0 * Eigen::VectorXd::Random(n);
  const Eigen::VectorXd lb = Eigen::VectorXd::Constant(n, -0.2), ub = Eigen::VectorXd::Constant(n, 0.2);
  QpSolver qp(n);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  ASSERT_EQ(qp.solve(H, g, lb, ub, x).status, QpStatus::kSolved);
  x.setZero();
  const long before = tn::test::allocations.load();
  const QpResult r = qp.solve(H, g, lb, ub, x);  // cold start again: many active-set changes
  const long after = tn::test::allocations.load();
  EXPECT_EQ(r.status, QpStatus::kSolved);
  EXPECT_GT(r.iterations, 1);
  EXPECT_EQ(after - before, 0);
  void* probe = ::operator new(64);  // the counter works
  ::operator delete(probe);
  EXPECT_EQ(tn::test::allocations.load() - after, 1);
}

TEST(NoAllocation, QpSolveWithGeneralConstraints) {
  const int n = 20, m = 6;
  Eigen::MatrixXd M = Eigen::MatrixXd::Random(n, n);
  const Eigen::MatrixXd H = M * M.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd g = 20.0 * Eigen::VectorXd::Random(n);
  const Eigen::VectorXd lb = Eigen::VectorXd::Constant(n, -1), ub = Eigen::VectorXd::Constant(n, 1);
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(m, n);
  const Eigen::VectorXd lA = Eigen::VectorXd::Constant(m, -0.3), uA = Eigen::VectorXd::Constant(m, 0.3);
  QpSolver qp(n, m);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  ASSERT_EQ(qp.solve(H, g, lb, ub, A, lA, uA, x).status, QpStatus::kSolved);
  x.setZero();
  const long before = tn::test::allocations.load();
  const QpResult r = qp.solve(H, g, lb, ub, A, lA, uA, x);
  EXPECT_EQ(tn::test::allocations.load() - before, 0);
  EXPECT_EQ(r.status, QpStatus::kSolved);
}

TEST(NoAllocation, MpcCycle) {
  const VehicleConfig veh{};
  auto mpc = Mpc::create(veh);
  ASSERT_TRUE(mpc.ok());
  traj::State a, b;
  a.p = {0, 0, 1.5};
  b.p = {5, 1, 2};
  const traj::Trajectory tr({traj::min_snap_fixed_time(a, b, 2.5)});
  mpc->set_reference(tr, 0, 0.0);
  VehicleState s;
  s.p = {0.1, -0.1, 1.4};
  for (int i = 0; i < 5; ++i) (void)mpc->compute(s, i * 10'000'000);
  const long before = tn::test::allocations.load();
  for (int i = 5; i < 100; ++i) {
    s.p = tr.position(i * 0.01) + Eigen::Vector3d(0.02, 0, 0);
    s.v = tr.velocity(i * 0.01);
    const MpcCommand c = mpc->compute(s, i * 10'000'000);
    ASSERT_TRUE(c.valid);
  }
  EXPECT_EQ(tn::test::allocations.load() - before, 0);
  // Setting a reference of no more pieces than before does not allocate either.
  const long b2 = tn::test::allocations.load();
  mpc->set_reference(tr, 0, 0.0);
  EXPECT_EQ(tn::test::allocations.load() - b2, 0);
}

}  // namespace
}  // namespace tn::control
