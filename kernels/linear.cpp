#include "kernels/linear.hpp"

#include <vector>

#include "core/error.hpp"
#include "kernels/gemm.hpp"

namespace casg {

namespace {

// gemv_packed reads x as vec4s: its width and where it starts must be multiples of 4. A layer
// whose input is not keeps its dequantised values in the GEMM layout for its products.
bool packed_input(int64_t in, int64_t x_offset) { return in % 4 == 0 && x_offset % 4 == 0; }

}  // namespace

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

LinearWeights pack_linear_quantized(Context& ctx, const QuantizedMatrix& w, const float* b) {
  LinearWeights lw;
  if (!packed_input(w.cols, 0)) {
    const std::vector<float> values = dequantize(w);
    lw = pack_linear(ctx, values.data(), b, w.rows, w.cols, LinearLayouts::gemm_only);
  } else {
    lw.in = w.cols;
    lw.out = w.rows;
    if (b) lw.bias = ctx.from({w.rows}, b);
  }
  lw.w_packed = pack_matrix(ctx, w);
  return lw;
}

void linear_forward(Context& ctx, const Tensor& x, const LinearWeights& lw, Tensor& y,
                    Activation act, float beta) {
  check(x.rank() >= 1 && x.dim(-1) == lw.in, [&] {
    return "linear: input " + shape_str(x.shape()) + " does not end in " + std::to_string(lw.in);
  });
  const int64_t rows = x.numel() / lw.in;
  check(y.numel() == rows * lw.out, [&] {
    return "linear: output " + shape_str(y.shape()) + " is not " + std::to_string(rows) + " x " +
           std::to_string(lw.out);
  });
  linear_into(ctx, x, lw, y, {.rows = rows, .act = act, .beta = beta});
}

void linear_into(Context& ctx, const Tensor& x, const LinearWeights& lw, Tensor& y,
                 const LinearSlice& slice) {
  if (!lw.w_packed.words.empty() && packed_input(lw.in, slice.x_offset)) {
    const GemmArgs g{.M = slice.rows,
                     .N = lw.out,
                     .K = lw.in,
                     .beta = slice.beta,
                     .act = slice.act,
                     .a_offset = slice.x_offset,
                     .c_offset = slice.y_offset,
                     .ldc = slice.y_stride};
    return gemv_packed(ctx, x, lw.w_packed, slice.with_bias ? lw.bias : Tensor(), y, g);
  }
  check(!lw.w_t.empty(), [&] {  // a lambda: no message is built in the frame loop
    return "linear: a packed layer's input must start at a multiple of 4 floats (x_offset " +
           std::to_string(slice.x_offset) + ")";
  });
  const bool weight_rows = takes_gemv_path(slice.rows) && !lw.w.empty();
  const GemmArgs g{.M = slice.rows,
                   .N = lw.out,
                   .K = lw.in,
                   .trans_b = weight_rows,
                   .beta = slice.beta,
                   .act = slice.act,
                   .a_offset = slice.x_offset,
                   .c_offset = slice.y_offset,
                   .ldc = slice.y_stride};
  gemm(ctx, x, weight_rows ? lw.w : lw.w_t, slice.with_bias ? lw.bias : Tensor(), y, g);
}

void linear_backward(Context& ctx, const Tensor& dy, const Tensor& x, const LinearWeights& lw,
                     Tensor* dx, Tensor* dw_t, Tensor* db) {
  check(lw.w_packed.words.empty(),
        "linear_backward: a layer with packed weights is for inference only");
  const int64_t rows = x.numel() / lw.in;
  check(dy.numel() == rows * lw.out, [&] {
    return "linear_backward: dy " + shape_str(dy.shape()) + " does not match the forward output";
  });
  if (dx) {  // dX[M,in] = dY[M,out] · W[out,in] (= W_t[in,out]ᵀ without the [out,in] layout)
    const GemmArgs g{.M = rows, .N = lw.in, .K = lw.out, .trans_b = lw.w.empty()};
    gemm(ctx, dy, g.trans_b ? lw.w_t : lw.w, Tensor(), *dx, g);
  }
  if (dw_t) {  // dW_t[in,out] += X[M,in]ᵀ · dY[M,out]
    const GemmArgs g{.M = lw.in, .N = lw.out, .K = rows, .trans_a = true, .beta = 1.0f};
    gemm(ctx, x, dy, Tensor(), *dw_t, g);
  }
  if (db) {  // db[out] += 1ᵀ · dY, a GEMM with a ones vector keeps it on one kernel
    Tensor ones = ctx.ones(rows);
    const GemmArgs g{.M = 1, .N = lw.out, .K = rows, .beta = 1.0f};
    gemm(ctx, ones, dy, Tensor(), *db, g);
  }
}

}  // namespace casg
