#pragma once
// Gesture (style) encoder: motion features of a reference clip (encoder layout, normalised with
// the input statistics) -> Conv1d k + ReLU + LayerNorm -> Conv1d k + ReLU + LayerNorm ->
// sinusoidal positional encoding -> self-attention blocks (x = LayerNorm(x + MHA(x))) -> mean over
// time -> Linear -> mu | logvar. Convs use replicate padding (k - 1) / 2 each side.
#include <vector>

#include "kernels/attention.hpp"
#include "kernels/context.hpp"
#include "model/config.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

struct GestureEncoderWeights {
  Tensor c1w, c1b, n1g, n1b, c2w, c2b, n2g, n2b;
  std::vector<AttentionWeights> attn;
  std::vector<Tensor> attn_g, attn_b;
  LinearWeights head;
  int64_t Dp = 0, Sh = 0, S = 0, K = 0, heads = 1;
};
GestureEncoderWeights pack_gesture_encoder(Context& ctx, const HostParams& p, const ModelConfig& c);

// PE[t, 2i] = sin(t / 10000^(2i/D)), PE[t, 2i + 1] = cos(...): [T, D].
std::vector<float> positional_encoding(int64_t T, int64_t D);

// x [1, Dp, Ts] (channel-major) -> stats [1, 2S] = mu | logvar.
void gesture_encoder_forward(Context& ctx, const GestureEncoderWeights& w, const Tensor& x, Tensor& stats);

}  // namespace casg::model
