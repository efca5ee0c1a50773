#pragma once
// Loading an options struct (anything with `Status load(const ConfigNode&)`) from YAML text in a
// test: the parse, load and finish() steps every options test repeats. Needs gtest.
#include <gtest/gtest.h>

#include <string>

#include "tn/core/config.hpp"

namespace tn::test {

/// `Options` loaded from `yaml` over its defaults; the parse and the load must succeed and every key
/// must be used (finish()), else the test fails (and the defaults come back).
template <class Options>
Options load_yaml(const std::string& yaml, const std::string& file = "test.yaml") {
  Options o;
  auto node = ConfigNode::parse(yaml, file);
  EXPECT_TRUE(node.ok()) << node.status().to_string();
  if (!node.ok()) return o;
  const Status st = o.load(*node);
  EXPECT_TRUE(st.ok()) << st.to_string();
  const Status fin = node->finish();
  EXPECT_TRUE(fin.ok()) << fin.to_string();
  return o;
}

/// What loading `yaml` into a default `Options` says (the YAML itself must parse), with the unknown
/// keys included: a load that succeeded but left a key unused gives finish()'s error.
template <class Options>
Status load_yaml_status(const std::string& yaml, const std::string& file = "test.yaml") {
  auto node = ConfigNode::parse(yaml, file);
  EXPECT_TRUE(node.ok()) << node.status().to_string();
  if (!node.ok()) return node.status();
  Options o;
  const Status st = o.load(*node);
  return st.ok() ? node->finish() : st;
}

}  // namespace tn::test
