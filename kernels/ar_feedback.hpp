#pragma once
// The CASG generator's per-frame feedback as one fused kernel (shaders/ar_feedback.comp), so the
// autoregressive loop needs no host round trip: after the output Linear of frame t,
//   ar_step:     prediction (normalised, prediction layout) -> raw frame with the root
//                integrated (motion::integrate_root's arithmetic, in float), stored at motion[t];
//                the renormalised encoder-layout pose at poses[t]; and the next frame's input
//                x = [pose | audio(t + 1) | z | 0 pad] written to x_in and to gru_in's columns
//                H .. H + Kp (the GRU input is [ELU(Linear(x)) | x]; the Linear writes 0 .. H).
//   ar_assemble: the input of frame t from a seed pose [B, Dp] (seed given) or from poses[t - 1].
//   ar_blend:    SEM refinement of the window [t0, t0 + W), crossfaded: the output motion's
//                joint columns (positions, rotations, velocities, angular velocities; not the
//                root's) move by alpha · sem_crossfade(k, W, hop) · (decoded − pose), pose the
//                generator's own, which stays what the generator is fed. Windows every `hop`
//                frames overlap, and their crossfade weights sum to 1 on every frame two of them
//                cover, so the motion is (1 − alpha) generated + alpha decoded inside and fades
//                in and out at the ends; only for items whose length covers the whole window.
// Layouts: motion [T, B, Dpred + 8] (the last 8 columns hold the root quaternion w x y z and 4
// zeros: the integrator's state, dropped on the host), poses [T, B, Dp], audio [B, A, Ta],
// z [B, S], x_in [B, Kp], gru_in [B, H + Kp], consts = in_mean [Dp] | in_std [Dp] |
// out_mean [Dpred] | out_std [Dpred] | len [B] (frames per item, as floats).
// Frame 0's root is the origin with identity rotation (decode_features' start); frame t > 0's is
// integrate_root(root[t - 1], root_velocity[t], root_angular_velocity[t], dt).
#include <cstdint>

#include "kernels/context.hpp"

namespace casg {

struct ArDims {
  int64_t B = 1, Dp = 0, Dpred = 0, A = 0, S = 0, Kp = 0, H = 0, Ta = 1, T = 1;
  int64_t audio_base = 0;  // audio holds frames audio_base .. audio_base + Ta - 1
  float dt = 1.0f / 30.0f;
  int64_t Dm() const { return Dpred + 8; }
};

struct ArBuffers {
  Tensor consts, audio, z, motion, poses, x_in, gru_in;
};

void ar_step(Context& ctx, const ArDims& d, ArBuffers& b, const Tensor& pred, int64_t t);
void ar_assemble(Context& ctx, const ArDims& d, ArBuffers& b, const Tensor* seed, int64_t t);
void ar_blend(Context& ctx, const ArDims& d, ArBuffers& b, const Tensor& decoded, int64_t t0,
              int64_t W, int64_t hop, float alpha);

// The crossfade weight of frame k (0 ≤ k < W) of a window of W frames, windows every hop frames
// (W / 2 ≤ hop ≤ W): with o = W − hop frames of overlap, sin²(π (k + ½) / 2o) rising over the
// first o frames, 1 between, and 1 minus the rise over the last o, so two overlapping windows'
// weights sum to 1 (a periodic Hann window at hop = W / 2). shaders/ar_feedback.comp has the same.
float sem_crossfade(int64_t k, int64_t W, int64_t hop);

}  // namespace casg
