#pragma once
// Per-frame motion features: the one place that defines their layout (docs/MOTION.md mirrors it).
//
// Encoder layout, 6 + 15 J floats a frame (1131 at J = 75), ZeroEGGS' output vector:
//   offset        size  group
//   0             3     root_velocity          root velocity in the previous frame's root space
//   3             3     root_angular_velocity  scaled angle-axis / s, previous frame's root space
//   6             3J    positions              local joint translations (joint 0: in root space)
//   6+3J          6J    rotations              local rotations, 2-axis form (joint 0: root space)
//   6+9J          3J    velocities             d positions / dt
//   6+12J         3J    angular_velocities     log(rot[t] * inv(rot[t-1])) / dt
// Prediction layout, 15 + 15 J floats (1140 at J = 75), what the generator emits per frame:
//   0  3 root_position (world, x 0 z for a ground root) | 3  6 root_rotation (2-axis, world)
//   9  3 root_velocity | 12 3 root_angular_velocity | 15.. the encoder's per-joint groups.
// Units: BVH units (cm for ZEGGS/BEAT), seconds, radians. Frame 0's velocities copy frame 1's.
//
// The root is a ground-plane character frame: position = world position of the root joint
// (default Spine2) with y = 0; rotation = yaw taking +Z to the direction joint's (default Hips)
// +Z axis flattened onto the ground.
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "motion/bvh.hpp"
#include "motion/kinematics.hpp"

namespace casg::motion {

struct FeatureGroup {
  std::string name;
  int offset = 0, size = 0;
  int per_joint = 0;  // floats per joint (3 or 6), 0 for a root group
};

struct FeatureLayout {
  enum class Kind { Encoder, Prediction };
  Kind kind = Kind::Encoder;
  int joints = 0;
  int root_position = -1, root_rotation = -1;  // -1 in the encoder layout
  int root_velocity = 0, root_angular_velocity = 0;
  int positions = 0, rotations = 0, velocities = 0, angular_velocities = 0;
  int dims = 0;

  static FeatureLayout encoder(int joints);
  static FeatureLayout prediction(int joints);
  // The layout with this width for this joint count; fails naming both sizes otherwise.
  static FeatureLayout for_dims(int dims, int joints);
  static Kind kind_from_name(const std::string& name);  // "encoder" | "prediction"

  bool has_root_pose() const { return root_position >= 0; }
  std::string name() const { return kind == Kind::Encoder ? "encoder" : "prediction"; }
  std::vector<FeatureGroup> groups() const;  // in memory order, covering [0, dims)
  int position(int j) const { return positions + 3 * j; }
  int rotation(int j) const { return rotations + 6 * j; }
  int velocity(int j) const { return velocities + 3 * j; }
  int angular_velocity(int j) const { return angular_velocities + 3 * j; }
};

struct RootOptions {
  std::string root_joint;       // empty: Spine2 if the skeleton has it, else joint 0
  std::string direction_joint;  // empty: Hips if the skeleton has it, else joint 0
};

struct RootState {
  glm::dvec3 position{0.0};
  glm::dquat rotation{1, 0, 0, 0};
};

// One step of root integration, the inverse of how the encoder measures the root velocities:
//   position' = position + rotation * (velocity * dt)
//   rotation' = rotation * exp(angular_velocity * dt)
// velocity and angular_velocity are in `prev`'s root space; the autoregressive loop calls this
// once per generated frame.
RootState integrate_root(const RootState& prev, const glm::dvec3& velocity,
                         const glm::dvec3& angular_velocity, double dt);

struct FeatureClip {
  FeatureLayout layout;
  int frames = 0;
  double frame_time = 1.0 / 30.0;
  std::vector<float> data;  // frames * layout.dims
  RootState start;          // the root at frame 0; the encoder layout needs it to decode in place
  std::string root_joint, direction_joint;  // the joints actually used
  const float* row(int f) const { return data.data() + static_cast<size_t>(f) * layout.dims; }
};

std::vector<RootState> root_trajectory(const Motion& motion, const RootOptions& options = {});
FeatureClip encode_features(const Motion& motion, const RootOptions& options = {},
                            FeatureLayout::Kind kind = FeatureLayout::Kind::Encoder);

// The local pose of one frame (joint 0 placed in the world by `root`), rotations
// re-orthonormalised from the 2-axis form.
Pose decode_pose(const float* frame, const FeatureLayout& layout, const Skeleton& skeleton,
                 const RootState& root);

// Features -> BVH frames on `skeleton` (channel order, offsets and End Sites kept). The root
// comes from the predicted root position/rotation when the layout has them and
// use_predicted_root is set; otherwise it is integrated from the velocities, starting at start.
Motion decode_features(const float* data, int frames, const FeatureLayout& layout,
                       const Skeleton& skeleton, double frame_time, const RootState& start = {},
                       bool use_predicted_root = true);
Motion decode_features(const FeatureClip& clip, const Skeleton& skeleton);

}  // namespace casg::motion
