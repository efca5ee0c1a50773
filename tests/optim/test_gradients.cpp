// Every penalty's gradient and the whole cost's gradient against central finite differences.
#include <gtest/gtest.h>

#include <random>

#include "scenes.hpp"

namespace tn::optim {
namespace {

enum Term { kTime, kEnergy, kCorridor, kVel, kAcc, kJerk, kThrust, kRate, kAll };
const char* term_name(Term t) {
  static const char* n[] = {"time", "energy", "corridor",  "velocity", "acceleration",
                            "jerk", "thrust", "body_rate", "all"};
  return n[t];
}

OptimOptions only(Term t) {
  OptimOptions o;
  o.weight_time = (t == kTime || t == kAll) ? 50.0 : 0.0;
  o.weight_energy = (t == kEnergy || t == kAll) ? 1e-2 : 0.0;
  o.weight_corridor = (t == kCorridor || t == kAll) ? 1e3 : 0.0;
  o.weight_velocity = (t == kVel || t == kAll) ? 1e2 : 0.0;
  o.weight_acceleration = (t == kAcc || t == kAll) ? 1e2 : 0.0;
  o.weight_jerk = (t == kJerk || t == kAll) ? 1e1 : 0.0;
  o.weight_thrust = (t == kThrust || t == kAll) ? 1e2 : 0.0;
  o.weight_body_rate = (t == kRate || t == kAll) ? 1e2 : 0.0;
  o.corridor_margin_m = 0.3;  // make the corridor terms active
  o.penalty_smoothing = 0.05;
  return o;
}

/// The SE(3) slot with free (optimised) end states starting off rest.
OptimProblem free_ends_slot() {
  OptimProblem p = test::SlotScene().problem(traj::PieceKind::kSE3);
  p.free_head_vaj = true;
  p.free_tail_vaj = true;
  p.head.v = Eigen::Vector3d(1.0, 0.2, 0.0);
  p.head.a = Eigen::Vector3d(0.5, -0.3, 1.0);
  p.tail.j = Eigen::Vector3d(2.0, 1.0, -1.0);
  p.initial_durations = Eigen::VectorXd::Constant(3, 0.6);
  return p;
}

/// Tight limits so that every penalty is active somewhere.
void tighten(OptimProblem& p) {
  p.v_max = 1.0;
  p.a_max = 3.0;
  p.j_max = 10.0;
  p.thrust_min = 9.6;
  p.thrust_max = 10.1;
  p.tilt_max = 0.05;  // ~3 deg: the tilt penalty (thrust family) active too
  p.body_rate_max = 0.4;
}

struct Check {
  double rel_err = 0.0;
  double grad_norm = 0.0;
};

Check check_gradient(TrajectoryOptimizer& opt, const Eigen::VectorXd& x) {
  Eigen::VectorXd g(x.size()), gd(x.size());
  opt.cost(x, g);
  const double h = 1e-6;
  for (int i = 0; i < x.size(); ++i) {
    Eigen::VectorXd xp = x, xm = x;
    const double hi = h * std::max(1.0, std::abs(x[i]));
    xp[i] += hi;
    xm[i] -= hi;
    gd[i] = (opt.cost(xp, g) - opt.cost(xm, g)) / (2 * hi);
  }
  opt.cost(x, g);
  return {(g - gd).norm() / std::max(gd.norm(), 1e-300), gd.norm()};
}

Eigen::VectorXd perturbed(const Eigen::VectorXd& x0, unsigned seed, double scale) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd x = x0;
  for (int i = 0; i < x.size(); ++i) x[i] += scale * u(rng);
  return x;
}

void run_all_terms(OptimProblem prob, const char* label) {
  tighten(prob);
  for (Term t : {kTime, kEnergy, kCorridor, kVel, kAcc, kJerk, kThrust, kRate, kAll}) {
    if (t == kCorridor && prob.kind == traj::PieceKind::kR3) prob.kind = traj::PieceKind::kR3;
    TrajectoryOptimizer opt;
    ASSERT_TRUE(opt.setup(prob, only(t)).ok());
    for (unsigned seed : {1u, 2u, 3u}) {
      const Eigen::VectorXd x = perturbed(opt.initial_x(), seed, 0.2);
      const Check c = check_gradient(opt, x);
      EXPECT_GT(c.grad_norm, 1e-6) << label << " " << term_name(t) << ": term inactive, test proves nothing";
      EXPECT_LT(c.rel_err, 1e-5) << label << " " << term_name(t) << " seed " << seed << " |g| " << c.grad_norm;
    }
  }
}

TEST(Gradients, R3EveryTermBentCorridor) {
  OptimProblem p = test::bent_corridor_problem();
  p.corridors.resize(4);
  p.tail.p = Eigen::Vector3d(3.6, 0.1, 1.5);
  p.pieces_per_corridor = {1, 2, 1, 2};
  p.initial_durations = Eigen::VectorXd::Constant(6, 0.4);
  run_all_terms(p, "R3");
}

TEST(Gradients, SE3EveryTermSlot) {
  OptimProblem p = test::SlotScene().problem(traj::PieceKind::kSE3);
  p.pieces_per_corridor = {1, 2, 1};
  p.initial_durations = Eigen::VectorXd::Constant(4, 0.5);
  run_all_terms(p, "SE3");
}

TEST(Gradients, SE3FreeEndsAndMovingBoundaries) {
  OptimProblem p = free_ends_slot();
  run_all_terms(p, "SE3-free");
}

TEST(Gradients, HoverStartIsFinite) {
  // Yaw follows velocity: at rest (v = 0) the body-rate penalty's gradient must be finite.
  OptimProblem p = test::SlotScene().problem(traj::PieceKind::kSE3);
  tighten(p);
  TrajectoryOptimizer opt;
  ASSERT_TRUE(opt.setup(p, only(kRate)).ok());
  Eigen::VectorXd g(opt.dimension());
  const double J = opt.cost(opt.initial_x(), g);
  EXPECT_TRUE(std::isfinite(J));
  EXPECT_TRUE(g.allFinite());
}

}  // namespace
}  // namespace tn::optim

namespace tn::optim {
namespace {
// Per-sample penalty weights and the free-end-state regularisation (planner settings).
TEST(Gradients, SE3PerSamplePenaltiesAndEndRegularisation) {
  OptimProblem p = free_ends_slot();
  tighten(p);
  for (Term t : {kCorridor, kVel, kRate, kAll}) {
    OptimOptions o = only(t);
    o.penalties_per_time = false;
    o.weight_free_end = 10.0;
    TrajectoryOptimizer opt;
    ASSERT_TRUE(opt.setup(p, o).ok());
    for (unsigned seed : {1u, 2u}) {
      const Eigen::VectorXd x = perturbed(opt.initial_x(), seed, 0.2);
      const Check c = check_gradient(opt, x);
      EXPECT_GT(c.grad_norm, 1e-6) << term_name(t);
      EXPECT_LT(c.rel_err, 1e-5) << term_name(t) << " seed " << seed;
    }
  }
}
}  // namespace
}  // namespace tn::optim
