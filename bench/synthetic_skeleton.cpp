#include "bench/synthetic_skeleton.hpp"

#include <random>
#include <string>

namespace casg::bench {

motion::Motion synthetic_skeleton(int joints, int frames, uint32_t seed) {
  motion::Motion m;
  for (int j = 0; j < joints; ++j) {
    motion::Joint jt;
    jt.name = j == 0 ? "Hips" : "Joint" + std::to_string(j);
    jt.parent = j - 1;
    jt.offset = j == 0 ? glm::dvec3(0, 90, 0) : glm::dvec3(0, 5, 0);
    jt.channels = motion::zyx_channels(j == 0);
    jt.has_end_site = j == joints - 1;
    jt.end_site = glm::dvec3(0, 5, 0);
    m.skeleton.joints.push_back(jt);
  }
  m.skeleton.finish();
  m.frames = frames;
  m.frame_time = 1.0 / 30.0;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> d(-20, 20);
  m.values.resize(size_t(frames) * m.skeleton.channel_count);
  for (auto& v : m.values) v = d(rng);
  return m;
}

}  // namespace casg::bench
