#include <gtest/gtest.h>

#include <random>

#include "tn/optim/minco.hpp"

namespace tn::optim {
namespace {

using MatC = Eigen::Matrix<double, Eigen::Dynamic, 3>;

traj::State random_state(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  traj::State s;
  for (int i = 0; i < 3; ++i) {
    s.p[i] = 3.0 * u(rng);
    s.v[i] = scale * u(rng);
    s.a[i] = scale * u(rng);
    s.j[i] = scale * u(rng);
  }
  return s;
}

struct Instance {
  traj::State head, tail;
  Eigen::Matrix3Xd q;
  Eigen::VectorXd T;
};

Instance random_instance(std::mt19937& rng, int m) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), ut(0.3, 2.0);
  Instance in;
  in.head = random_state(rng, 1.0);
  in.tail = random_state(rng, 1.0);
  in.q.resize(3, m - 1);
  for (int i = 0; i < m - 1; ++i) in.q.col(i) = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 3.0;
  in.T.resize(m);
  for (int i = 0; i < m; ++i) in.T[i] = ut(rng);
  return in;
}

TEST(Minco, ContinuityAndBoundaryConditions) {
  std::mt19937 rng(7);
  for (int m : {1, 2, 3, 5, 10}) {
    const Instance in = random_instance(rng, m);
    Minco minco;
    ASSERT_TRUE(minco.set_conditions(in.head, in.tail, m).ok());
    ASSERT_TRUE(minco.set_parameters(in.q, in.T).ok());
    const traj::Trajectory t = minco.trajectory();
    ASSERT_EQ(t.size(), static_cast<std::size_t>(m));
    const auto& P = t.pieces();
    const traj::State h = P.front().state(0.0), e = P.back().state(P.back().duration);
    EXPECT_LT((h.p - in.head.p).norm(), 1e-9);
    EXPECT_LT((h.v - in.head.v).norm(), 1e-9);
    EXPECT_LT((h.a - in.head.a).norm(), 1e-9);
    EXPECT_LT((h.j - in.head.j).norm(), 1e-9);
    EXPECT_LT((e.p - in.tail.p).norm(), 1e-9);
    EXPECT_LT((e.v - in.tail.v).norm(), 1e-9);
    EXPECT_LT((e.a - in.tail.a).norm(), 1e-9);
    EXPECT_LT((e.j - in.tail.j).norm(), 1e-9);
    for (int i = 0; i + 1 < m; ++i) {
      EXPECT_LT((P[i].position(P[i].duration) - in.q.col(i)).norm(), 1e-9) << "waypoint " << i;
      for (int d = 0; d <= 6; ++d) {  // continuity to jerk is required; MINCO optimality gives up to d = 6
        const double scale = std::max(1.0, P[i].derivative(P[i].duration, d).norm());
        EXPECT_LT((P[i].derivative(P[i].duration, d) - P[i + 1].derivative(0.0, d)).norm(), 1e-9 * scale)
            << "junction " << i << " derivative " << d << " m = " << m;
      }
    }
  }
}

TEST(Minco, MinimumSnapOptimality) {
  // A straight rest-to-rest single piece is the known septic 35s⁴ − 84s⁵ + 70s⁶ − 20s⁷.
  traj::State h, e;
  e.p = Eigen::Vector3d(2.0, 0.0, 0.0);
  Minco m;
  ASSERT_TRUE(m.set_conditions(h, e, 1).ok());
  Eigen::VectorXd T(1);
  T << 2.0;
  ASSERT_TRUE(m.set_parameters(Eigen::Matrix3Xd(3, 0), T).ok());
  const auto t = m.trajectory();
  for (double s : {0.1, 0.37, 0.5, 0.81}) {
    const double ref = 2.0 * (35 * std::pow(s, 4) - 84 * std::pow(s, 5) + 70 * std::pow(s, 6) - 20 * std::pow(s, 7));
    EXPECT_NEAR(t.position(2.0 * s).x(), ref, 1e-10);
  }
}

TEST(Minco, EnergyMatchesQuadrature) {
  std::mt19937 rng(11);
  const Instance in = random_instance(rng, 4);
  Minco m;
  ASSERT_TRUE(m.set_conditions(in.head, in.tail, 4).ok());
  ASSERT_TRUE(m.set_parameters(in.q, in.T).ok());
  const auto t = m.trajectory();
  double e = 0.0;
  for (const auto& p : t.pieces()) {
    const int n = 4000;
    const double h = p.duration / n;
    for (int k = 0; k < n; ++k) e += h * p.derivative((k + 0.5) * h, 4).squaredNorm();  // midpoint
  }
  EXPECT_NEAR(m.energy(), e, 1e-5 * e);
}

