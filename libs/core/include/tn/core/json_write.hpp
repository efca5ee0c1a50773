#pragma once
// Writing JSON text: the one string escaper and number formatter of threadneedle (the trajectory
// file, `tn fly`'s summary, `tn spy`'s YAML strings — YAML's double-quoted style takes JSON's
// escapes). Reading JSON is nlohmann's (tn::traj); writing stays ours for a fixed key order and
// shortest round-trip doubles.
//
//   std::string out = "{\"name\": ";
//   tn::json::append_string(out, name);    // "..." with \" \\ \n \t \uXXXX escapes
//   out += ", \"t\": ";
//   tn::json::append_number(out, 0.1);     // 0.1 (shortest form that reads back bit-equal); NaN/inf: null
#include <string>
#include <string_view>

namespace tn::json {

/// Appends `s` as a JSON string literal (quotes included): `"` `\` and control characters escaped
/// (\n \r \t \b \f, else \u00XX); other bytes, UTF-8 included, pass through unchanged.
void append_string(std::string& out, std::string_view s);
/// `s` as a JSON string literal (quotes included).
std::string quote(std::string_view s);
/// Appends `x` in the shortest form that reads back to the same double; non-finite: `null`.
void append_number(std::string& out, double x);

}  // namespace tn::json
