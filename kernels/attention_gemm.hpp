#pragma once
// Attention of one sequence as two batched GEMMs (kernels/gemm.hpp: every head in one dispatch)
// and a softmax: scores_h = bias_h + Q_h K_hᵀ / sqrt(hd), O_h = softmax(scores_h) V_h. Where
// attention.hpp's fused kernel keeps no score matrix, this one writes it, and on lavapipe runs
// several times faster at WavLM's sizes (T ~500, hd 64; docs/BENCHMARKS.md); WavLM needs the
// matrix anyway for its per-sequence relative-position bias.
#include "kernels/context.hpp"

namespace casg {

// Head-major operands, allocated once per sequence length. Key positions are padded to Tp (a
// multiple of 4, so the score GEMMs take the vec4 GEMM): Kᵀ's pad columns and V's pad rows stay
// zero, and the caller's bias must mask the pad columns.
struct AttentionScratch {
  int64_t T, Tp;
  Tensor kt, qh, vh;  // Kᵀ [E, Tp] (head h: rows h*hd ..), Q [H, T, hd], V [H, Tp, hd]
  AttentionScratch(Context& ctx, int64_t T_, int64_t E, int64_t H)
      : T(T_),
        Tp((T_ + 3) / 4 * 4),
        kt(ctx.zeros({E, Tp})),
        qh(ctx.zeros({H, T, E / H})),
        vh(ctx.zeros({H, Tp, E / H})) {}
};

// q, k, v, o [T, E] (head h owns columns h*hd .. h*hd+hd-1, E = H * hd). scores [H, T, Tp] holds
// the bias on entry (a large negative value in columns j >= T) and the probabilities on return.
void attention_by_gemm(Context& ctx, const Tensor& q, const Tensor& k, const Tensor& v, int64_t H,
                       Tensor& scores, AttentionScratch& s, Tensor& o);

}  // namespace casg
