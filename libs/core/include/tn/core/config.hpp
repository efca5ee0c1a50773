#pragma once
// YAML configuration into options structs, with units, bounds and unknown-key rejection.
//
//   auto root = tn::ConfigNode::load_file("config/planner.yaml");
//   if (!root) return root.status();
//   TN_RETURN_IF_ERROR(root->get("limits.v_max", opts.v_max, tn::Range::OpenClosed(0, 30), "m/s"));
//   TN_RETURN_IF_ERROR(root->finish());   // rejects any key nobody asked for
//
// Errors read like `config/planner.yaml:12: limits.v_max = -3 is outside (0, 30] m/s`.
// A missing key leaves the default in place; defaults live in the options structs.

#include <Eigen/Core>
#include <initializer_list>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "tn/core/status.hpp"

namespace tn {

/// A closed/open interval used to bound a configured number.
struct Range {
  double lo = -1e300;
  double hi = 1e300;
  bool lo_open = false;
  bool hi_open = false;

  static Range Closed(double lo, double hi) { return {lo, hi, false, false}; }
  static Range Open(double lo, double hi) { return {lo, hi, true, true}; }
  static Range OpenClosed(double lo, double hi) { return {lo, hi, true, false}; }
  static Range ClosedOpen(double lo, double hi) { return {lo, hi, false, true}; }
  static Range Any() { return {}; }

  bool contains(double v) const;
  std::string to_string() const;  ///< "(0, 30]"
};

class ConfigNode {
 public:
  /// Parses a YAML file; a missing file or a syntax error names the file (and line).
  static Expected<ConfigNode> load_file(const std::string& path);
  /// Parses YAML text; `name` stands for the file in messages.
  static Expected<ConfigNode> parse(const std::string& text, const std::string& name);

  /// Dotted keys ("limits.v_max") walk nested maps.
  bool has(std::string_view key) const;

  /// Each getter leaves `out` unchanged when the key is absent.
  Status get(std::string_view key, double& out, Range range, std::string_view unit) const;
  Status get(std::string_view key, int& out, Range range, std::string_view unit = "") const;
  Status get(std::string_view key, bool& out) const;
  /// `allowed` empty means any string.
  Status get(std::string_view key, std::string& out,
             std::initializer_list<std::string_view> allowed = {}) const;
  /// A 3-vector written as `[x, y, z]`; every component must lie in `range`.
  Status get(std::string_view key, Eigen::Vector3d& out, Range range, std::string_view unit) const;
  /// A list of numbers, each in `range`.
  Status get(std::string_view key, std::vector<double>& out, Range range, std::string_view unit) const;

  /// A nested map; an absent key gives an empty node (all defaults). A non-map is an error.
  Expected<ConfigNode> child(std::string_view key) const;
  /// The elements of a sequence (each a map or scalar node); absent gives an empty list.
  Expected<std::vector<ConfigNode>> sequence(std::string_view key) const;

  /// Rejects every key of the whole document that no getter asked for.
  Status finish() const;

  /// "file:line" of this node (line 1-based), for messages of the caller's own.
  std::string where() const;
  /// "file:line" of `key` under this node, or of this node if absent.
  std::string where(std::string_view key) const;
  /// The dotted path of this node from the root ("" for the root, "waypoints[2]").
  const std::string& prefix() const { return prefix_; }
  const std::string& file() const;

  struct Impl;

 private:
  ConfigNode(std::shared_ptr<Impl> impl, std::shared_ptr<void> node, std::string prefix)
      : impl_(std::move(impl)), node_(std::move(node)), prefix_(std::move(prefix)) {}
  std::shared_ptr<Impl> impl_;
  std::shared_ptr<void> node_;  // YAML::Node, kept out of this header
  std::string prefix_;
  friend struct ConfigAccess;
};

}  // namespace tn
