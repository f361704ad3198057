#pragma once
// SEM, the stage-1 VQ-VAE (frozen at generation): a window of W poses (encoder layout,
// normalised) -> GRU encoder -> last hidden state -> Linear -> latent -> nearest codebook entry
// -> GRU decoder fed the quantized latent at every one of W steps -> Linear -> W poses.
#include "kernels/context.hpp"
#include "kernels/gru.hpp"
#include "kernels/linear.hpp"
#include "kernels/vq.hpp"
#include "model/config.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

struct SemWeights {
  GruWeights enc, dec;
  LinearWeights latent, out;
  VqCodebook codebook;
  int64_t Dp = 0, H = 0, L = 0, D = 0;
};
SemWeights pack_sem(Context& ctx, const HostParams& p, const ModelConfig& c);

// Buffers for one (W, B), made once and reused by every window of a generation.
struct SemScratch {
  Tensor enc_out, h_n, latent, indices, quantized, zeros, repeated, dec_out;
  int64_t W = 0, B = 0;
};
SemScratch sem_scratch(Context& ctx, const SemWeights& w, int64_t W, int64_t B);

// window [W, B, Dp] -> decoded [W, B, Dp]; the chosen code per item lands in s.indices [B].
void sem_forward(Context& ctx, const SemWeights& w, const Tensor& window, SemScratch& s, Tensor& decoded);

}  // namespace casg::model
