#pragma once
// The conditional autoregressive generator (paper §3, ZeroEGGS' decoder). Per frame t:
//   x_t   = [pose_{t-1} | audio_t | z | 0 pad]                   (input_padded floats)
//   g_t   = [ELU(Linear(x_t)) | x_t]                             (hidden + input_padded)
//   h     = GRU_2(g_t, h)                                        (2 layers, gru_step)
//   pred  = Linear(h_top)                                        (prediction layout, normalised)
//   ar_step: denormalise, integrate the root, store frame t, renormalise the encoder-layout part
//   as pose_t and assemble x_{t+1} (kernels/ar_feedback).
// pose_{-1} is the seed pose; the cell-state encoder maps [seed | z] to h: Linear + ELU, then one
// Linear + tanh per GRU layer. With the SEM, windows of W frames every ⌈W / 2⌉ pass through the
// frozen SEM once generated, and the decoded windows are crossfaded into the output motion's
// joint columns (ar_blend); the generator keeps being fed its own poses, and the root stays the
// integrated root. Frames a later window will still touch are not final yet (sem_final_frames).
//
// On Vulkan every call below only records: a whole generation (or one streaming chunk) is one
// submission, 9 dispatches a frame (input GEMV; per GRU layer two GEMVs and the gate kernel;
// output GEMV; feedback).
#include "kernels/ar_feedback.hpp"
#include "kernels/context.hpp"
#include "kernels/gru.hpp"
#include "kernels/linear.hpp"
#include "model/config.hpp"
#include "model/sem.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

struct GeneratorWeights {
  LinearWeights cell_in, input, output;
  std::vector<LinearWeights> cell_out;
  GruWeights gru;
  int64_t H = 0, L = 0, Kp = 0, Dp = 0, Dpred = 0, S = 0;
};
GeneratorWeights pack_generator(Context& ctx, const HostParams& p, const ModelConfig& c);

// What the cell-state encoder's backward needs (train/gen_trainer): its input [seed | z], the
// first Linear's output before the ELU and after, and each layer's Linear output before the tanh.
struct CellStateActivations {
  Tensor cat, pre, e;
  std::vector<Tensor> layer_pre;
};

// seed [B, Dp] (normalised), z [B, S] -> h [L, B, H]; training keeps the activations in `saved`,
// generation passes none.
void cell_state_forward(Context& ctx, const GeneratorWeights& w, const Tensor& seed,
                        const Tensor& z, Tensor& h, CellStateActivations* saved = nullptr);

// The state of one generation: what carries from frame to frame (and chunk to chunk).
struct ArSession {
  ArDims dims;
  ArBuffers buf;
  Tensor h, pred, window, decoded, seed;
  Tensor gru_products;  // gru_step's workspace, one for every frame
  SemScratch sem;
  bool use_sem = false;
  int sem_window = 0, sem_hop = 0;
  float sem_weight = 1.0f;
  int64_t done = 0;  // frames generated so far
};

// consts: in_mean | in_std | out_mean | out_std (host) with the per-item lengths appended.
// sem_weight < 0: the config's sem.weight.
// capacity: frames the motion buffers hold (streaming grows them with ar_reserve).
ArSession ar_begin(Context& ctx, const GeneratorWeights& g, const SemWeights* sem,
                   const ModelConfig& c, const std::vector<float>& stats,
                   const std::vector<float>& lengths, const Tensor& z, const Tensor& seed,
                   int64_t capacity, bool use_sem, float sem_weight = -1.0f);
// The frames of s.done that no SEM window still to come will change (all of them without SEM).
int64_t sem_final_frames(const ArSession& s);
void ar_reserve(Context& ctx, ArSession& s, int64_t capacity);  // keeps the frames so far
// One frame of the network, ar_run's step before the feedback: x_in [B, Kp] (the assembled input)
// and h [L, B, H] -> h advanced and pred [B, Dpred]. gru_in [B, H + Kp] must hold x_in in its
// last Kp columns (ar_assemble and ar_step write both); its first H are written here. products
// (gru_step_products) is scratch.
void generator_frame(Context& ctx, const GeneratorWeights& g, const Tensor& x_in, Tensor& gru_in,
                     Tensor& h, Tensor& products, Tensor& pred);
// Generates frames [s.done, s.done + n) from audio [B, A, n] (those frames' embeddings).
void ar_run(Context& ctx, const GeneratorWeights& g, const SemWeights* sem, ArSession& s,
            const Tensor& audio);

}  // namespace casg::model
