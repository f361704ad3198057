#include "model/sem.hpp"

#include "kernels/elementwise.hpp"
#include "kernels/gemm.hpp"
#include "model/params.hpp"

namespace casg::model {

SemWeights pack_sem(Context& ctx, const HostParams& p, const ModelConfig& c) {
  SemWeights w;
  w.Dp = c.pose_dims();
  w.H = c.sem_hidden;
  w.L = c.sem_layers;
  w.D = c.sem_latent;
  w.enc = pack_gru_param(ctx, p, "sem.encoder.gru", w.Dp, w.H, c.sem_layers);
  w.dec = pack_gru_param(ctx, p, "sem.decoder.gru", w.D, w.H, c.sem_layers);
  w.latent = pack_linear_param(ctx, p, "sem.encoder.latent");
  w.out = pack_linear_param(ctx, p, "sem.decoder.output");
  const HostParam& cb = param(p, "sem.codebook");
  w.codebook = pack_codebook(ctx, cb.data.data(), cb.shape[0], cb.shape[1]);
  return w;
}

SemScratch sem_scratch(Context& ctx, const SemWeights& w, int64_t W, int64_t B) {
  SemScratch s;
  s.W = W;
  s.B = B;
  s.enc_out = ctx.zeros({W, B, w.H});
  s.h_n = ctx.zeros({w.L, B, w.H});
  s.latent = ctx.zeros({B, w.D});
  s.indices = ctx.zeros({B});
  s.quantized = ctx.zeros({B, w.D});
  s.zeros = ctx.zeros({W, B, w.D});
  s.repeated = ctx.zeros({W, B, w.D});
  s.dec_out = ctx.zeros({W, B, w.H});
  return s;
}

void sem_forward(Context& ctx, const SemWeights& w, const Tensor& window, SemScratch& s, Tensor& decoded) {
  const int64_t W = s.W, B = s.B;
  expect_shape("sem", "window", window, {W, B, w.Dp});
  expect_shape("sem", "decoded", decoded, {W, B, w.Dp});
  gru_forward(ctx, w.enc, window, Tensor(), s.enc_out, &s.h_n);
  // Latent from the last layer's final state: rows (L - 1) * B .. of h_n.
  GemmArgs g;
  g.M = B;
  g.N = w.D;
  g.K = w.H;
  g.a_offset = (w.L - 1) * B * w.H;
  g.trans_b = B <= 8;
  gemm(ctx, s.h_n, g.trans_b ? w.latent.w : w.latent.w_t, w.latent.bias, s.latent, g);
  vq_search(ctx, s.latent, w.codebook, s.indices, &s.quantized);
  axpby(ctx, 0.0f, s.zeros, 1.0f, s.quantized, s.repeated);  // broadcast over the W steps
  gru_forward(ctx, w.dec, s.repeated, Tensor(), s.dec_out);
  Tensor flat = decoded.reshaped({W * B, w.Dp});
  linear_forward(ctx, s.dec_out.reshaped({W * B, w.H}), w.out, flat);
}

}  // namespace casg::model
