#pragma once
// A ZEGGS-shaped skeleton with random motion for the model benchmarks.
#include <cstdint>

#include "motion/bvh.hpp"

namespace casg::bench {

// Root with 6 channels, a chain of joints with 3 rotations each: only its size matters.
motion::Motion synthetic_skeleton(int joints, int frames, uint32_t seed);

}  // namespace casg::bench
