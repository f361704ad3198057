#pragma once
// The transcript tests' one comparison of word lists: the same words, spelled the same, at the
// same times (to 1e-12 s: the readers' arithmetic, not their rounding, may differ in the last
// bits).
#include <gtest/gtest.h>

#include <vector>

#include "io/transcript.hpp"

namespace casg::test {

inline void expect_words(const std::vector<io::Word>& got, const std::vector<io::Word>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].text, want[i].text) << i;
    EXPECT_NEAR(got[i].start, want[i].start, 1e-12) << i;
    EXPECT_NEAR(got[i].end, want[i].end, 1e-12) << i;
  }
}

}  // namespace casg::test
