#include "model/gesture_encoder.hpp"

#include <cmath>

#include "kernels/conv1d.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/layernorm.hpp"
#include "kernels/mean_time.hpp"
#include "kernels/model_ops.hpp"
#include "model/params.hpp"

namespace casg::model {

GestureEncoderWeights pack_gesture_encoder(Context& ctx, const HostParams& p, const ModelConfig& c) {
  GestureEncoderWeights w;
  w.Dp = c.pose_dims();
  w.Sh = c.style_hidden;
  w.S = c.style_dim;
  w.K = c.style_kernel;
  w.heads = c.style_heads;
  w.c1w = upload(ctx, p, "gesture.conv1.weight");
  w.c1b = upload(ctx, p, "gesture.conv1.bias");
  w.n1g = upload(ctx, p, "gesture.norm1.weight");
  w.n1b = upload(ctx, p, "gesture.norm1.bias");
  w.c2w = upload(ctx, p, "gesture.conv2.weight");
  w.c2b = upload(ctx, p, "gesture.conv2.bias");
  w.n2g = upload(ctx, p, "gesture.norm2.weight");
  w.n2b = upload(ctx, p, "gesture.norm2.bias");
  for (int i = 0; i < c.style_blocks; ++i) {
    const std::string a = "gesture.attn" + std::to_string(i);
    w.attn.push_back(pack_attention(ctx, param(p, a + ".in_proj_weight").data.data(),
                                    param(p, a + ".in_proj_bias").data.data(),
                                    param(p, a + ".out_proj.weight").data.data(),
                                    param(p, a + ".out_proj.bias").data.data(), w.S));
    w.attn_g.push_back(upload(ctx, p, a + ".norm.weight"));
    w.attn_b.push_back(upload(ctx, p, a + ".norm.bias"));
  }
  w.head = pack_linear_param(ctx, p, "gesture.head");
  return w;
}

std::vector<float> positional_encoding(int64_t T, int64_t D) {
  std::vector<float> pe(static_cast<size_t>(T * D));
  for (int64_t t = 0; t < T; ++t)
    for (int64_t i = 0; i < D; ++i) {
      const double f = std::pow(10000.0, -double(2 * (i / 2)) / double(D));
      pe[t * D + i] = static_cast<float>(i % 2 == 0 ? std::sin(t * f) : std::cos(t * f));
    }
  return pe;
}

void gesture_encoder_forward(Context& ctx, const GestureEncoderWeights& w, const Tensor& x, Tensor& stats) {
  check(x.rank() == 3 && x.dim(0) == 1 && x.dim(1) == w.Dp && x.dim(2) >= 1,
        "gesture encoder: input " + shape_str(x.shape()) + ", expected [1, " + std::to_string(w.Dp) + ", T]");
  expect_shape("gesture encoder", "stats", stats, {1, 2 * w.S});
  const int64_t T = x.dim(2);
  Conv1dArgs a;
  a.pad_left = a.pad_right = (w.K - 1) / 2;
  a.padding = Padding::replicate;
  a.act = Activation::relu;
  // Block 1: conv -> [1, Sh, T]; LayerNorm over channels needs time-major rows.
  Tensor c1 = scratch(ctx, {1, w.Sh, T}), t1 = scratch(ctx, {1, T, w.Sh});
  conv1d_forward(ctx, x, w.c1w, w.c1b, c1, a);
  Tensor n1 = scratch(ctx, {1, T, w.Sh});
  transpose_last2(ctx, c1, t1);
  layernorm_forward(ctx, t1, w.n1g, w.n1b, 1e-5f, n1);
  transpose_last2(ctx, n1, c1);
  // Block 2.
  Tensor c2 = scratch(ctx, {1, w.S, T}), t2 = scratch(ctx, {1, T, w.S}), h = scratch(ctx, {1, T, w.S});
  conv1d_forward(ctx, c1, w.c2w, w.c2b, c2, a);
  transpose_last2(ctx, c2, t2);
  layernorm_forward(ctx, t2, w.n2g, w.n2b, 1e-5f, h);
  Tensor pe = ctx.from({T, w.S}, positional_encoding(T, w.S));
  if (!ctx.is_cpu()) ctx.keep_alive(pe);
  add(ctx, h, pe, h);
  Tensor att = scratch(ctx, {1, T, w.S}), res = scratch(ctx, {1, T, w.S});
  for (size_t i = 0; i < w.attn.size(); ++i) {
    attention_block(ctx, h, w.attn[i], w.heads, Tensor(), false, att);
    add(ctx, h, att, res);
    layernorm_forward(ctx, res, w.attn_g[i], w.attn_b[i], 1e-5f, h);
  }
  Tensor pooled = scratch(ctx, {1, w.S});
  mean_time_forward(ctx, h, pooled);
  linear_forward(ctx, pooled, w.head, stats);
}

}  // namespace casg::model
