#include "tn/core/args.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace tn::cli {

namespace {
bool parse_finite(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && std::isfinite(out);
}
}  // namespace

Expected<Args> Args::parse(int argc, char** argv, const std::set<std::string>& value_flags,
                           const std::set<std::string>& bool_flags,
                           const std::map<std::string, std::string>& deprecated) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    std::string s = argv[i];
    if (s.rfind("--", 0) != 0) {
      a.positional_.push_back(s);
      continue;
    }
    std::string key = s.substr(2), value;
    bool has_value = false;
    if (auto eq = key.find('='); eq != std::string::npos) {
      value = key.substr(eq + 1);
      key = key.substr(0, eq);
      has_value = true;
    }
    if (auto alias = deprecated.find(key); alias != deprecated.end()) {
      std::fprintf(stderr, "tn %s: --%s is deprecated, use --%s\n", argv[0], key.c_str(), alias->second.c_str());
      key = alias->second;
    }
    if (bool_flags.count(key)) {
      if (has_value) return InvalidArgument("--", key, " takes no value");
      a.values_[key] = "true";
    } else if (value_flags.count(key)) {
      if (!has_value) {
        if (i + 1 >= argc) return InvalidArgument("--", key, " needs a value");
        value = argv[++i];
      }
      a.values_[key] = value;
    } else {
      return InvalidArgument("unknown option --", key);
    }
  }
  return a;
}

std::string Args::get(const std::string& flag, const std::string& fallback) const {
  auto it = values_.find(flag);
  return it == values_.end() ? fallback : it->second;
}

Expected<std::string> Args::require(const std::string& flag) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return InvalidArgument("missing required option --", flag);
  return it->second;
}

Expected<double> Args::number(const std::string& flag, double fallback) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return fallback;
  double v = 0;
  if (!parse_finite(it->second, v)) return InvalidArgument("--", flag, " = '", it->second, "' is not a number");
  return v;
}

Expected<int> Args::integer(const std::string& flag, int fallback) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return fallback;
  double v = 0;
  if (!parse_finite(it->second, v) || v != std::floor(v) || std::fabs(v) > 2e9)
    return InvalidArgument("--", flag, " = '", it->second, "' is not an integer");
  return static_cast<int>(v);
}

Expected<Eigen::Vector3d> parse_vec3(const std::string& text, const std::string& what) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string part;
  while (std::getline(ss, part, ',')) {
    double d = 0;
    if (!parse_finite(part, d)) return InvalidArgument(what, " = '", text, "' must be three numbers x,y,z");
    v.push_back(d);
  }
  if (v.size() != 3) return InvalidArgument(what, " = '", text, "' must be three numbers x,y,z");
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

Expected<Eigen::Vector3d> Args::vec3(const std::string& flag) const {
  auto s = require(flag);
  if (!s) return s.status();
  return parse_vec3(*s, "--" + flag);
}

}  // namespace tn::cli
