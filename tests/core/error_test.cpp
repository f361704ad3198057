#include "core/error.hpp"

#include <gtest/gtest.h>

#include <string>

namespace casg {
namespace {

TEST(Check, LazyMessageIsBuiltOnlyOnFailure) {
  int built = 0;
  const auto message = [&] {
    ++built;
    return std::string("shape mismatch");
  };
  EXPECT_NO_THROW(check(true, message));
  EXPECT_EQ(built, 0);
  try {
    check(false, message);
    ADD_FAILURE() << "no casg::Error thrown";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "shape mismatch");
  }
  EXPECT_EQ(built, 1);
}

TEST(Check, PlainMessagesStillThrowTheirText) {
  EXPECT_NO_THROW(check(true, "unused"));
  EXPECT_THROW(check(false, "literal"), Error);
  const std::string built = "built " + std::to_string(3);
  try {
    check(false, built);
    ADD_FAILURE() << "no casg::Error thrown";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "built 3");
  }
}

}  // namespace
}  // namespace casg
