#pragma once
// How far apart two motions on one skeleton are: the largest difference of any channel value at
// any frame (degrees or the BVH's length unit), infinite when their sizes differ. The streaming
// tests hold a streamed BVH to its offline one with it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "motion/bvh.hpp"

namespace casg::test {

inline double worst_difference(const motion::Motion& a, const motion::Motion& b) {
  EXPECT_EQ(a.frames, b.frames);
  if (a.values.size() != b.values.size()) return INFINITY;
  double worst = 0;
  for (size_t i = 0; i < a.values.size(); ++i)
    worst = std::max(worst, std::abs(a.values[i] - b.values[i]));
  return worst;
}

}  // namespace casg::test
