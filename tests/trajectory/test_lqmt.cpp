#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tn/trajectory/lqmt.hpp"
#include "tn/trajectory/poly.hpp"

namespace tn::traj {
namespace {

State random_state(std::mt19937_64& rng, double pos_scale) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  State s;
  s.p = pos_scale * Eigen::Vector3d(u(rng), u(rng), u(rng));
  s.v = 3 * Eigen::Vector3d(u(rng), u(rng), u(rng));
  s.a = 5 * Eigen::Vector3d(u(rng), u(rng), u(rng));
  s.j = 20 * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return s;
}

// "Exact" up to round-off: the tolerance is eps-level relative to the magnitude of the terms
// Σ_k |c_k|·k!/(k−d)!·t^(k−d) that Horner's scheme adds up at local time t (they cancel when a
// short piece moves far, or a long one starts with a large jerk).
void expect_state_near(const Piece& piece, double t, const State& want) {
  for (int d = 0; d <= 3; ++d) {
    double scale = 0.0;
    for (int axis = 0; axis < 3; ++axis) {
      for (int k = d; k < kNumCoeffs; ++k) {
        double f = 1.0;
        for (int m = 0; m < d; ++m) f *= k - m;
        scale += std::abs(piece.coeffs(axis, k)) * f * std::pow(t, k - d);
      }
    }
    const Eigen::Vector3d& w = d == 0 ? want.p : d == 1 ? want.v : d == 2 ? want.a : want.j;
    EXPECT_LE((piece.derivative(t, d) - w).norm(), 1e-13 * scale + 1e-14)
        << "derivative " << d << " at t = " << t << ": " << piece.derivative(t, d).transpose() << " vs "
        << w.transpose();
  }
}

TEST(Lqmt, FixedTimeMeetsBoundaryStatesExactly) {
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 100; ++trial) {
    const State a = random_state(rng, 50), b = random_state(rng, 50);
    const double T = 0.2 + 5.0 * (trial % 10) / 10.0;
    const Piece p = min_snap_fixed_time(a, b, T);
    EXPECT_EQ(p.duration, T);
    EXPECT_EQ(p.kind, PieceKind::kR3);
    expect_state_near(p, 0.0, a);
    expect_state_near(p, T, b);
  }
}

TEST(Lqmt, ClosedFormCostMatchesIntegratedSnap) {
  std::mt19937_64 rng(2);
  LqmtOptions opts;
  opts.rho = 37.0;
  for (int trial = 0; trial < 50; ++trial) {
    const State a = random_state(rng, 10), b = random_state(rng, 10);
    const LqmtCost J = lqmt_cost(a, b, opts);
    for (double T : {0.3, 1.0, 2.5, 7.0}) {
      const double integrated = snap_cost(min_snap_fixed_time(a, b, T));
      EXPECT_NEAR(J.snap_cost(T), integrated, 1e-8 * integrated);
      EXPECT_NEAR(J(T), integrated + opts.rho * T, 1e-8 * (integrated + opts.rho * T));
      const double h = 1e-6 * T;
      EXPECT_NEAR(J.derivative(T), (J(T + h) - J(T - h)) / (2 * h), 1e-5 * (1 + std::abs(J.derivative(T))));
    }
  }
}

TEST(Lqmt, OptimalTimeBeatsABruteForceTimeSearch) {
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 60; ++trial) {
    const State a = random_state(rng, 20), b = random_state(rng, 20);
    LqmtOptions opts;
    opts.rho = std::pow(10.0, -1.0 + 4.0 * (trial % 6) / 5.0);  // 0.1 .. 1000
    auto piece = lqmt(a, b, opts);
    ASSERT_TRUE(piece.ok()) << piece.status().to_string();
    const double Tstar = piece->duration;
    const LqmtCost J = lqmt_cost(a, b, opts);
    const double Jstar = snap_cost(*piece) + opts.rho * Tstar;
    EXPECT_NEAR(Jstar, J(Tstar), 1e-8 * Jstar);
    double grid_best = 1e300, grid_T = 0;
    for (double T = 0.01; T < 100.0; T *= 1.0005) {  // dense log grid, ~18k durations
      const double v = J(T);
      if (v < grid_best) {
        grid_best = v;
        grid_T = T;
      }
    }
    EXPECT_LE(Jstar, grid_best * (1 + 1e-6)) << "T* = " << Tstar << ", grid " << grid_T;
    EXPECT_NEAR(J.derivative(Tstar), 0.0, 1e-6 * (opts.rho + Jstar / Tstar));
    expect_state_near(*piece, 0.0, a);
    expect_state_near(*piece, Tstar, b);
  }
}

