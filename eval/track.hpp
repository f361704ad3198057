#pragma once
// World joint positions of a motion, the one input every position-based metric reads.
#include <vector>

#include <glm/glm.hpp>

#include "motion/bvh.hpp"

namespace casg::eval {

struct Track {
  double fps = 30;
  int frames = 0, joints = 0;
  std::vector<glm::dvec3> xyz;  // [frames][joints], the BVH's units
  const glm::dvec3& at(int t, int j) const { return xyz[size_t(t) * size_t(joints) + size_t(j)]; }
};

Track track_of(const motion::Motion& motion);  // forward kinematics of every frame

// Per-frame speed of each of `joints` as EMAGE computes it (utils/metric.py load_pose): forward
// difference at frame 0, central (p[t+1] - p[t-1]) / 2dt inside, backward at the end, L2 over
// xyz. [frames][joints.size()], units per second. Needs two frames.
std::vector<std::vector<double>> joint_speeds(const Track& track, const std::vector<int>& joints);

}  // namespace casg::eval
