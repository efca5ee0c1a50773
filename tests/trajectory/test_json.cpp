#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <random>
#include <string>

#include "tn/trajectory/json.hpp"

namespace tn::traj {
namespace {

/// A successful plan's record with the body and limits of config/vehicle.yaml and no pieces yet.
PlanRecord ok_record() {
  PlanRecord rec;
  rec.ok = true;
  rec.radius = 0.25;
  rec.half_height = 0.08;
  rec.v_max = 6.0;
  rec.a_max = 20.0;
  rec.j_max = 100.0;
  return rec;
}

PlanRecord random_record(std::mt19937_64& rng, int pieces) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> ex(-12, 6);
  const auto val = [&] { return u(rng) * std::pow(10.0, ex(rng)); };
  PlanRecord rec = ok_record();
  rec.planning_time_s = std::abs(val());
  rec.map_build_s = std::abs(val());
  for (const char* s : {"lqmt", "search", "corridor", "se3", "r3", "verify"}) rec.timing_s[s] = std::abs(val());
  rec.method = "mr-search";
  for (int i = 0; i < pieces; ++i) {
    Piece p;
    p.duration = std::abs(val()) + 1e-9;
    p.kind = (i % 2) ? PieceKind::kSE3 : PieceKind::kR3;
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < kNumCoeffs; ++k) p.coeffs(a, k) = val();
    p.coeffs(0, 7) = 1.0 / 3.0;  // not representable in few digits
    p.coeffs(1, 6) = std::numeric_limits<double>::denorm_min();
    p.coeffs(2, 5) = -std::numeric_limits<double>::max();
    rec.traj.append(p);
  }
  return rec;
}

void expect_equal(const PlanRecord& a, const PlanRecord& b) {
  EXPECT_EQ(a.ok, b.ok);
  EXPECT_EQ(a.reason, b.reason);
  EXPECT_EQ(a.method, b.method);
  EXPECT_EQ(a.planning_time_s, b.planning_time_s);
  EXPECT_EQ(a.map_build_s, b.map_build_s);
  EXPECT_EQ(a.timing_s, b.timing_s);
  EXPECT_EQ(a.radius, b.radius);
  EXPECT_EQ(a.half_height, b.half_height);
  EXPECT_EQ(a.v_max, b.v_max);
  EXPECT_EQ(a.a_max, b.a_max);
  EXPECT_EQ(a.j_max, b.j_max);
  ASSERT_EQ(a.traj.size(), b.traj.size());
  for (std::size_t i = 0; i < a.traj.size(); ++i) {
    const Piece &p = a.traj.pieces()[i], &q = b.traj.pieces()[i];
    EXPECT_EQ(p.duration, q.duration);
    EXPECT_EQ(p.kind, q.kind);
    for (int ax = 0; ax < 3; ++ax)
      for (int k = 0; k < kNumCoeffs; ++k) EXPECT_EQ(p.coeffs(ax, k), q.coeffs(ax, k)) << i << " " << ax << " " << k;
  }
}

TEST(PlanJson, RoundTripIsExactOnRandomTrajectories) {
  std::mt19937_64 rng(42);
  for (int trial = 0; trial < 50; ++trial) {
    const PlanRecord rec = random_record(rng, 1 + trial % 7);
    const std::string text = to_json(rec);
    auto back = parse_plan_json(text, "mem.json");
    ASSERT_TRUE(back.ok()) << back.status().to_string() << "\n" << text;
    expect_equal(rec, *back);
    EXPECT_EQ(to_json(*back), text);  // and re-writing is byte-identical
  }
}

TEST(PlanJson, BlocksRoundTripAndBadBlocksAreRejected) {
  std::mt19937_64 rng(7);
  PlanRecord rec = random_record(rng, 3);
  rec.ok = true;
  tn::traj::BlockSpan b;
  b.t_begin = 0.25;
  b.t_end = 1.5;
  b.seed_directions = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0.6, 0.8, 0)};
  b.seed_midpoints = {Eigen::Vector3d(2, 0.1, 1.5), Eigen::Vector3d(3, -0.2, 1.25)};
  rec.blocks = {b, b};
  const std::string text = to_json(rec);
  auto back = parse_plan_json(text, "mem.json");
  ASSERT_TRUE(back.ok()) << back.status().to_string();
  ASSERT_EQ(back->blocks.size(), 2u);
  EXPECT_EQ(back->blocks[1].t_end, 1.5);
  ASSERT_EQ(back->blocks[0].seed_midpoints.size(), 2u);
  EXPECT_EQ(back->blocks[0].seed_midpoints[1], Eigen::Vector3d(3, -0.2, 1.25));
  EXPECT_EQ(to_json(*back), text);
  std::string bad = text;
  const std::string key = "\"midpoint\": [";
  bad.replace(bad.find(key), key.size(), key + "9, ");  // four numbers
  auto err = parse_plan_json(bad, "mem.json");
  ASSERT_FALSE(err.ok());
  EXPECT_NE(err.status().message().find("blocks[0].seeds[0]"), std::string::npos) << err.status().message();
}

