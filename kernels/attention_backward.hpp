#pragma once
// Multi-head attention backward, for attention() and attention_block() (kernels/attention.hpp,
// same layouts, scale, bias and top-left causal mask). The scores are recomputed, not saved:
//   S = scale Q Kᵀ + bias (+ mask), P = softmax(S), dV = Pᵀ dO, dP = dO Vᵀ,
//   dS = P ⊙ (dP − rowsum(P ⊙ dP)), dQ = scale dS K, dK = scale dSᵀ Q, dbias = Σ_batch dS.
// Vulkan (shaders/attention_backward.comp): one workgroup per query row computes P, dS (kept in
// [B, heads, Tq, Tk] scratch buffers) and dQ; one workgroup per key row gathers dK and dV (no
// atomics); dbias sums dS over the batch. Tq, Tk <= 1024 (rows are held in shared memory); the
// scratch is 8·B·heads·Tq·Tk bytes, fine for the training windows (T <= 256).
#include "kernels/attention.hpp"
#include "kernels/context.hpp"

namespace casg {

// q [B, Tq, heads*dim], k and v [B, Tk, heads*dim], dout [B, Tq, heads*dim]. dq, dk, dv
// (overwritten) may each be null; dbias ([heads, Tq, Tk], accumulated +=) may be null, and
// needs bias given. scale <= 0 means 1/sqrt(dim).
void attention_backward(Context& ctx, const Tensor& q, const Tensor& k, const Tensor& v,
                        int64_t heads, const Tensor& bias, bool causal, const Tensor& dout,
                        Tensor* dq, Tensor* dk, Tensor* dv, Tensor* dbias = nullptr,
                        float scale = 0.0f);

// Gradients of attention_block's weights, in linear_backward's GEMM layouts, accumulated (+=).
struct AttentionGrads {
  Tensor in_w_t;   // [E, 3E]  (in_proj_weight [3E, E] transposed)
  Tensor in_b;     // [3E]
  Tensor out_w_t;  // [E, E]   (out_proj.weight transposed)
  Tensor out_b;    // [E]
};
AttentionGrads attention_grads(Context& ctx, const AttentionWeights& w);  // zero-filled

// Backward of attention_block(x, w, heads, bias, causal): recomputes qkv = x W_inᵀ + b_in, then
// d(o) = dout · W_out, the attention backward (which also rebuilds o = P V for dW_out), and the
// input projection's backward. dx [B, T, E] (overwritten) and dbias may be null.
void attention_block_backward(Context& ctx, const Tensor& x, const AttentionWeights& w,
                              int64_t heads, const Tensor& bias, bool causal, const Tensor& dout,
                              Tensor* dx, AttentionGrads& grads, Tensor* dbias = nullptr);

}  // namespace casg
