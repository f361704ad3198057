#pragma once
// Gesture (style) encoder: motion features of a reference clip (encoder layout, normalised with
// the input statistics) -> Conv1d k + ReLU + LayerNorm -> Conv1d k + ReLU + LayerNorm ->
// sinusoidal positional encoding -> self-attention blocks (x = LayerNorm(x + MHA(x))) -> mean over
// time -> Linear -> mu | logvar. Convs use replicate padding (k - 1) / 2 each side.
#include <vector>

#include "kernels/attention.hpp"
#include "kernels/context.hpp"
#include "kernels/conv1d.hpp"
#include "model/config.hpp"
#include "model/params.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

struct GestureEncoderWeights {
  Tensor c1w, c1b, n1g, n1b, c2w, c2b, n2g, n2b;
  std::vector<AttentionWeights> attn;
  std::vector<Tensor> attn_g, attn_b;
  LinearWeights head;
  int64_t Dp = 0, Sh = 0, S = 0, K = 0, heads = 1;
  struct Grads {
    Tensor c1w, c1b, n1g, n1b, c2w, c2b, n2g, n2b;
    std::vector<AttentionGrads> attn;
    std::vector<Tensor> attn_g, attn_b;
    LinearGrads head;
  } grad;  // training's (train/trainable), accumulated by gesture_encoder_backward
};
// The module's parameter list (model/params.hpp).
void visit_gesture_encoder_params(ParamVisitor& v, const ModelConfig& c, GestureEncoderWeights& w);
GestureEncoderWeights pack_gesture_encoder(Context& ctx, const HostParams& p, const ModelConfig& c);

// PE[t, 2i] = sin(t / 10000^(2i/D)), PE[t, 2i + 1] = cos(...): [T, D].
std::vector<float> positional_encoding(int64_t T, int64_t D);

// The convs' arguments: same length, replicate padding (k - 1) / 2 each side.
Conv1dArgs gesture_conv_args(const GestureEncoderWeights& w);

// What the gesture encoder's backward needs. Per conv block (conv -> ReLU ->
// LayerNorm over channels): the conv's output, the ReLU's and its time-major copy, the norm's
// output and statistics; the first block's output channel-first (the second's input); per
// attention block its input, attention output, residual sum and norm statistics; the last
// hidden state and its mean over time.
struct GestureEncoderActivations {
  struct ConvNorm {
    Tensor conv, act, act_tc, out, mean, rstd;
  };
  ConvNorm b1, b2;
  Tensor n1c;
  std::vector<Tensor> hin, att, res, mean, rstd;
  Tensor hfin, pooled;
};

// x [B, Dp, Ts] (channel-major) -> stats [B, 2S] = mu | logvar; training keeps the activations
// in `saved`, generation passes none.
void gesture_encoder_forward(Context& ctx, const GestureEncoderWeights& w, const Tensor& x,
                             Tensor& stats, GestureEncoderActivations* saved = nullptr);
// dstats [B, 2S] -> the encoder's weight gradients (w.grad, accumulated); the input clip takes
// none (it is data).
void gesture_encoder_backward(Context& ctx, GestureEncoderWeights& w, const Tensor& x,
                              const GestureEncoderActivations& s, const Tensor& dstats);

}  // namespace casg::model
