#pragma once
// SEM, the stage-1 temporal VQ-VAE (frozen at generation; docs/MODEL.md "SEM"). A window of W
// poses (encoder layout, normalised), r = sem.stride, S = W / r codes:
//   GRU encoder -> its outputs [W, B, H] averaged over each r frames [S, B, H] -> Linear ->
//   latents [S·B, D] -> nearest codebook entries -> upsampled to the W frames [W, B, D] (each
//   code held for its r frames, or interpolated between neighbours: sem.upsample) ->
//   GRU decoder from h0 = tanh(Linear(mean of the S codes)) -> Linear -> W poses [W, B, Dp].
// So a window decodes to a motion that follows its own sequence of codes. Version-1 models
// (single_code) read their one code from the encoder's last state and decode from a zero h0.
#include "kernels/context.hpp"
#include "kernels/gru.hpp"
#include "kernels/linear.hpp"
#include "kernels/vq.hpp"
#include "kernels/vq_train.hpp"
#include "model/config.hpp"
#include "model/params.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

struct SemWeights {
  GruWeights enc, dec;
  LinearWeights latent, initial, out;  // initial: empty for a single-code SEM
  VqCodebook codebook;
  Tensor upsample;  // [W, S] (sem_upsample_matrix)
  int64_t Dp = 0, H = 0, L = 0, D = 0, W = 0, r = 0;
  bool single_code = false;
  struct Grads {
    GruGrads enc, dec;
    LinearGrads latent, initial, out;
    Tensor codes;
  } grad;  // training's (train/trainable, train/sem_trainer)
};
// The module's parameter list (model/params.hpp).
void visit_sem_params(ParamVisitor& v, const ModelConfig& c, SemWeights& w);
SemWeights pack_sem(Context& ctx, const HostParams& p, const ModelConfig& c);

// The buffers of one forward of B windows of sem.window frames, made once and reused by every
// window of a generation; with `training`, also the GRU activations the backward reads.
struct SemScratch {
  Tensor enc_out, h_n, pooled, latent, indices, quantized, repeated, code_mean, initial_pre,
      initial_rows, h0, dec_out;
  GruActivations enc_acts, dec_acts;
  int64_t W = 0, B = 0, S = 0;
  bool training = false;
};
SemScratch sem_scratch(Context& ctx, const SemWeights& w, int64_t B, bool training = false);

// window [W, B, Dp] -> decoded [W, B, Dp]. The codes land in s.indices [S·B] (row s·B + b: item
// b's s-th code), their embeddings in s.quantized, the mean of each item's codes in s.code_mean.
void sem_forward(Context& ctx, const SemWeights& w, const Tensor& window, SemScratch& s,
                 Tensor& decoded);

// sem_forward's backward (on a training scratch), in two halves so that a term on the codes'
// mean (train/sem_trainer's text term) joins between them. The decoder's: ddecoded [W, B, Dp]
// -> its weight gradients (w.grad), dq [S·B, D] (the quantised codes') and dmean [B, D] (the
// codes' mean's, through h0), both overwritten.
void sem_decoder_backward(Context& ctx, SemWeights& w, const SemScratch& s, const Tensor& ddecoded,
                          Tensor& dq, Tensor& dmean);
// The encoder's: dq plus each code's share of dmean, through the VQ (kernels/vq_train: the
// straight-through gradient, the codebook and commitment terms, their values into vq_losses
// [2]) to the encoder's weight gradients. window is sem_forward's input.
void sem_encoder_backward(Context& ctx, SemWeights& w, const Tensor& window, const SemScratch& s,
                          const Tensor& dq, const Tensor& dmean, const VqTrainConfig& cfg,
                          VqTrainState& state, Tensor& vq_losses);

// The codes to frames, a fixed linear map: frame t's decoder input is Σ_s U[t, s] q_s, U [W, S]
// with rows summing to 1. hold: U[t, t / r] = 1. linear: code s sits at its segment's centre
// s·r + (r − 1) / 2, frames between two centres mix the two codes by distance, frames before the
// first or after the last centre hold that code.
std::vector<float> sem_upsample_matrix(int64_t W, int64_t r, bool linear);
// q [S·B, D] -> rep [W, B, D] = U · q (one GEMM); the backward: dq = Uᵀ · drep.
void sem_upsample_codes(Context& ctx, const SemWeights& w, const Tensor& q, Tensor& rep);
void sem_upsample_codes_backward(Context& ctx, const SemWeights& w, const Tensor& drep, Tensor& dq);

}  // namespace casg::model
