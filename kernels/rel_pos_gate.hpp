#pragma once
// WavLM's gated relative position bias (HF WavLMAttention), built per layer for one sequence:
//   out[h, i, j] = gate[i, h] * rel[j - i + T - 1, h]
//   gate[i, h]   = a * (b * gru_const[h] - 1) + 2,  a, b = sigmoid(logits[i, h, 0 | 1])
// rel [2T-1, H] holds the bucket embedding for every offset j - i (gathered once per sequence);
// logits [T, H, 2] are gru_rel_pos_linear's 8 outputs summed in fours (folded into the weights,
// see model/wavlm.cpp); out [H, T, Tk] is the additive attention bias. Tk >= T pads each row
// (e.g. to a multiple of 4 for the vec4 GEMM) with kMasked, which softmax turns into 0.
#include "kernels/context.hpp"

namespace casg {

constexpr float kMasked = -1e30f;

void rel_pos_gate(Context& ctx, const Tensor& rel, const Tensor& logits, const Tensor& gru_const,
                  Tensor& out);

void rel_pos_gate_cpu(const float* rel, const float* logits, const float* gru_const, int64_t H,
                      int64_t T, int64_t Tk, float* out);

}  // namespace casg
