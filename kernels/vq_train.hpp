#pragma once
// VQ training step (VQ-VAE; codebook and commitment terms, straight-through estimator), for a
// codebook searched by vq_search (kernels/vq.hpp):
//   z_q = z_e + sg(e − z_e)                       (forward value e = codes[idx], gradient passes)
//   L_codebook   = w  · mean ‖sg(z_e) − e‖²       (mean over the N·D elements, F.mse_loss)
//   L_commitment = beta · mean ‖z_e − sg(e)‖²
//   d z_e   = d z_q + beta · 2 (z_e − e) / (N D)
//   d e_k  += w · 2 Σ_{i: idx_i = k} (e_k − z_e,i) / (N D) = w · 2 (count_k e_k − sum_k) / (N D)
// or, with EMA (VQ-VAE-2 / SoundStream), no codebook gradient but
//   cluster_size = decay cs + (1 − decay) count, embed_avg = decay ea + (1 − decay) sum,
//   e_k = embed_avg_k / ((cs_k + eps) / (n + K eps) · n), n = Σ cs   (Laplace smoothing);
// and re-seeding of dead codes: a code unused for `dead_after` consecutive steps is replaced by a
// random row of the current batch (seeded std::mt19937, so runs repeat).
//
// The per-code sums are atomic-free (shaders/vq_train.comp): one workgroup per (code, 64-column
// chunk) scans all indices (K·N index compares; rows chunked by 16384 per dispatch for lavapipe's
// loop limit). Counts live in VqTrainState and feed the usage statistics.
#include <cstdint>
#include <random>
#include <vector>

#include "kernels/context.hpp"
#include "kernels/vq.hpp"

namespace casg {

struct VqTrainConfig {
  float beta = 0.25f;            // commitment weight
  float codebook_weight = 1.0f;  // codebook term weight (gradient mode)
  bool ema = false;              // EMA codebook updates instead of a codebook gradient
  float decay = 0.99f, eps = 1e-5f;
  int64_t dead_after = 0;  // re-seed codes unused this many steps in a row (0: never)
  uint32_t seed = 0;
};

struct VqTrainState {
  Tensor counts;                      // [K] rows assigned to each code by the last vq_backward
  Tensor sums;                        // [K, D] Σ z_e of those rows
  Tensor cluster_size;                // [K] EMA state (starts at 1)
  Tensor embed_avg;                   // [K, D] EMA state (starts at the codes)
  std::vector<int64_t> unused_steps;  // host: consecutive steps without an assignment
  std::mt19937 rng;
};
VqTrainState vq_train_state(Context& ctx, const VqCodebook& cb, const VqTrainConfig& cfg);

// z_e [N, D] (the encoder output that vq_search quantized into indices [N]), dzq [N, D] the
// gradient reaching z_q. Writes dz_e (overwritten), accumulates dcodes [K, D] (+=, gradient mode;
// may be null, must be null with EMA) and, when losses ([2]: codebook | commitment) is given,
// the two loss values. Fills state.counts / sums. With EMA the codebook (codes, codes_t, norms)
// is updated in place.
void vq_backward(Context& ctx, const VqTrainConfig& cfg, const Tensor& z_e, VqCodebook& cb,
                 const Tensor& indices, const Tensor& dzq, Tensor& dz_e, Tensor* dcodes,
                 Tensor* losses, VqTrainState& state);

// Recomputes codes_t and norms from codes (after an optimizer step on codes).
void vq_refresh_codebook(Context& ctx, VqCodebook& cb);

// Host round trip: reads state.counts, advances unused_steps, re-seeds codes unused for
// cfg.dead_after steps from random rows of z_e (then refreshes the codebook). Returns how many.
// It is vq_pick_dead then vq_reseed, which data-parallel training calls apart: the picks from
// the counts of the whole global batch, the rows gathered from the ranks that hold them.
int64_t vq_reseed_dead(Context& ctx, const VqTrainConfig& cfg, VqTrainState& state, VqCodebook& cb,
                       const Tensor& z_e);

struct VqReseed {
  int64_t code, row;  // code `code` becomes row `row` of the batch's rows
};
// Advances unused_steps by the step's counts [K]; each code unused for cfg.dead_after steps gets
// a row of the batch's `rows`, drawn from state.rng.
std::vector<VqReseed> vq_pick_dead(const VqTrainConfig& cfg, VqTrainState& state,
                                   const std::vector<float>& counts, int64_t rows);
// Writes row p.row of z [N, D] into code p.code for each pick, then refreshes the codebook.
void vq_reseed(Context& ctx, VqTrainState& state, VqCodebook& cb,
               const std::vector<VqReseed>& picks, const Tensor& z);

struct VqUsage {
  double perplexity = 0;  // exp(−Σ p log p), p = count / N; K when all codes are equally used
  int64_t used = 0;       // codes with at least one assignment in the last step
  int64_t dead = 0;       // K − used
};
VqUsage vq_usage(Context& ctx, const VqTrainState& state);  // reads counts (host round trip)

}  // namespace casg
