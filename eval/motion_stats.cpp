#include "eval/motion_stats.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace casg::eval {

MotionStats motion_stats(const Track& track, const std::vector<int>& joints, double to_cm) {
  const int n = track.frames;
  check(n >= 4 && !joints.empty(), "motion statistics need 4 frames and one joint");
  MotionStats s;
  const double fps = track.fps;
  const auto p = [&](int t, int j) { return track.at(t, j) * to_cm; };
  int frozen = 0, run = 0, longest = 0;
  for (int t = 1; t < n; ++t) {
    double largest = 0;
    for (int j : joints) {
      const double step = glm::length(p(t, j) - p(t - 1, j));
      s.speed += step;
      largest = std::max(largest, step);
    }
    frozen += largest < 1.0;
    run = largest < 1.0 ? run + 1 : 0;
    longest = std::max(longest, run);
  }
  s.speed *= fps / (double(n - 1) * double(joints.size()));
  s.frozen = double(frozen) / (n - 1);
  s.frozen_longest = longest / fps;
  for (int j : joints) {
    double sum = 0;
    for (int t = 0; t + 3 < n; ++t)
      sum += glm::length(p(t + 3, j) - 3.0 * p(t + 2, j) + 3.0 * p(t + 1, j) - p(t, j));
    s.jerk += sum / (n - 3) * fps * fps * fps;
  }
  s.jerk /= double(joints.size());
  const glm::dvec3 drift = p(n - 1, 0) - p(0, 0);
  s.root_drift = std::sqrt(drift.x * drift.x + drift.z * drift.z) / 100.0;
  // L1 diversity over root-relative positions in metres.
  std::vector<glm::dvec3> mean(joints.size(), glm::dvec3(0.0));
  for (int t = 0; t < n; ++t)
    for (size_t k = 0; k < joints.size(); ++k) mean[k] += (p(t, joints[k]) - p(t, 0)) / 100.0;
  for (auto& m : mean) m /= double(n);
  double l1 = 0;
  for (int t = 0; t < n; ++t)
    for (size_t k = 0; k < joints.size(); ++k) {
      const glm::dvec3 d = glm::abs((p(t, joints[k]) - p(t, 0)) / 100.0 - mean[k]);
      l1 += d.x + d.y + d.z;
    }
  s.l1div = l1 / n;
  return s;
}

double boundary_acceleration_ratio(const Track& track, const std::vector<int>& joints, int period,
                                   int first) {
  check(period >= 2 && track.frames >= 2 * period && !joints.empty(),
        "boundary acceleration: needs two periods of frames and one joint");
  double at[2] = {0, 0};
  int count[2] = {0, 0};
  for (int t = 1; t + 1 < track.frames; ++t) {
    double a = 0;
    for (int j : joints)
      a += glm::length(track.at(t + 1, j) - 2.0 * track.at(t, j) + track.at(t - 1, j));
    const int phase = (first + t) % period;
    const int k = phase == 0 || phase == period - 1 ? 1 : 0;
    at[k] += a;
    ++count[k];
  }
  const double elsewhere = at[0] / count[0];
  return elsewhere > 0 ? (at[1] / count[1]) / elsewhere : 0.0;
}

}  // namespace casg::eval
