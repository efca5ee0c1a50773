#include <gtest/gtest.h>

#include "tn/core/config.hpp"

namespace {

using tn::ConfigNode;
using tn::Range;

ConfigNode parse(const std::string& text) {
  auto r = ConfigNode::parse(text, "config/planner.yaml");
  EXPECT_TRUE(r.ok()) << r.status().message();
  return *r;
}

TEST(Config, ReadsValuesAndKeepsDefaults) {
  auto c = parse("limits:\n  v_max: 4.5\n  flag: true\nname: maze\nv: [1, 2, 3]\n");
  double v_max = 6, a_max = 20;
  bool flag = false;
  std::string name;
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  ASSERT_TRUE(c.get("limits.v_max", v_max, Range::OpenClosed(0, 30), "m/s").ok());
  ASSERT_TRUE(c.get("limits.a_max", a_max, Range::OpenClosed(0, 100), "m/s^2").ok());
  ASSERT_TRUE(c.get("limits.flag", flag).ok());
  ASSERT_TRUE(c.get("name", name, {"maze", "forest"}).ok());
  ASSERT_TRUE(c.get("v", v, Range::Any(), "m").ok());
  EXPECT_DOUBLE_EQ(v_max, 4.5);
  EXPECT_DOUBLE_EQ(a_max, 20);  // absent: default kept
  EXPECT_TRUE(flag);
  EXPECT_EQ(name, "maze");
  EXPECT_EQ(v, Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(c.finish().ok()) << c.finish().message();
}

struct Rejected {
  std::string yaml;
  std::string message;
};

void PrintTo(const Rejected& r, std::ostream* os) { *os << r.message; }

class ConfigRejects : public ::testing::TestWithParam<Rejected> {};

TEST_P(ConfigRejects, WithMessage) {
  const auto& p = GetParam();
  auto c = parse(p.yaml);
  double v_max = 6;
  int iters = 10;
  bool flag = false;
  std::string mode = "parallel";
  Eigen::Vector3d box(1, 1, 1);
  tn::Status s = c.get("limits.v_max", v_max, Range::OpenClosed(0, 30), "m/s");
  if (s.ok()) s = c.get("search.iterations", iters, Range::Closed(1, 1000000));
  if (s.ok()) s = c.get("search.flag", flag);
  if (s.ok()) s = c.get("search.mode", mode, {"parallel", "interleaved"});
  if (s.ok()) s = c.get("corridor.box", box, Range::OpenClosed(0, 10), "m");
  if (s.ok()) s = c.finish();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), p.message);
  EXPECT_DOUBLE_EQ(v_max, s.message().find("v_max") != std::string::npos ? 6 : v_max);  // never half-applied
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ConfigRejects,
    ::testing::Values(
        Rejected{"# comment\nlimits:\n  v_max: 1\n\n\n\n\n\n\n\n\n\n  j_max: 3\nsearch: {}\n",
                 "config/planner.yaml:13: unknown key 'limits.j_max'"},
        Rejected{"\n\n\n\n\n\n\n\n\n\n\nlimits:\n  v_max: -3\n",
                 "config/planner.yaml:13: limits.v_max = -3 is outside (0, 30] m/s"},
        Rejected{"limits:\n  v_max: 0\n", "config/planner.yaml:2: limits.v_max = 0 is outside (0, 30] m/s"},
        Rejected{"limits:\n  v_max: fast\n", "config/planner.yaml:2: limits.v_max = fast is not a finite number"},
        Rejected{"limits:\n  v_max: .nan\n", "config/planner.yaml:2: limits.v_max = .nan is not a finite number"},
        Rejected{"limits:\n  v_max: [1, 2]\n", "config/planner.yaml:2: limits.v_max = a list is not a finite number"},
        Rejected{"search:\n  iterations: 2.5\n", "config/planner.yaml:2: search.iterations = 2.5 is not an integer"},
        Rejected{"search:\n  iterations: 0\n", "config/planner.yaml:2: search.iterations = 0 is outside [1, 1e+06]"},
        Rejected{"search:\n  flag: maybe\n", "config/planner.yaml:2: search.flag = maybe is not true or false"},
        Rejected{"search:\n  mode: fastest\n",
                 "config/planner.yaml:2: search.mode = fastest is not one of {parallel, interleaved}"},
        Rejected{"corridor:\n  box: [1, 2]\n", "config/planner.yaml:2: corridor.box must be [x, y, z], got 2 numbers"},
        Rejected{"corridor:\n  box: [1, -2, 3]\n", "config/planner.yaml:2: corridor.box[1] = -2 is outside (0, 10] m"},
        Rejected{"limitz:\n  v_max: 3\n", "config/planner.yaml:1: unknown key 'limitz'"}));

TEST(Config, MalformedYamlNamesFileAndLine) {
  auto r = ConfigNode::parse("limits:\n  v_max: [1, 2\n", "config/planner.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("config/planner.yaml:"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("malformed YAML"), std::string::npos);
}

TEST(Config, NonMapDocumentAndMissingFile) {
  auto r = ConfigNode::parse("- 1\n- 2\n", "m.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "m.yaml: the document must be a map of keys");
  auto f = ConfigNode::load_file("/nonexistent/dir/planner.yaml");
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), tn::ErrorCode::kNotFound);
  EXPECT_EQ(f.status().message(), "/nonexistent/dir/planner.yaml: cannot open config file");
}

TEST(Config, ChildrenAndSequences) {
  auto c = parse("waypoints:\n  - {x: 1}\n  - {x: 2, y: 5}\nsub:\n  a: 1\n");
  auto seq = c.sequence("waypoints");
  ASSERT_TRUE(seq.ok());
  ASSERT_EQ(seq->size(), 2u);
  double x = 0;
  ASSERT_TRUE((*seq)[1].get("x", x, Range::Any(), "m").ok());
  EXPECT_DOUBLE_EQ(x, 2);
  ASSERT_TRUE((*seq)[0].get("x", x, Range::Any(), "m").ok());
  auto sub = c.child("sub");
  ASSERT_TRUE(sub.ok());
  double a = 0;
  ASSERT_TRUE(sub->get("a", a, Range::Any(), "").ok());
  // waypoints[1].y was never asked for.
  const tn::Status s = c.finish();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), "config/planner.yaml:3: unknown key 'waypoints[1].y'");
  auto bad = c.child("waypoints");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "config/planner.yaml:2: waypoints must be a map of keys, not a list");
}

TEST(Range, Formatting) {
  EXPECT_EQ(Range::OpenClosed(0, 30).to_string(), "(0, 30]");
  EXPECT_EQ(Range::Closed(-1, 2.5).to_string(), "[-1, 2.5]");
  EXPECT_FALSE(Range::Open(0, 1).contains(1));
  EXPECT_TRUE(Range::Closed(0, 1).contains(1));
}

}  // namespace