TEST(PlanJson, LayoutMatchesTheDocumentedFormat) {
  PlanRecord rec = ok_record();
  rec.planning_time_s = 0.0123;
  rec.map_build_s = 0.05;
  Piece p;
  p.duration = 0.42;
  rec.traj.append(p);
  const std::string text = to_json(rec);
  EXPECT_EQ(text,
            "{\"format\": \"threadneedle.trajectory/1\", \"status\": \"ok\", \"reason\": \"\",\n"
            " \"planning_time_s\": 0.0123, \"map_build_s\": 0.05,\n"
            " \"timing_s\": {\"lqmt\": 0, \"search\": 0, \"corridor\": 0, \"se3\": 0, \"r3\": 0, \"verify\": 0},\n"
            " \"body\": {\"radius\": 0.25, \"half_height\": 0.08},\n"
            " \"limits\": {\"v_max\": 6, \"a_max\": 20, \"j_max\": 100},\n"
            " \"pieces\": [\n  {\"duration\": 0.42, \"kind\": \"R3\", \"coeffs\": [[0, 0, 0, 0, 0, 0, 0, 0], "
            "[0, 0, 0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0, 0, 0]]}]}\n");
}

TEST(PlanJson, ReadsTheExampleFromTheSpec) {
  const std::string text = R"({"format": "threadneedle.trajectory/1", "status": "ok", "reason": "",
 "planning_time_s": 0.0123, "map_build_s": 0.05,
 "timing_s": {"lqmt": 0.0, "search": 0.0, "corridor": 0.0, "se3": 0.0, "r3": 0.0, "verify": 0.0},
 "body": {"radius": 0.25, "half_height": 0.08},
 "limits": {"v_max": 6.0, "a_max": 20.0, "j_max": 100.0},
 "pieces": [{"duration": 0.42, "kind": "R3", "coeffs": [[0,0,0,0,0,0,0,0], [0,0,0,0,0,0,0,0], [0,0,0,0,0,0,0,1e-3]]}]})";
  auto rec = parse_plan_json(text, "spec.json");
  ASSERT_TRUE(rec.ok()) << rec.status().to_string();
  EXPECT_TRUE(rec->ok);
  EXPECT_EQ(rec->planning_time_s, 0.0123);
  ASSERT_EQ(rec->traj.size(), 1u);
  EXPECT_EQ(rec->traj.pieces()[0].duration, 0.42);
  EXPECT_EQ(rec->traj.pieces()[0].coeffs(2, 7), 1e-3);
  EXPECT_EQ(rec->timing_s.size(), 6u);
  EXPECT_TRUE(rec->method.empty());
}

TEST(PlanJson, FailedRecordHasNoPieces) {
  PlanRecord rec;
  rec.ok = false;
  rec.reason = "no path: goal \"inside\" obstacle\n";
  rec.traj.append(Piece{});  // ignored on write
  rec.timing_s["extra_stage"] = 0.5;
  auto back = parse_plan_json(to_json(rec), "f.json");
  ASSERT_TRUE(back.ok()) << back.status().to_string();
  EXPECT_FALSE(back->ok);
  EXPECT_EQ(back->reason, rec.reason);
  EXPECT_TRUE(back->traj.empty());
  EXPECT_EQ(back->timing_s.at("extra_stage"), 0.5);
  EXPECT_EQ(back->timing_s.at("verify"), 0.0);
}

TEST(PlanJson, FileRoundTrip) {
  std::mt19937_64 rng(7);
  const PlanRecord rec = random_record(rng, 3);
  const std::string path = std::string(TN_BINARY_DIR) + "/test_trajectory_json_roundtrip.json";
  ASSERT_TRUE(write_plan_json(path, rec).ok());
  auto back = read_plan_json(path);
  ASSERT_TRUE(back.ok()) << back.status().to_string();
  expect_equal(rec, *back);
  std::remove(path.c_str());
  auto missing = read_plan_json(path);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
  EXPECT_NE(missing.status().message().find(path), std::string::npos);
  EXPECT_FALSE(write_plan_json("/nonexistent-dir/x.json", rec).ok());
}

// Each malformed variant must fail with a message naming the file and the offending key.
struct BadCase {
  const char* what;
  std::string from, to;  // textual replacement in the good document
  const char* expect;    // substring of the message
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.what; }

class PlanJsonMalformed : public ::testing::TestWithParam<BadCase> {};

std::string good_text() {
  PlanRecord rec = ok_record();
  Piece p;
  p.duration = 0.5;
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < kNumCoeffs; ++k) p.coeffs(a, k) = 0.125 * (a + 1) * (k + 1);
  rec.traj.append(p);
  rec.traj.append(p);
  return to_json(rec);
}

