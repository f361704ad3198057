#include "kernels/linear.hpp"

#include <vector>

#include "core/error.hpp"
#include "kernels/gemm.hpp"

namespace casg {

LinearWeights pack_linear(Context& ctx, const float* w, const float* b, int64_t out, int64_t in,
                          LinearLayouts layouts) {
  std::vector<float> w_t(static_cast<size_t>(in * out));
  for (int64_t o = 0; o < out; ++o)
    for (int64_t i = 0; i < in; ++i) w_t[i * out + o] = w[o * in + i];
  LinearWeights lw;
  lw.in = in;
  lw.out = out;
  if (layouts == LinearLayouts::both) lw.w = ctx.from({out, in}, w);
  lw.w_t = ctx.from({in, out}, w_t);
  if (b) lw.bias = ctx.from({out}, b);
  return lw;
}

void linear_forward(Context& ctx, const Tensor& x, const LinearWeights& lw, Tensor& y,
                    Activation act, float beta) {
  check(x.rank() >= 1 && x.dim(-1) == lw.in,
        "linear: input " + shape_str(x.shape()) + " does not end in " + std::to_string(lw.in));
  const int64_t rows = x.numel() / lw.in;
  check(y.numel() == rows * lw.out, "linear: output " + shape_str(y.shape()) + " is not " +
                                        std::to_string(rows) + " x " + std::to_string(lw.out));
  GemmArgs g;
  g.M = rows;
  g.N = lw.out;
  g.K = lw.in;
  g.act = act;
  g.beta = beta;
  g.trans_b = rows <= 8 && !lw.w.empty();  // few rows: stream the [out, in] rows (GEMV path)
  gemm(ctx, x, g.trans_b ? lw.w : lw.w_t, lw.bias, y, g);
}

void linear_backward(Context& ctx, const Tensor& dy, const Tensor& x, const LinearWeights& lw,
                     Tensor* dx, Tensor* dw_t, Tensor* db) {
  const int64_t rows = x.numel() / lw.in;
  check(dy.numel() == rows * lw.out, "linear_backward: dy " + shape_str(dy.shape()) +
                                         " does not match the forward output");
  if (dx) {  // dX[M,in] = dY[M,out] · W[out,in] (= W_t[in,out]ᵀ without the [out,in] layout)
    GemmArgs g;
    g.M = rows;
    g.N = lw.in;
    g.K = lw.out;
    g.trans_b = lw.w.empty();
    gemm(ctx, dy, g.trans_b ? lw.w_t : lw.w, Tensor(), *dx, g);
  }
  if (dw_t) {  // dW_t[in,out] += X[M,in]ᵀ · dY[M,out]
    GemmArgs g;
    g.M = lw.in;
    g.N = lw.out;
    g.K = rows;
    g.trans_a = true;
    g.beta = 1.0f;
    gemm(ctx, x, dy, Tensor(), *dw_t, g);
  }
  if (db) {  // db[out] += 1ᵀ · dY, a GEMM with a ones vector keeps it on one kernel
    Tensor ones = ctx.ones(rows);
    GemmArgs g;
    g.M = 1;
    g.N = lw.out;
    g.K = rows;
    g.beta = 1.0f;
    gemm(ctx, ones, dy, Tensor(), *db, g);
  }
}

}  // namespace casg
