#pragma once
// Minimal flag parsing for `tn` subcommands and the daemons (tn::node::App): `--key value`, `--key=value` and boolean
// `--flag`. Unknown flags and malformed numbers are errors naming the flag. One thing has one spelling (durations end
// in `-s`, e.g. `--timeout-s`); an old spelling that scripts still pass is an alias that warns once on stderr and is
// read as the new one.

#include <Eigen/Core>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "tn/core/status.hpp"

namespace tn::cli {

class Args {
 public:
  /// `value_flags` take a value, `bool_flags` do not; anything else is an error. `deprecated`
  /// maps an old spelling to the flag it now is (e.g. {"timeout", "timeout-s"}).
  static Expected<Args> parse(int argc, char** argv, const std::set<std::string>& value_flags,
                              const std::set<std::string>& bool_flags = {},
                              const std::map<std::string, std::string>& deprecated = {});

  bool has(const std::string& flag) const { return values_.count(flag) > 0; }
  std::string get(const std::string& flag, const std::string& fallback = "") const;
  Expected<std::string> require(const std::string& flag) const;
  Expected<double> number(const std::string& flag, double fallback) const;
  Expected<int> integer(const std::string& flag, int fallback) const;
  /// "x,y,z" as metres.
  Expected<Eigen::Vector3d> vec3(const std::string& flag) const;
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

/// Parses "x,y,z" (three finite numbers); `what` names it in the error.
Expected<Eigen::Vector3d> parse_vec3(const std::string& text, const std::string& what);

}  // namespace tn::cli
