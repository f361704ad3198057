#pragma once
// The shapes `casg bench kernels` times (issue figures in docs/BENCHMARKS.md).
#include <vector>

#include "bench/bench.hpp"

namespace casg::bench {

std::vector<Case> kernel_cases();

}  // namespace casg::bench
