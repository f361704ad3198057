#pragma once
// Root integration through time and its backward (BPTT over the T frames), on the ground plane
// with yaw-only rotation — motion::integrate_root's arithmetic for ZEGGS ground roots, and the
// semantics of kernels/ar_feedback (frame 0 at the origin with identity rotation; frame t ≥ 1
// integrates frame t's velocities from frame t − 1's root):
//   pos_t = pos_{t−1} + R_y(θ_{t−1}) (v_t dt),   θ_t = θ_{t−1} + ω_y,t dt
//   rot6_t = the 2-axis form of R_y(θ_t) = (cos θ, 0, −sin θ, 0, 1, 0)
// ar_feedback integrates a full quaternion (q ⊗ exp(ω dt)); with ω_x = ω_z = 0 (a ground root) the
// two agree exactly. Here ω_x and ω_z are ignored and get no gradient.
//
// pred is [T, B, C], time-major like the generator's motion buffer, holding *raw* (denormalised)
// velocities at columns v_col .. v_col + 2 and w_col .. w_col + 2 (the prediction layout has them
// at 9 and 12). A caller whose prediction is normalised multiplies the gradient by out_std.
// Vulkan: shaders/root_integration.comp, one lane per batch item (T sequential steps).
#include "kernels/context.hpp"

namespace casg::train {

// pos [T, B, 3] and rot6 [T, B, 6] overwritten.
void root_integrate(Context& ctx, const Tensor& pred, int64_t v_col, int64_t w_col, float dt,
                    Tensor& pos, Tensor& rot6);

// From the forward's rot6 and the gradients dpos [T, B, 3], drot6 [T, B, 6] (either may be null):
// dpred += the gradient at columns v_col .. v_col + 2 and w_col + 1 (nothing else touched).
void root_integrate_backward(Context& ctx, const Tensor& pred, int64_t v_col, int64_t w_col,
                             float dt, const Tensor& rot6, const Tensor* dpos, const Tensor* drot6,
                             Tensor& dpred);

}  // namespace casg::train
