#include "eval/baselines.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <vector>

#include "core/error.hpp"
#include "eval/controls.hpp"

namespace casg::eval {

namespace {

motion::Motion mean_pose(const motion::Motion& ref) {
  motion::Motion m = ref;
  const size_t c = size_t(ref.skeleton.channel_count);
  std::vector<double> mean(c, 0.0);
  for (int t = 0; t < ref.frames; ++t)
    for (size_t k = 0; k < c; ++k) mean[k] += ref.row(t)[k];
  for (double& v : mean) v /= ref.frames;
  for (int t = 0; t < m.frames; ++t) std::copy(mean.begin(), mean.end(), m.row(t));
  return m;
}

motion::Motion shuffled_blocks(const motion::Motion& ref, double block, uint64_t seed) {
  const int len = std::max(1, int(std::lround(block * ref.fps())));
  const int blocks = (ref.frames + len - 1) / len;
  std::vector<int> order(static_cast<size_t>(blocks));
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  motion::Motion m = ref;
  const size_t c = size_t(ref.skeleton.channel_count);
  int t = 0;
  for (int b : order)
    for (int f = b * len; f < std::min(ref.frames, (b + 1) * len) && t < m.frames; ++f, ++t)
      std::copy_n(ref.row(f), c, m.row(t));
  return m;
}

}  // namespace

motion::Motion make_baseline(const std::string& kind, const motion::Motion& reference, double delay,
                             double block, uint64_t seed) {
  if (kind == "mean-pose") return mean_pose(reference);
  if (kind == "reference-delayed") {
    // The roll is circular: reduced modulo the clip in double, so no delay overflows the int
    // shift (1e308 s once converted to a shift of 0: the undelayed reference, scored).
    const double frames = std::round(delay * reference.fps());
    check(std::isfinite(frames), [&] {
      char s[96];
      std::snprintf(s, sizeof s, "--delay %g: more frames than a double holds", delay);
      return std::string(s);
    });
    const int k = reference.frames ? int(std::fmod(frames, double(reference.frames))) : 0;
    return rolled(reference, k);
  }
  if (kind == "random-clip") {
    check(block > 0, "--block must be positive");
    return shuffled_blocks(reference, block, seed);
  }
  fail("--baseline '" + kind + "': expected mean-pose, reference-delayed or random-clip");
}

}  // namespace casg::eval
