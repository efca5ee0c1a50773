// tn::json: the one JSON writer. What it writes must parse back (checked with nlohmann, the
// project's reader) to the same string and the same double.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "tn/core/json_write.hpp"

namespace {

TEST(JsonWrite, StringsAreEscapedAndReadBackUnchanged) {
  EXPECT_EQ(tn::json::quote("plain"), "\"plain\"");
  EXPECT_EQ(tn::json::quote("a \"b\" \\ c"), "\"a \\\"b\\\" \\\\ c\"");
  EXPECT_EQ(tn::json::quote("l1\nl2\tt\r"), "\"l1\\nl2\\tt\\r\"");
  EXPECT_EQ(tn::json::quote(std::string("\x01", 1)), "\"\\u0001\"");
  for (const std::string& s : {std::string("quotes \" and \\ back"), std::string("ctl \x01\x1f\b\f end"),
                              std::string("utf-8: \xc2\xb0 \xe2\x80\x94"), std::string()}) {
    const auto j = nlohmann::json::parse(tn::json::quote(s));
    EXPECT_EQ(j.get<std::string>(), s);
  }
}

TEST(JsonWrite, NumbersAreShortestRoundTripAndNonFiniteIsNull) {
  std::string out;
  tn::json::append_number(out, 0.1);
  EXPECT_EQ(out, "0.1");
  out.clear();
  tn::json::append_number(out, 3);
  EXPECT_EQ(out, "3");
  for (const double x : {1.0 / 3.0, -2.5e-300, 6.02214076e23, 123456.789}) {
    out.clear();
    tn::json::append_number(out, x);
    EXPECT_EQ(nlohmann::json::parse(out).get<double>(), x) << out;
  }
  out.clear();
  tn::json::append_number(out, std::nan(""));
  EXPECT_EQ(out, "null");
  out.clear();
  tn::json::append_number(out, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(out, "null");
}

}  // namespace
