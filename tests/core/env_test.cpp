// core/env.hpp: every boolean environment variable follows one rule (0/1; anything else an
// error naming the variable and its value).
#include "core/env.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <string>
#include <utility>

namespace casg {
namespace {

constexpr const char* kName = "CASG_ENV_TEST_SWITCH";  // no variable the code reads

// Sets kName for one test and removes it after.
struct Variable {
  explicit Variable(const char* value) { setenv(kName, value, 1); }
  ~Variable() { unsetenv(kName); }
};

TEST(EnvFlag, UnsetEmptyAndZeroAreOffOneIsOn) {
  unsetenv(kName);
  EXPECT_FALSE(env_flag(kName));
  EXPECT_EQ(env_value(kName), "");
  {
    Variable v("");
    EXPECT_FALSE(env_flag(kName));
  }
  {
    Variable v("0");  // presence alone used to turn CASG_TIMING on
    EXPECT_FALSE(env_flag(kName));
  }
  {
    Variable v("1");
    EXPECT_TRUE(env_flag(kName));
    EXPECT_EQ(env_value(kName), "1");
  }
}

TEST(EnvFlag, AnyOtherValueIsAnErrorNamingTheVariableAndValue) {
  for (const char* bad : {"yes", "true", "on", "2", "00", " 1", "1 ", "-1"}) {
    Variable v(bad);
    try {
      env_flag(kName);
      ADD_FAILURE() << "'" << bad << "' was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), std::string(kName) + "=" + bad + ": expected 0 or 1");
    }
  }
}

TEST(EnvInteger, UnsetOrEmptyGivesTheFallbackAWholeNumberInRangeItsValue) {
  unsetenv(kName);
  EXPECT_EQ(env_integer(kName, 1, 100, 7), 7);
  {
    Variable v("");
    EXPECT_EQ(env_integer(kName, 1, 100, 7), 7);
  }
  for (const auto& [text, value] : {std::pair{"1", 1LL}, {"100", 100LL}, {"042", 42LL}}) {
    Variable v(text);
    EXPECT_EQ(env_integer(kName, 1, 100, 7), value) << text;
  }
  Variable v("-3");
  EXPECT_EQ(env_integer(kName, -5, 5, 0), -3);
}

TEST(EnvInteger, AnyOtherValueIsAnErrorNamingTheVariableValueAndRange) {
  // "-1" is the case that meant "no limit" to CASG_MAX_INPUT_BYTES; "1e9" was read as 1.
  for (const char* bad :
       {"-1", "0", "101", "1e9", "12abc", " 5", "5 ", "+", "abc", "99999999999999999999", "1.5"}) {
    Variable v(bad);
    try {
      env_integer(kName, 1, 100, 7);
      ADD_FAILURE() << "'" << bad << "' was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()),
                std::string(kName) + "=" + bad + ": expected a whole number from 1 to 100");
    }
  }
}

}  // namespace
}  // namespace casg
