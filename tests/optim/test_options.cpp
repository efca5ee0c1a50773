#include <gtest/gtest.h>

#include "../common/options_yaml.hpp"
#include "scenes.hpp"

namespace tn::optim {
namespace {

TEST(OptimOptions, LoadsYamlWithBoundsAndUnknownKeys) {
  const auto o = tn::test::load_yaml<OptimOptions>(
      "weights: {time: 200, corridor: 5.0e4}\nsamples_per_piece: 24\ncorridor_margin: 0.05\n"
      "lbfgs: {memory: 8, max_iterations: 100}\ncheck: {corridor_tolerance: 0.002}\n",
      "optim.yaml");
  EXPECT_DOUBLE_EQ(o.weight_time, 200);
  EXPECT_DOUBLE_EQ(o.weight_corridor, 5e4);
  EXPECT_EQ(o.samples_per_piece, 24);
  EXPECT_DOUBLE_EQ(o.corridor_margin_m, 0.05);
  EXPECT_EQ(o.lbfgs_memory, 8);
  EXPECT_EQ(o.max_iterations, 100);
  EXPECT_DOUBLE_EQ(o.corridor_tolerance_m, 0.002);
  EXPECT_DOUBLE_EQ(o.weight_energy, OptimOptions{}.weight_energy);  // untouched default

  const Status st = tn::test::load_yaml_status<OptimOptions>("samples_per_piece: 1\n", "optim.yaml");
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("samples_per_piece"), std::string::npos) << st.message();

  const Status unknown = tn::test::load_yaml_status<OptimOptions>("weights: {tiem: 3}\n", "optim.yaml");
  EXPECT_NE(unknown.message().find("tiem"), std::string::npos) << unknown.message();
}

TEST(Optimize, MalformedProblemsGiveStatus) {
  const OptimProblem good = test::SlotScene().problem(traj::PieceKind::kSE3);
  {
    OptimProblem p = good;
    p.corridors.clear();
    EXPECT_FALSE(optimize(p).status.ok());
  }
  {
    OptimProblem p = good;
    p.corridors[1].b.resize(3);
    const auto r = optimize(p);
    EXPECT_FALSE(r.status.ok());
    EXPECT_NE(r.status.message().find("corridors[1]"), std::string::npos) << r.status.message();
    EXPECT_TRUE(r.traj.empty());
    EXPECT_FALSE(r.summary.converged);
  }
  {
    OptimProblem p = good;
    p.pieces_per_corridor = {1, 2};
    EXPECT_FALSE(optimize(p).status.ok());
  }
  {
    OptimProblem p = good;
    p.initial_durations = Eigen::VectorXd::Constant(3, -1.0);
    EXPECT_FALSE(optimize(p).status.ok());
  }
  {
    OptimProblem p = good;
    p.half_height = 0.5;  // > radius
    EXPECT_FALSE(optimize(p).status.ok());
  }
  {
    OptimProblem p = good;
    p.head.v.x() = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(optimize(p).status.ok());
  }
  {
    OptimOptions o;
    o.samples_per_piece = 0;
    EXPECT_FALSE(optimize(good, o).status.ok());
  }
}

TEST(Polytope, VerticesOfBoxAndOverlap) {
  const Polytope b1 = test::box({0, 0, 0}, {2, 1, 1}), b2 = test::box({1.5, 0.5, -1}, {3, 3, 3});
  EXPECT_EQ(vertices(b1).cols(), 8);
  const Eigen::Matrix3Xd v = vertices(b1.intersected(b2));
  ASSERT_EQ(v.cols(), 8);
  for (int i = 0; i < 8; ++i) {
    EXPECT_LE(b1.max_violation(v.col(i)), 1e-9);
    EXPECT_LE(b2.max_violation(v.col(i)), 1e-9);
  }
  EXPECT_EQ(vertices(b1.intersected(test::box({5, 5, 5}, {6, 6, 6}))).cols(), 0);
}

}  // namespace
}  // namespace tn::optim
