#include "model/sem.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "kernels/activation.hpp"
#include "kernels/concat.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/gemm.hpp"
#include "kernels/gru_backward.hpp"
#include "kernels/mean_time.hpp"
#include "kernels/transpose.hpp"

namespace casg::model {

void visit_sem_params(ParamVisitor& v, const ModelConfig& c, SemWeights& w) {
  const int64_t Dp = c.pose_dims(), H = c.sem_hidden, D = c.sem_latent;
  SemWeights::Grads& g = w.grad;
  v.gru("sem.encoder.gru", Dp, H, c.sem_layers, 0, w.enc, g.enc);
  v.linear("sem.encoder.latent", D, H, 0, w.latent, g.latent);
  v.codebook("sem.codebook", c.sem_codes, D, w.codebook, g.codes);
  v.gru("sem.decoder.gru", D, H, c.sem_layers, 0, w.dec, g.dec);
  if (!c.sem_single_code)
    v.linear("sem.decoder.initial", c.sem_layers * H, D, 0, w.initial, g.initial);
  v.linear("sem.decoder.output", Dp, H, 0, w.out, g.out);
}

SemWeights pack_sem(Context& ctx, const HostParams& p, const ModelConfig& c) {
  SemWeights w;
  w.Dp = c.pose_dims();
  w.H = c.sem_hidden;
  w.L = c.sem_layers;
  w.D = c.sem_latent;
  w.r = c.sem_stride;
  w.single_code = c.sem_single_code;
  PackVisitor pack(ctx, p);
  visit_sem_params(pack, c, w);
  w.W = c.sem_window;
  w.upsample =
      ctx.from({w.W, w.W / w.r}, sem_upsample_matrix(w.W, w.r, c.sem_upsample == "linear"));
  return w;
}

std::vector<float> sem_upsample_matrix(int64_t W, int64_t r, bool linear) {
  const int64_t S = W / r;
  std::vector<float> u(size_t(W * S), 0.0f);
  for (int64_t t = 0; t < W; ++t) {
    if (!linear) {
      u[size_t(t * S + t / r)] = 1.0f;
      continue;
    }
    const double p = std::clamp((double(t) - 0.5 * double(r - 1)) / double(r), 0.0, double(S - 1));
    const int64_t s0 = std::min(int64_t(p), S - 1), s1 = std::min(s0 + 1, S - 1);
    const double f = p - double(s0);
    u[size_t(t * S + s0)] += float(1.0 - f);
    u[size_t(t * S + s1)] += float(f);
  }
  return u;
}

SemScratch sem_scratch(Context& ctx, const SemWeights& w, int64_t B, bool training) {
  const int64_t W = w.W;
  SemScratch s;
  s.W = W;
  s.B = B;
  s.S = W / w.r;
  s.training = training;
  s.enc_out = ctx.zeros({W, B, w.H});
  if (w.single_code) s.h_n = ctx.zeros({w.L, B, w.H});
  s.pooled = ctx.zeros({s.S * B, w.H});
  s.latent = ctx.zeros({s.S * B, w.D});
  s.indices = ctx.zeros({s.S * B});
  s.quantized = ctx.zeros({s.S * B, w.D});
  s.repeated = ctx.zeros({W, B, w.D});
  s.code_mean = ctx.zeros({B, w.D});
  if (!w.single_code) {
    s.initial_pre = ctx.zeros({B, w.L * w.H});
    s.initial_rows = ctx.zeros({B, w.L * w.H});
    s.h0 = ctx.zeros({w.L, B, w.H});
  }
  s.dec_out = ctx.zeros({W, B, w.H});
  if (training) {
    s.enc_acts = gru_activations(ctx, w.enc, W, B);
    s.dec_acts = gru_activations(ctx, w.dec, W, B);
  }
  return s;
}

void sem_upsample_codes(Context& ctx, const SemWeights& w, const Tensor& q, Tensor& rep) {
  const int64_t codes = w.W / w.r;
  const GemmArgs g{.M = w.W, .N = q.numel() / codes, .K = codes};
  gemm(ctx, w.upsample, q, Tensor(), rep, g);
}

void sem_upsample_codes_backward(Context& ctx, const SemWeights& w, const Tensor& drep,
                                 Tensor& dq) {
  const int64_t codes = w.W / w.r;
  const GemmArgs g{.M = codes, .N = dq.numel() / codes, .K = w.W, .trans_a = true};
  gemm(ctx, w.upsample, drep, Tensor(), dq, g);
}

void sem_forward(Context& ctx, const SemWeights& w, const Tensor& window, SemScratch& s,
                 Tensor& decoded) {
  const int64_t W = s.W, B = s.B, S = s.S;
  expect_shape("sem", "window", window, {W, B, w.Dp});
  expect_shape("sem", "decoded", decoded, {W, B, w.Dp});
  GruActivations* enc_acts = s.training ? &s.enc_acts : nullptr;
  GruActivations* dec_acts = s.training ? &s.dec_acts : nullptr;
  gru_forward(ctx, w.enc, window, Tensor(), s.enc_out, w.single_code ? &s.h_n : nullptr, enc_acts);
  if (w.single_code) {
    Tensor last = s.pooled.reshaped({1, B, w.H});
    slice(ctx, s.h_n, 0, w.L - 1, 1, last);  // the last layer's final state
  } else {
    Tensor pooled = s.pooled.reshaped({S, B * w.H});
    mean_time_forward(ctx, s.enc_out.reshaped({S, w.r, B * w.H}),
                      pooled);  // one latent per r frames
  }
  linear_forward(ctx, s.pooled, w.latent, s.latent);
  vq_search(ctx, s.latent, w.codebook, s.indices, &s.quantized);
  sem_upsample_codes(ctx, w, s.quantized, s.repeated);
  Tensor code_mean = s.code_mean.reshaped({1, B * w.D});
  mean_time_forward(ctx, s.quantized.reshaped({1, S, B * w.D}), code_mean);
  if (!w.single_code) {
    linear_forward(ctx, s.code_mean, w.initial, s.initial_pre);
    activation_forward(ctx, s.initial_pre, s.initial_rows, Activation::tanh);
    transpose_blocks(ctx, s.initial_rows, B, w.L, w.H, s.h0);  // [B, L, H] -> [L, B, H]
  }
  gru_forward(ctx, w.dec, s.repeated, s.h0, s.dec_out, nullptr, dec_acts);
  Tensor flat = decoded.reshaped({W * B, w.Dp});
  linear_forward(ctx, s.dec_out.reshaped({W * B, w.H}), w.out, flat);
}

void sem_decoder_backward(Context& ctx, SemWeights& w, const SemScratch& s, const Tensor& ddecoded,
                          Tensor& dq, Tensor& dmean) {
  check(s.training, "sem backward: the forward kept no activations (sem_scratch training)");
  check(!w.single_code, "sem backward: a single-code SEM is not trained");
  const int64_t W = s.W, B = s.B, H = w.H, L = w.L, D = w.D, Dp = w.Dp;
  SemWeights::Grads& g = w.grad;
  Tensor ddec = ctx.zeros({W * B, H});
  linear_backward(ctx, ddecoded.reshaped({W * B, Dp}), s.dec_out.reshaped({W * B, H}), w.out, &ddec,
                  &g.out.w_t, &g.out.b);
  Tensor drep = ctx.zeros({W, B, D}), dh0 = ctx.zeros({L, B, H});
  gru_backward(ctx, w.dec, s.repeated, s.h0, s.dec_acts, s.dec_out, ddec.reshaped({W, B, H}),
               nullptr, &drep, &dh0, g.dec);
  sem_upsample_codes_backward(ctx, w, drep, dq);
  Tensor drows = ctx.zeros({B, L * H}), dpre = ctx.zeros({B, L * H});
  transpose_blocks(ctx, dh0, L, B, H, drows);  // [L, B, H] -> [B, L, H]
  activation_backward(ctx, s.initial_pre, drows, dpre, Activation::tanh);
  linear_backward(ctx, dpre, s.code_mean, w.initial, &dmean, &g.initial.w_t, &g.initial.b);
}

void sem_encoder_backward(Context& ctx, SemWeights& w, const Tensor& window, const SemScratch& s,
                          const Tensor& dq, const Tensor& dmean, const VqTrainConfig& cfg,
                          VqTrainState& state, Tensor& vq_losses) {
  const int64_t W = s.W, B = s.B, S = s.S, H = w.H, D = w.D, r = w.r;
  SemWeights::Grads& g = w.grad;
  // The codes' mean reads each code: its gradient spreads over them.
  Tensor spread = ctx.zeros({1, S, B * D}), dcodes = ctx.zeros({S * B, D});
  mean_time_backward(ctx, dmean.reshaped({1, B * D}), spread);
  add(ctx, dq, spread.reshaped({S * B, D}), dcodes);
  Tensor dlat = ctx.zeros({S * B, D});
  vq_backward(ctx, cfg, s.latent, w.codebook, s.indices, dcodes, dlat, &g.codes, &vq_losses, state);
  Tensor dpooled = ctx.zeros({S * B, H}), denc = ctx.zeros({S, r, B * H});
  linear_backward(ctx, dlat, s.pooled, w.latent, &dpooled, &g.latent.w_t, &g.latent.b);
  mean_time_backward(ctx, dpooled.reshaped({S, B * H}), denc);
  gru_backward(ctx, w.enc, window, Tensor(), s.enc_acts, s.enc_out, denc.reshaped({W, B, H}),
               nullptr, nullptr, nullptr, g.enc);
}

}  // namespace casg::model
