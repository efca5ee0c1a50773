#include <gtest/gtest.h>

#include <Eigen/Core>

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

namespace {

TEST(Str, EigenVectorsArePrintedOnOneLineAsATuple) {
  const Eigen::Vector3d p(40, 0, 1.5);
  EXPECT_EQ(tn::str("--goal = ", p, " m"), "--goal = (40, 0, 1.5) m");
  EXPECT_EQ(tn::str(p.transpose()), "(40, 0, 1.5)");  // a row vector the same
  EXPECT_EQ(tn::str(Eigen::Vector2i(1, -2)), "(1, -2)");
  EXPECT_EQ(tn::vec_str(Eigen::Vector3d(0.25, -1, 3)), "(0.25, -1, 3)");
  Eigen::Matrix2d m;
  m << 1, 2, 3, 4;
  EXPECT_EQ(tn::str(m), "[(1, 2), (3, 4)]");  // row by row
  EXPECT_EQ(tn::str(tn::InvalidArgument("at ", p).message()), "at (40, 0, 1.5)");
  EXPECT_EQ(tn::str("n = ", 3, ", s = ", std::string("x")), "n = 3, s = x");  // everything else as before
}

}  // namespace