TEST(Lqmt, RestToRestAgreesWithTheAnalyticScaling) {
  // Rest to rest over D: p(τ) = D(35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷), ∫ snap² = 100800·D²/T⁷,
  // so J = ρT + 100800 D²/T⁷ and T* = (7·100800·D²/ρ)^(1/8).
  for (double D : {0.5, 1.0, 20.0, 300.0}) {
    for (double rho : {1.0, 100.0, 1e4}) {
      State a, b;
      a.p = {1, 2, 3};
      b.p = a.p + D * Eigen::Vector3d(2, -1, 2) / 3.0;
      LqmtOptions opts;
      opts.rho = rho;
      auto piece = lqmt(a, b, opts);
      ASSERT_TRUE(piece.ok());
      const double expect = std::pow(7.0 * 100800.0 * D * D / rho, 1.0 / 8.0);
      EXPECT_NEAR(piece->duration, expect, 1e-9 * expect) << D << " " << rho;
      EXPECT_NEAR(snap_cost(*piece), 100800.0 * D * D / std::pow(expect, 7), 1e-7 * snap_cost(*piece));
      // Symmetric profile: mid-point half way, peak speed 35/16·D/T there.
      const Eigen::Vector3d mid = piece->position(expect / 2);
      EXPECT_NEAR((mid - 0.5 * (a.p + b.p)).norm(), 0.0, 1e-9 * (1 + D));
      EXPECT_NEAR(poly::max_derivative_norm(*piece, 1), 35.0 / 16.0 * D / expect, 1e-9 * D / expect);
    }
  }
}

TEST(Lqmt, FeasibleRaisesTimeUntilLimitsHold) {
  State a, b;
  b.p = {20, 0, 0};
  KinematicLimits lim;
  lim.v_max_mps = 3.0;
  lim.a_max_mps2 = 20.0;
  LqmtFeasibleOptions opts;
  auto p = lqmt_feasible(a, b, lim, opts);
  ASSERT_TRUE(p.ok()) << p.status().to_string();
  EXPECT_LE(poly::max_derivative_norm(*p, 1), lim.v_max_mps);
  // The speed limit is active: the minimum rest-to-rest time is 35/16·D/v_max.
  const double tmin = 35.0 / 16.0 * 20.0 / 3.0;
  EXPECT_GE(p->duration, tmin - 1e-9);
  EXPECT_LE(p->duration, tmin + 2 * opts.time_tol_s);
  // Already feasible at T*: unchanged.
  lim.v_max_mps = 100;
  auto q = lqmt_feasible(a, b, lim, opts);
  ASSERT_TRUE(q.ok());
  EXPECT_NEAR(q->duration, lqmt_optimal_time(a, b, opts.lqmt).value(), 1e-12);
  // A boundary speed above the limit can never be met.
  State fast = a;
  fast.v = {10, 0, 0};
  lim.v_max_mps = 6;
  auto r = lqmt_feasible(fast, b, lim, opts);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), ErrorCode::kFailed);
  EXPECT_NE(r.status().message().find("v_max"), std::string::npos);
}

TEST(Lqmt, BadInputsGiveAStatus) {
  State a;
  EXPECT_FALSE(lqmt(a, a).ok());  // coincident rest states: T* → 0
  State b;
  b.p = {1, 0, 0};
  LqmtOptions bad;
  bad.rho = 0;
  EXPECT_EQ(lqmt(a, b, bad).status().code(), ErrorCode::kInvalidArgument);
  b.v.x() = std::nan("");
  EXPECT_EQ(lqmt(a, b).status().code(), ErrorCode::kInvalidArgument);
  // Same position but moving: a real (positive) optimum exists.
  State c;
  c.v = {1, 0, 0};
  auto loop = lqmt(c, c);
  ASSERT_TRUE(loop.ok()) << loop.status().to_string();
  EXPECT_GT(loop->duration, 0.0);
}

}  // namespace
}  // namespace tn::traj
