#include "eval/track.hpp"

#include "core/error.hpp"
#include "motion/kinematics.hpp"

namespace casg::eval {

Track track_of(const motion::Motion& motion) {
  Track t;
  t.fps = motion.fps();
  t.frames = motion.frames;
  t.joints = motion.skeleton.size();
  t.xyz = motion::world_positions(motion);
  return t;
}

std::vector<std::vector<double>> joint_speeds(const Track& track, const std::vector<int>& joints) {
  check(track.frames >= 2, "joint speeds need at least 2 frames");
  const int n = track.frames;
  const double dt = 1.0 / track.fps;
  std::vector<std::vector<double>> speed(size_t(n), std::vector<double>(joints.size()));
  for (size_t k = 0; k < joints.size(); ++k) {
    const int j = joints[k];
    for (int t = 0; t < n; ++t) {
      const int a = t == 0 ? 0 : t - 1, b = t == n - 1 ? n - 1 : t + 1;
      const double span = (t == 0 || t == n - 1) ? dt : 2 * dt;
      speed[size_t(t)][k] = glm::length(track.at(b, j) - track.at(a, j)) / span;
    }
  }
  return speed;
}

}  // namespace casg::eval
