#include "core/narrow.hpp"

#include <gtest/gtest.h>

#include <string>

namespace casg {
namespace {

// The message casg::Error carries when f() throws it; fails the test when nothing is thrown.
template <class F>
std::string error_of(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no casg::Error thrown";
  return "";
}

TEST(ToU32, KeepsEveryValueThatFits) {
  EXPECT_EQ(to_u32(0, "n"), 0u);
  EXPECT_EQ(to_u32(int64_t{UINT32_MAX}, "n"), UINT32_MAX);
}

TEST(ToU32, RejectsNegativeAndTooLargeNamingTheValue) {
  EXPECT_EQ(error_of([] { to_u32(-1, "gemm: M"); }), "gemm: M = -1 is out of range");
  EXPECT_EQ(error_of([] { to_u32(int64_t{UINT32_MAX} + 1, "gemm: ldc"); }),
            "gemm: ldc = 4294967296 is out of range");
}

TEST(ToU31, StopsAtInt32Max) {
  EXPECT_EQ(to_u31(0, "T"), 0u);
  EXPECT_EQ(to_u31(INT32_MAX, "T"), uint32_t{INT32_MAX});
  EXPECT_EQ(error_of([] { to_u31(int64_t{INT32_MAX} + 1, "conv1d: T"); }),
            "conv1d: T = 2147483648 is out of range");
  EXPECT_EQ(error_of([] { to_u31(-1, "conv1d: T"); }), "conv1d: T = -1 is out of range");
}

}  // namespace
}  // namespace casg
