#include "model/gesture_encoder.hpp"

#include <cmath>

#include "core/error.hpp"
#include "kernels/activation.hpp"
#include "kernels/attention_backward.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/layernorm.hpp"
#include "kernels/linear.hpp"
#include "kernels/mean_time.hpp"
#include "kernels/transpose.hpp"

namespace casg::model {

void visit_gesture_encoder_params(ParamVisitor& v, const ModelConfig& c, GestureEncoderWeights& w) {
  const int64_t Dp = c.pose_dims(), Sh = c.style_hidden, S = c.style_dim, K = c.style_kernel;
  GestureEncoderWeights::Grads& g = w.grad;
  visit_conv(v, "gesture.conv1", Sh, Dp, K, w.c1w, w.c1b, g.c1w, g.c1b);
  visit_layer_norm(v, "gesture.norm1", Sh, w.n1g, w.n1b, g.n1g, g.n1b);
  visit_conv(v, "gesture.conv2", S, Sh, K, w.c2w, w.c2b, g.c2w, g.c2b);
  visit_layer_norm(v, "gesture.norm2", S, w.n2g, w.n2b, g.n2g, g.n2b);
  const size_t blocks = size_t(c.style_blocks);
  w.attn.resize(blocks), w.attn_g.resize(blocks), w.attn_b.resize(blocks);
  g.attn.resize(blocks), g.attn_g.resize(blocks), g.attn_b.resize(blocks);
  for (size_t i = 0; i < blocks; ++i) {
    const std::string a = "gesture.attn" + std::to_string(i);
    v.attention(a, S, w.attn[i], g.attn[i]);
    visit_layer_norm(v, a + ".norm", S, w.attn_g[i], w.attn_b[i], g.attn_g[i], g.attn_b[i]);
  }
  v.linear("gesture.head", 2 * S, S, 0, w.head, g.head);
}

GestureEncoderWeights pack_gesture_encoder(Context& ctx, const HostParams& p,
                                           const ModelConfig& c) {
  GestureEncoderWeights w;
  w.Dp = c.pose_dims();
  w.Sh = c.style_hidden;
  w.S = c.style_dim;
  w.K = c.style_kernel;
  w.heads = c.style_heads;
  PackVisitor pack(ctx, p);
  visit_gesture_encoder_params(pack, c, w);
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

// The block's backward: dy [B, T, Cout] -> dx [B, Cin, T] (when wanted) and its weight
// gradients.
void conv_norm_backward(Context& ctx, const GestureEncoderWeights& w, const Tensor& dy,
                        const Tensor& x, const Tensor& cw, const Tensor& gamma,
                        const GestureEncoderActivations::ConvNorm& s, Tensor* dx, Tensor& dcw,
                        Tensor& dcb, Tensor& dgamma, Tensor& dbeta) {
  Tensor dact_tc = ctx.zeros(s.act_tc.shape()), dact = ctx.zeros(s.act.shape()),
         dconv = ctx.zeros(s.conv.shape());
  layernorm_backward(ctx, dy, s.act_tc, gamma, s.mean, s.rstd, &dact_tc, &dgamma, &dbeta);
  transpose(ctx, dact_tc, dact);
  activation_backward(ctx, s.conv, dact, dconv, Activation::relu);
  conv1d_backward(ctx, dconv, x, cw, dx, &dcw, &dcb, gesture_conv_args(w));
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

void gesture_encoder_backward(Context& ctx, GestureEncoderWeights& w, const Tensor& x,
                              const GestureEncoderActivations& s, const Tensor& dstats) {
  const int64_t B = x.dim(0), T = x.dim(2), S = w.S;
  GestureEncoderWeights::Grads& g = w.grad;
  Tensor dpooled = ctx.zeros({B, S});
  linear_backward(ctx, dstats, s.pooled, w.head, &dpooled, &g.head.w_t, &g.head.b);
  Tensor dh = ctx.zeros({B, T, S});
  mean_time_backward(ctx, dpooled, dh);
  for (size_t i = w.attn.size(); i-- > 0;) {
    Tensor dres = ctx.zeros({B, T, S}), dhin = ctx.zeros({B, T, S});
    layernorm_backward(ctx, dh, s.res[i], w.attn_g[i], s.mean[i], s.rstd[i], &dres, &g.attn_g[i],
                       &g.attn_b[i]);
    attention_block_backward(ctx, s.hin[i], w.attn[i], w.heads, Tensor(), false, dres, &dhin,
                             g.attn[i]);
    add(ctx, dres, dhin, dhin);  // the residual's path
    dh = dhin;
  }
  // The positional encoding is a constant: dh is the second block's output gradient.
  Tensor dn1c = ctx.zeros({B, w.Sh, T}), dn1 = ctx.zeros({B, T, w.Sh});
  conv_norm_backward(ctx, w, dh, s.n1c, w.c2w, w.n2g, s.b2, &dn1c, g.c2w, g.c2b, g.n2g, g.n2b);
  transpose(ctx, dn1c, dn1);
  conv_norm_backward(ctx, w, dn1, x, w.c1w, w.n1g, s.b1, nullptr, g.c1w, g.c1b, g.n1g, g.n1b);
}

}  // namespace casg::model
