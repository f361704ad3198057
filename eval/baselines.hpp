#pragma once
// Motions that need no model, scored like a model's output (casg eval --baseline): what any
// generator must beat.
#include <cstdint>
#include <string>

#include "motion/bvh.hpp"

namespace casg::eval {

// mean-pose: every frame is the channel-wise mean of the reference's BVH rows (no motion).
// reference-delayed: the reference rolled by `delay` seconds (real motion, out of time).
// random-clip: the reference cut into `block`-second pieces put in a seeded random order (real
// motion, out of place, with a jump at every seam).
motion::Motion make_baseline(const std::string& kind, const motion::Motion& reference, double delay,
                             double block, uint64_t seed);

}  // namespace casg::eval
