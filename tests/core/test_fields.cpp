// tn::fields: one field list gives the loader, the checker and the documentation; a bound written
// there holds on load and on validate alike.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "tn/core/fields.hpp"

namespace {

enum class Mode { kFast, kSafe };

struct Inner {
  int pieces = 2;
  double scale = 1.0;
  template <typename F>
  void fields(F& f) {
    f("pieces", pieces, tn::Range::Closed(1, 8), "", "pieces per corridor");
    f("scale", scale, tn::Range::Closed(1e-3, 1e6), "", "weight scale");
  }
};

struct Opts {
  double speed_mps = 2.0;
  int iterations = 400;
  std::int64_t budget = 1000;
  bool enabled = true;
  std::string name = "a";
  Mode mode = Mode::kSafe;
  std::vector<double> lengths = {0.4, 0.9};
  Eigen::Vector3d box = Eigen::Vector3d(1.5, 1.5, 1.0);
  Inner inner;
  std::vector<Inner> ladder = {{2, 1.0}, {3, 100.0}};
  template <typename F>
  void fields(F& f) {
    f("speed", speed_mps, tn::Range::OpenClosed(0, 30), "m/s", "cruise speed");
    f("lbfgs.max_iterations", iterations, tn::Range::Closed(1, 100000), "", "iteration cap");
    f("budget", budget, tn::Range::Closed(1, 2e9), "expansions", "search budget");
    f("enabled", enabled, "switch");
    f("name", name, {"a", "b"}, "a name");
    f.choice("mode", mode, {{"fast", Mode::kFast}, {"safe", Mode::kSafe}}, "how");
    f("lengths", lengths, tn::Range::Closed(0.05, 5), "m", 3, "seed lengths");
    f("box", box, tn::Range::OpenClosed(0, 100), "m", "half extents");
    f.group("inner", inner);
    f.list("ladder", ladder, 1, 4, "the ladder");
  }
};

tn::Status load_text(Opts& o, const std::string& yaml) {
  auto node = tn::ConfigNode::parse(yaml, "t.yaml");
  if (!node) return node.status();
  TN_RETURN_IF_ERROR(tn::fields::load(o, *node));
  return node->finish();
}

TEST(Fields, LoadReadsEveryKindAndKeepsDefaultsOfAbsentKeys) {
  Opts o;
  ASSERT_TRUE(load_text(o,
                        "speed: 3.5\nlbfgs: {max_iterations: 50}\nbudget: 12\nenabled: false\nname: b\n"
                        "mode: fast\nlengths: [1, 2]\nbox: [1, 2, 3]\ninner: {pieces: 4}\n"
                        "ladder: [{pieces: 1, scale: 10}]\n")
                  .ok());
  EXPECT_EQ(o.speed_mps, 3.5);
  EXPECT_EQ(o.iterations, 50);
  EXPECT_EQ(o.budget, 12);
  EXPECT_FALSE(o.enabled);
  EXPECT_EQ(o.name, "b");
  EXPECT_EQ(o.mode, Mode::kFast);
  EXPECT_EQ(o.lengths, (std::vector<double>{1, 2}));
  EXPECT_EQ(o.box, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(o.inner.pieces, 4);
  EXPECT_EQ(o.inner.scale, 1.0);  // absent: the default
  ASSERT_EQ(o.ladder.size(), 1u);
  EXPECT_EQ(o.ladder[0].scale, 10);
  Opts d;
  ASSERT_TRUE(load_text(d, "").ok());
  EXPECT_EQ(d.ladder.size(), 2u);  // an absent list keeps its default
}

TEST(Fields, LoadRejectsWhatTheListForbidsNamingFileLineAndKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"speed: 0\n", "t.yaml:1: speed = 0 is outside (0, 30] m/s"},
      {"lbfgs:\n  max_iterations: 100001\n", "t.yaml:2: lbfgs.max_iterations = 100001 is outside [1, 100000]"},
      {"budget: 2.5\n", "budget = 2.5 must be an integer"},
      {"name: c\n", "name = c is not one of {a, b}"},
      {"mode: slow\n", "mode = slow is not one of {fast, safe}"},
      {"lengths: [1, 2, 3, 4]\n", "lengths has 4 entries, at most 3"},
      {"inner: {pieces: 9}\n", "inner.pieces = 9 is outside [1, 8]"},
      {"ladder: []\n", "ladder needs 1 to 4 entries"},
      {"ladder: [{pieces: 0}]\n", "ladder[0].pieces = 0 is outside [1, 8]"},
      {"speeed: 1\n", "unknown key"},
  };
  for (const auto& [yaml, needle] : cases) {
    Opts o;
    const tn::Status st = load_text(o, yaml);
    ASSERT_FALSE(st.ok()) << yaml;
    EXPECT_NE(st.message().find(needle), std::string::npos) << yaml << " -> " << st.message();
  }
}

TEST(Fields, CheckAppliesTheSameBoundsToValuesSetInCode) {
  Opts o;
  EXPECT_TRUE(tn::fields::check(o, "opts").ok());
  o.iterations = 100001;  // the drift the issue found: a bound in the header, not in validate()
  tn::Status st = tn::fields::check(o, "opts");
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "opts.lbfgs.max_iterations = 100001 is outside [1, 100000]");
  o = Opts{};
  o.ladder[1].scale = 0;
  st = tn::fields::check(o, "opts");
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "opts.ladder[1].scale = 0 is outside [0.001, 1e+06]");
  o = Opts{};
  o.box.y() = -1;
  EXPECT_NE(tn::fields::check(o, "opts").message().find("opts.box = (1.5, -1, 1) is outside (0, 100] m"),
            std::string::npos);
  o = Opts{};
  o.speed_mps = std::nan("");
  EXPECT_FALSE(tn::fields::check(o, "opts").ok());
  o = Opts{};
  o.name = "z";
  EXPECT_FALSE(tn::fields::check(o, "opts").ok());
}

TEST(Fields, DocumentListsEveryKeyWithUnitDefaultAndBounds) {
  const std::vector<tn::fields::Row> rows = tn::fields::document(Opts{}, "x");
  std::vector<std::string> keys;
  for (const auto& r : rows) keys.push_back(r.key);
  const std::vector<std::string> want = {"x.speed",         "x.lbfgs.max_iterations",
                                         "x.budget",        "x.enabled",
                                         "x.name",          "x.mode",
                                         "x.lengths",       "x.box",
                                         "x.inner.pieces",  "x.inner.scale",
                                         "x.ladder",        "x.ladder[].pieces",
                                         "x.ladder[].scale"};
  EXPECT_EQ(keys, want);
  EXPECT_EQ(rows[0].unit, "m/s");
  EXPECT_EQ(rows[0].value, "2");
  EXPECT_EQ(rows[0].bounds, "(0, 30]");
  EXPECT_EQ(rows[0].text, "cruise speed");
  EXPECT_EQ(rows[5].value, "safe");
  EXPECT_EQ(rows[5].bounds, "one of: fast, safe");
  EXPECT_EQ(rows[10].value, "[{pieces: 2, scale: 1}, {pieces: 3, scale: 100}]");
  const std::string md = tn::fields::to_markdown(rows);
  EXPECT_NE(md.find("| `x.lbfgs.max_iterations` |  | 400 | [1, 100000] | iteration cap |"), std::string::npos) << md;
}

}  // namespace
