#pragma once
// Poses (per-joint rotation + translation) and forward kinematics over a BVH skeleton.
// Local = relative to the parent joint; a joint's translation is its OFFSET unless it has
// position channels, which then replace the offset (the convention of ZeroEGGS and most tools).
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "motion/bvh.hpp"

namespace casg::motion {

struct Pose {
  std::vector<glm::dquat> rotation;
  std::vector<glm::dvec3> position;
  void resize(int joints) {
    rotation.assign(joints, glm::dquat(1, 0, 0, 0));
    position.assign(joints, glm::dvec3(0.0));
  }
};

Pose local_pose(const Motion& motion, int frame);
// Writes the pose into frame's channel row: Euler angles in each joint's channel order,
// each angle moved by whole turns to lie nearest the previous frame's value (so curves do not
// jump by 360 degrees). Translations go to position channels where the joint has them.
void set_local_pose(Motion& motion, int frame, const Pose& local);
// The same rule across a cut: every rotation channel of `motion` moved by the whole turns that
// put its first frame nearest `previous_row`, the frame before it (a stream's last written
// frame), so a motion written in chunks has the angles of the motion written at once.
void continue_rotations(Motion& motion, const double* previous_row);
// The chunks of one motion as they are written, one after another: each continues the last
// frame of the chunk before it (continue_rotations).
class ChunkAngles {
 public:
  void join(Motion& chunk);

 private:
  std::vector<double> last_row_;
};

// World rotations and positions; joints are in parent-first order.
void forward_kinematics(const Skeleton& skeleton, const Pose& local, Pose& world);

// World positions of every joint at every frame: [frames][joints].
std::vector<glm::dvec3> world_positions(const Motion& motion);

}  // namespace casg::motion