TEST_P(PlanJsonMalformed, GivesAClearStatus) {
  const BadCase& c = GetParam();
  std::string text = good_text();
  if (!c.from.empty()) {
    const auto pos = text.rfind(c.from);
    ASSERT_NE(pos, std::string::npos) << c.what << ": pattern not in " << text;
    text.replace(pos, c.from.size(), c.to);
  } else {
    text = c.to;
  }
  auto rec = parse_plan_json(text, "bad.json");
  ASSERT_FALSE(rec.ok()) << c.what << "\n" << text;
  EXPECT_EQ(rec.status().code(), ErrorCode::kInvalidArgument);
  const std::string& m = rec.status().message();
  EXPECT_EQ(m.rfind("bad.json: ", 0), 0u) << m;
  EXPECT_NE(m.find(c.expect), std::string::npos) << c.what << ": " << m;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, PlanJsonMalformed,
    ::testing::Values(
        BadCase{"empty", "", "", "syntax error"}, BadCase{"truncated", "]}\n", "]", "syntax error"},
        BadCase{"trailing comma", "\"j_max\": 100}", "\"j_max\": 100,}", "syntax error"},
        BadCase{"NaN literal", "\"duration\": 0.5", "\"duration\": NaN", "syntax error"},
        BadCase{"not an object", "", "[1, 2]", "top level: expected an object"},
        BadCase{"wrong format", "threadneedle.trajectory/1", "threadneedle.trajectory/2", "format: expected"},
        BadCase{"format not a string", "\"threadneedle.trajectory/1\"", "1", "format: expected a string"},
        BadCase{"bad status", "\"status\": \"ok\"", "\"status\": \"maybe\"", "status: expected"},
        BadCase{"missing reason", "\"reason\": \"\",", "", "reason: missing key"},
        BadCase{"missing timing stage", "\"verify\": 0", "\"verfy\": 0", "timing_s.verify: missing key"},
        BadCase{"timing not a number", "\"r3\": 0", "\"r3\": \"fast\"", "timing_s.r3: expected a number"},
        BadCase{"timing null (NaN written)", "\"se3\": 0", "\"se3\": null", "timing_s.se3: expected a number"},
        BadCase{"missing body", "\"body\": {\"radius\": 0.25, \"half_height\": 0.08},", "", "body: missing key"},
        BadCase{"missing half_height", ", \"half_height\": 0.08", "", "body.half_height: missing key"},
        BadCase{"unknown key", "\"map_build_s\": 0", "\"map_build_s\": 0, \"colour\": 1", "colour: unknown key"},
        BadCase{"missing j_max", ", \"j_max\": 100", "", "limits.j_max: missing key"},
        BadCase{"overflowing number", "\"v_max\": 6", "\"v_max\": 1e999", "number overflow"},
        BadCase{"negative duration", "\"duration\": 0.5", "\"duration\": -0.5", "pieces[1].duration: must be > 0"},
        BadCase{"zero duration", "\"duration\": 0.5", "\"duration\": 0", "pieces[1].duration: must be > 0"},
        BadCase{"bad kind", "\"kind\": \"R3\"", "\"kind\": \"R4\"", "pieces[1].kind: expected"},
        BadCase{"missing coeffs", ", \"coeffs\": [[", ", \"cofs\": [[", "pieces[1]"},
        BadCase{"two rows", ", [0.375, 0.75, 1.125, 1.5, 1.875, 2.25, 2.625, 3]", "",
                "pieces[1].coeffs: expected 3 rows (x, y, z), got 2"},
        BadCase{"row not an array", "[0.375, 0.75, 1.125, 1.5, 1.875, 2.25, 2.625, 3]", "7",
                "pieces[1].coeffs[2]: expected an array"},
        BadCase{"seven coefficients", ", 3]]", "]]", "pieces[1].coeffs[2]: expected 8 numbers, got 7"},
        BadCase{"nine coefficients", ", 3]]", ", 3, 1]]", "pieces[1].coeffs[2]: expected 8 numbers, got 9"},
        BadCase{"string coefficient", ", 3]]", ", \"3\"]]", "pieces[1].coeffs[2][7]: expected a number"},
        BadCase{"bool coefficient", ", 3]]", ", true]]", "pieces[1].coeffs[2][7]: expected a number"},
        BadCase{"failed with pieces", "\"status\": \"ok\", \"reason\": \"\"",
                "\"status\": \"failed\", \"reason\": \"r\"", "pieces: status is \"failed\""},
        BadCase{"failed without reason", "\"status\": \"ok\"", "\"status\": \"failed\"", "reason"}));

TEST(PlanJson, PiecesNotAnArrayIsRejected) {
  std::string text = good_text();
  text = text.substr(0, text.find("\"pieces\": [")) + "\"pieces\": {\"a\": 1}}";
  auto rec = parse_plan_json(text, "bad.json");
  ASSERT_FALSE(rec.ok());
  EXPECT_NE(rec.status().message().find("bad.json: pieces: expected an array, got object"), std::string::npos)
      << rec.status().message();
}

TEST(PlanJson, OkWithoutPiecesIsRejected) {
  std::string text = good_text();
  const auto pos = text.find("\"pieces\": [");
  text = text.substr(0, pos) + "\"pieces\": []}";
  auto rec = parse_plan_json(text, "bad.json");
  ASSERT_FALSE(rec.ok());
  EXPECT_NE(rec.status().message().find("pieces: status is \"ok\" but there are no pieces"), std::string::npos);
}

}  // namespace
}  // namespace tn::traj
