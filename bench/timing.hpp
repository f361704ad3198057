#pragma once
// Wall-clock timing for benchmarks: the best of several rounds, so a noisy machine's outliers
// drop out.
#include <algorithm>
#include <chrono>

namespace casg::bench {

template <typename F>
double best_seconds(int rounds, F&& f) {
  double best = 1e30;
  for (int r = 0; r < rounds; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    best = std::min(best,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return best;
}

}  // namespace casg::bench
