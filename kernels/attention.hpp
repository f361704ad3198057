#pragma once
// Multi-head attention: O = softmax(scale · Q Kᵀ + bias + mask) · V per (batch, head), one fused
// Vulkan kernel (scores, streaming softmax and ·V per block of query rows; no score matrix in
// memory). Layouts are batch-first with heads packed along the last dim, as linear layers produce
// them: q [B, Tq, heads*dim], k and v [B, Tk, heads*dim], out [B, Tq, heads*dim] (head h owns
// columns h*dim .. h*dim+dim-1). bias, when given, is [heads, Tq, Tk] and shared by the batch
// (relative-position biases). The causal mask is top-left aligned: query i sees keys j <= i
// (PyTorch's scaled_dot_product_attention(is_causal=True)).
#include "kernels/context.hpp"
#include "kernels/linear.hpp"
#include "kernels/variants.hpp"

namespace casg {

// scale <= 0 means 1/sqrt(dim). bias may be empty.
void attention(Context& ctx, const Tensor& q, const Tensor& k, const Tensor& v, int64_t heads,
               const Tensor& bias, bool causal, Tensor& out, float scale = 0.0f);
// With a given tile (kernels/variants.hpp) rather than the device's: the tests and the tuner.
void attention(Context& ctx, const Tensor& q, const Tensor& k, const Tensor& v, int64_t heads,
               const Tensor& bias, bool causal, Tensor& out, float scale, const TileVariant& tile);

// Self-attention block (torch.nn.MultiheadAttention, batch_first=True, no dropout):
// qkv = x·W_inᵀ + b_in (one GEMM), attention, out = o·W_outᵀ + b_out. 3 dispatches.
struct AttentionWeights {
  LinearWeights in_proj;   // [E, 3E] packed: columns q | k | v
  LinearWeights out_proj;  // [E, E]
  int64_t embed = 0;
};

// PyTorch layout: in_proj_weight [3E, E] (rows q, k, v), in_proj_bias [3E], out_proj.weight
// [E, E], out_proj.bias [E]; biases may be null.
AttentionWeights pack_attention(Context& ctx, const float* in_proj_w, const float* in_proj_b,
                                const float* out_w, const float* out_b, int64_t embed);

// x [B, T, E] -> out [B, T, E]. bias as for attention(), [heads, T, T] or empty.
void attention_block(Context& ctx, const Tensor& x, const AttentionWeights& w, int64_t heads,
                     const Tensor& bias, bool causal, Tensor& out);

}  // namespace casg
