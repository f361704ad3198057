#include "kernels/attention_gemm.hpp"

#include <cmath>

#include "kernels/gemm.hpp"
#include "kernels/softmax.hpp"
#include "kernels/transpose.hpp"

namespace casg {

void attention_by_gemm(Context& ctx, const Tensor& q, const Tensor& k, const Tensor& v, int64_t H,
                       Tensor& scores, AttentionScratch& s, Tensor& o) {
  const int64_t T = s.T, Tp = s.Tp, E = q.dim(1), hd = E / H;
  expect_shape("attention_by_gemm", "scores", scores, {H, T, Tp});
  transpose_blocks(ctx, k, T, E, 1, s.kt, Tp);
  transpose_blocks(ctx, q, T, H, hd, s.qh);
  transpose_blocks(ctx, v, T, H, hd, s.vh, Tp);
  // scores_h += scale * Q_h · K_hᵀ
  const GemmArgs scores_g{.M = T,
                          .N = Tp,
                          .K = hd,
                          .alpha = 1.0f / std::sqrt(float(hd)),
                          .beta = 1.0f,
                          .batch = H,
                          .a_stride = T * hd,
                          .b_stride = hd * Tp,
                          .c_stride = T * Tp};
  gemm(ctx, s.qh, s.kt, Tensor(), scores, scores_g);
  Tensor rows = scores.reshaped({H * T, Tp});
  softmax_forward(ctx, rows, rows);
  // o[:, h*hd : h*hd+hd] = P_h · V_h
  const GemmArgs out_g{.M = T,
                       .N = hd,
                       .K = Tp,
                       .ldc = E,
                       .batch = H,
                       .a_stride = T * Tp,
                       .b_stride = Tp * hd,
                       .c_stride = hd};
  gemm(ctx, scores, s.vh, Tensor(), o, out_g);
}

}  // namespace casg
