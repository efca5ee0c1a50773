#pragma once
// Reading the one-line JSON summaries the tools print (`FLY {...}`, `DRIVER {...}`) in tests:
// flat lookups by key, enough for the summaries' known shapes (no general JSON parser needed).
#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <string>
#include <vector>

namespace tn::itest {

/// The number (true/false → 1/0, null → NaN) after "key": ; adds a test failure if missing.
inline double json_number(const std::string& js, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(js, m, std::regex("\"" + key + "\": (-?[0-9.eE+-]+|null|true|false)"))) {
    ADD_FAILURE() << "no \"" << key << "\" in " << js.substr(0, 2000);
    return std::nan("");
  }
  const std::string v = m[1];
  if (v == "true") return 1;
  if (v == "false") return 0;
  if (v == "null") return std::nan("");
  return std::stod(v);
}

/// The text of a JSON array/object value (no nesting of the same bracket inside, enough here).
inline std::string json_raw(const std::string& js, const std::string& key, char open, char close) {
  const auto k = js.find("\"" + key + "\": " + open);
  if (k == std::string::npos) return "";
  int depth = 0;
  for (std::size_t i = js.find(open, k); i < js.size(); ++i) {
    if (js[i] == open) ++depth;
    if (js[i] == close && --depth == 0) return js.substr(js.find(open, k), i - js.find(open, k) + 1);
  }
  return "";
}

/// The strings of a JSON array's text.
inline std::vector<std::string> json_strings(const std::string& arr) {
  std::vector<std::string> out;
  const std::regex re("\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(arr.begin(), arr.end(), re); it != std::sregex_iterator(); ++it)
    out.push_back((*it)[1]);
  return out;
}

}  // namespace tn::itest
