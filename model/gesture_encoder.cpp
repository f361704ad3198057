#include "model/gesture_encoder.hpp"

#include <cmath>

#include "kernels/activation.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/layernorm.hpp"
#include "kernels/mean_time.hpp"
#include "kernels/transpose.hpp"
#include "model/params.hpp"

namespace casg::model {

GestureEncoderWeights pack_gesture_encoder(Context& ctx, const HostParams& p,
                                           const ModelConfig& c) {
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

Conv1dArgs gesture_conv_args(const GestureEncoderWeights& w) {
  const int64_t pad = (w.K - 1) / 2;
  return {.pad_left = pad, .pad_right = pad, .padding = Padding::replicate};
}

namespace {

// x [B, Cin, T] -> conv -> ReLU -> LayerNorm over channels -> s.out [B, T, Cout].
void conv_norm_forward(Context& ctx, const GestureEncoderWeights& w, const Tensor& x,
                       const Tensor& cw, const Tensor& cb, const Tensor& gamma, const Tensor& beta,
                       GestureEncoderActivations::ConvNorm& s) {
  const int64_t B = x.dim(0), Co = cw.dim(0), T = x.dim(2);
  s.conv = ctx.zeros({B, Co, T});
  s.act = ctx.zeros({B, Co, T});
  s.act_tc = ctx.zeros({B, T, Co});
  s.out = ctx.zeros({B, T, Co});
  s.mean = ctx.zeros({B * T});
  s.rstd = ctx.zeros({B * T});
  conv1d_forward(ctx, x, cw, cb, s.conv, gesture_conv_args(w));
  activation_forward(ctx, s.conv, s.act, Activation::relu);
  transpose(ctx, s.act, s.act_tc);
  layernorm_forward(ctx, s.act_tc, gamma, beta, 1e-5f, s.out, &s.mean, &s.rstd);
}

}  // namespace

void gesture_encoder_forward(Context& ctx, const GestureEncoderWeights& w, const Tensor& x,
                             Tensor& stats, GestureEncoderActivations* saved) {
  check(x.rank() == 3 && x.dim(1) == w.Dp && x.dim(2) >= 1,
        "gesture encoder: input " + shape_str(x.shape()) + ", expected [B, " +
            std::to_string(w.Dp) + ", T]");
  const int64_t B = x.dim(0), T = x.dim(2);
  expect_shape("gesture encoder", "stats", stats, {B, 2 * w.S});
  GestureEncoderActivations local;
  GestureEncoderActivations& s = saved ? *saved : local;
  conv_norm_forward(ctx, w, x, w.c1w, w.c1b, w.n1g, w.n1b, s.b1);
  s.n1c = ctx.zeros({B, w.Sh, T});
  transpose(ctx, s.b1.out, s.n1c);
  conv_norm_forward(ctx, w, s.n1c, w.c2w, w.c2b, w.n2g, w.n2b, s.b2);
  Tensor pe = ctx.from({T, w.S}, positional_encoding(T, w.S)), h = ctx.zeros({B, T, w.S});
  add(ctx, s.b2.out, pe, h);
  s.hin.clear(), s.att.clear(), s.res.clear(), s.mean.clear(), s.rstd.clear();
  for (size_t i = 0; i < w.attn.size(); ++i) {
    Tensor att = ctx.zeros({B, T, w.S}), res = ctx.zeros({B, T, w.S}), out = ctx.zeros({B, T, w.S}),
           mean = ctx.zeros({B * T}), rstd = ctx.zeros({B * T});
    attention_block(ctx, h, w.attn[i], w.heads, Tensor(), false, att);
    add(ctx, h, att, res);
    layernorm_forward(ctx, res, w.attn_g[i], w.attn_b[i], 1e-5f, out, &mean, &rstd);
    s.hin.push_back(h), s.att.push_back(att), s.res.push_back(res), s.mean.push_back(mean),
        s.rstd.push_back(rstd);
    h = out;
  }
  s.hfin = h;
  s.pooled = ctx.zeros({B, w.S});
  mean_time_forward(ctx, h, s.pooled);
  linear_forward(ctx, s.pooled, w.head, stats);
}

}  // namespace casg::model