/// A nonlinear test cost of c and T: J = Σ sin(c · W) + Σ T² + energy.
double test_cost(const Minco& m, const MatC& W, double we, MatC* gc, Eigen::VectorXd* gT) {
  const auto& c = m.coeffs();
  double J = 0.0;
  for (int i = 0; i < c.rows(); ++i)
    for (int k = 0; k < 3; ++k) J += std::sin(c(i, k) * W(i, k));
  J += m.durations().squaredNorm() + we * m.energy();
  if (gc) {
    gc->setZero(c.rows(), 3);
    gT->setZero(m.pieces());
    for (int i = 0; i < c.rows(); ++i)
      for (int k = 0; k < 3; ++k) (*gc)(i, k) = std::cos(c(i, k) * W(i, k)) * W(i, k);
    *gT = 2.0 * m.durations();
    m.add_energy_gradient(we, *gc, *gT);
  }
  return J;
}

TEST(Minco, GradientPropagationMatchesFiniteDifferences) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int M : {1, 3, 6}) {
    Instance in = random_instance(rng, M);
    MatC W(8 * M, 3);
    for (int i = 0; i < W.rows(); ++i)
      for (int k = 0; k < 3; ++k) W(i, k) = u(rng);
    const double we = 1e-3;
    Minco m;
    ASSERT_TRUE(m.set_conditions(in.head, in.tail, M).ok());
    ASSERT_TRUE(m.set_parameters(in.q, in.T).ok());
    MatC gc;
    Eigen::VectorXd gT;
    test_cost(m, W, we, &gc, &gT);
    MincoGradient g;
    m.propagate_gradient(gc, gT, g);

    auto J = [&](const Instance& x) {
      Minco mm;
      EXPECT_TRUE(mm.set_conditions(x.head, x.tail, M).ok());
      EXPECT_TRUE(mm.set_parameters(x.q, x.T).ok());
      return test_cost(mm, W, we, nullptr, nullptr);
    };
    const double h = 1e-6;
    std::vector<double> ana, num;
    for (int i = 0; i < M; ++i) {
      Instance a = in, b = in;
      a.T[i] += h;
      b.T[i] -= h;
      num.push_back((J(a) - J(b)) / (2 * h));
      ana.push_back(g.T[i]);
    }
    for (int i = 0; i < M - 1; ++i)
      for (int k = 0; k < 3; ++k) {
        Instance a = in, b = in;
        a.q(k, i) += h;
        b.q(k, i) -= h;
        num.push_back((J(a) - J(b)) / (2 * h));
        ana.push_back(g.inner(k, i));
      }
    for (int d = 0; d < 4; ++d)
      for (int k = 0; k < 3; ++k) {
        for (int end = 0; end < 2; ++end) {
          Instance a = in, b = in;
          traj::State& sa = end ? a.tail : a.head;
          traj::State& sb = end ? b.tail : b.head;
          Eigen::Vector3d* va[] = {&sa.p, &sa.v, &sa.a, &sa.j};
          Eigen::Vector3d* vb[] = {&sb.p, &sb.v, &sb.a, &sb.j};
          (*va[d])[k] += h;
          (*vb[d])[k] -= h;
          num.push_back((J(a) - J(b)) / (2 * h));
          ana.push_back(end ? g.tail(k, d) : g.head(k, d));
        }
      }
    double err = 0.0, nrm = 0.0;
    for (std::size_t i = 0; i < ana.size(); ++i) {
      err += (ana[i] - num[i]) * (ana[i] - num[i]);
      nrm += num[i] * num[i];
    }
    EXPECT_LT(std::sqrt(err / nrm), 1e-5) << "M = " << M;
  }
}

TEST(Minco, RejectsBadInput) {
  Minco m;
  EXPECT_FALSE(m.set_conditions({}, {}, 0).ok());
  ASSERT_TRUE(m.set_conditions({}, {}, 2).ok());
  Eigen::VectorXd T(2);
  T << 1.0, -1.0;
  EXPECT_FALSE(m.set_parameters(Eigen::Matrix3Xd::Zero(3, 1), T).ok());
  T << 1.0, 1.0;
  EXPECT_FALSE(m.set_parameters(Eigen::Matrix3Xd::Zero(3, 2), T).ok());
  EXPECT_TRUE(m.set_parameters(Eigen::Matrix3Xd::Zero(3, 1), T).ok());
}

}  // namespace
}  // namespace tn::optim
