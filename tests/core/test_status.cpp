#include <gtest/gtest.h>

#include "tn/core/status.hpp"

namespace {

tn::Status fails() { return tn::InvalidArgument("config/x.yaml:3: bad"); }
tn::Status propagates() {
  TN_RETURN_IF_ERROR(fails());
  return tn::Status::Ok();
}

TEST(Status, OkAndError) {
  EXPECT_TRUE(tn::Status::Ok().ok());
  const tn::Status s = propagates();
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), tn::ErrorCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "config/x.yaml:3: bad");
  EXPECT_EQ(s.to_string(), "invalid argument: config/x.yaml:3: bad");
  EXPECT_EQ(s.with_context("tn plan").message(), "tn plan: config/x.yaml:3: bad");
}

TEST(Expected, ValueOrStatus) {
  tn::Expected<int> v = 3;
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(*v, 3);
  tn::Expected<int> e = tn::Error(tn::ErrorCode::kNotFound, "missing ", 42);
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.status().message(), "missing 42");
  // An OK status cannot masquerade as a value.
  tn::Expected<int> bad = tn::Status::Ok();
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), tn::ErrorCode::kInternal);
}

}  // namespace
