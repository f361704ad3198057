#pragma once
// Forward kinematics with velocities, and its backward, for the character-space loss terms:
// ZeroEGGS' xform_fk_vel (ZEGGS/anim/txform.py at 4992d9a) on each frame of a prediction. From a
// frame's local features (raw units; the prediction layout's positions, rotations (2-axis),
// velocities and angular_velocities, joint 0 in root space) it gives, per joint i with parent p:
//   R_i = R_p L_i                          (L_i: the 2-axis form orthonormalised, as
//   x_i = x_p + R_p l_i                     xform_orthogonalize_from_xy: x = a/‖a‖, z = a × b,
//   w_i = w_p + R_p ω_i                     y = z × a, each over its norm + 1e-10)
//   v_i = v_p + R_p u_i + w_p × (R_p l_i)
// and for joint 0 R_0 = L_0, x_0 = l_0, w_0 = ω_0, v_0 = u_0: each joint's rotation, position,
// angular velocity and velocity in the character (root) frame. ZeroEGGS first moves joint 0 by
// the root into world space; here the root's own errors are the root terms' job
// (root_integration_backward), so these terms see the body's pose alone.
//
// pred is [N, C] (any leading shape flattened to rows), fk is [N, J, 18] per joint:
//   0..8 R row-major | 9..11 x | 12..14 w | 15..17 v
// Vulkan: shaders/forward_kinematics.comp, one lane per row walking the joints.
#include <vector>

#include "kernels/context.hpp"
#include "motion/features.hpp"

namespace casg::train {

constexpr int64_t kFkWidth = 18;
enum FkPart : int64_t {
  kFkRotation = 0,
  kFkPosition = 9,
  kFkAngularVelocity = 12,
  kFkVelocity = 15
};

// The skeleton and the columns the op reads, packed once.
struct ForwardKinematics {
  motion::FeatureLayout layout;
  std::vector<int> parents;  // parents[i] < i, parents[0] = −1
  Tensor parents_t;          // the same as floats for the shader
};
ForwardKinematics make_forward_kinematics(Context& ctx, const motion::FeatureLayout& layout,
                                          const std::vector<int>& parents);

// fk overwritten.
void forward_kinematics(Context& ctx, const ForwardKinematics& k, const Tensor& pred, Tensor& fk);

// From the forward's fk and dfk (the gradient w.r.t. fk): dpred += the gradient at the joint
// columns (positions, rotations, velocities, angular velocities; nothing else touched).
void forward_kinematics_backward(Context& ctx, const ForwardKinematics& k, const Tensor& pred,
                                 const Tensor& fk, const Tensor& dfk, Tensor& dpred);

}  // namespace casg::train
