#pragma once
// The conditional autoregressive generator (paper §3, ZeroEGGS' decoder). Per frame t:
//   x_t   = [pose_{t-1} | audio_t | z | 0 pad]                   (input_padded floats)
//   g_t   = [ELU(Linear(x_t)) | x_t]                             (hidden + input_padded)
//   h     = GRU_2(g_t, h)                                        (2 layers, gru_step)
//   pred  = Linear(h_top)                                        (prediction layout, normalised)
//           or, with the mixture-density head (config generator.head = "mdn"), a sample of the
//           mixture Linear(h_top) gives (kernels/mdn: Philox noise keyed by the seed and frame)
// With the token head (generator.head = "tokens") x_t also holds a SEM code's embedding: every
// r = sem.stride frames, code_head(h_top) (the state before the frame) gives logits over the
// SEM codebook, a code is drawn (kernels/token_sample) and its embedding feeds the next r frames.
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
// output GEMV; feedback); the mdn head adds its draw, the token head two column copies a frame
// and its Linear and draw every r frames.
#include "kernels/ar_feedback.hpp"
#include "kernels/context.hpp"
#include "kernels/gru.hpp"
#include "kernels/linear.hpp"
#include "model/config.hpp"
#include "model/params.hpp"
#include "model/sem.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

struct GeneratorWeights {
  LinearWeights cell_in, input, output, code_head;  // code_head: the token head's only
  std::vector<LinearWeights> cell_out;
  GruWeights gru;
  int64_t H = 0, L = 0, Kp = 0, Dp = 0, Dpred = 0, S = 0, A = 0;  // A: the audio embedding's
  int64_t K = 0, Dout = 0;  // the mdn head's components (0: regression) and the output's width
  // The token head: codes N (0: none), their width Dc, a code every r frames, the code's first
  // column in the input x.
  int64_t N = 0, Dc = 0, r = 0, code_col = 0;
  struct Grads {
    LinearGrads cell_in, input, output, code_head;
    std::vector<LinearGrads> cell_out;
    GruGrads gru;
  } grad;  // training's (train/trainable), accumulated by the backwards below
};
// The module's parameter list (model/params.hpp): the cell-state encoder's, then the frame
// step's (what every generated frame reads).
void visit_generator_params(ParamVisitor& v, const ModelConfig& c, GeneratorWeights& w);
std::vector<std::string> frame_step_parameter_names(const ModelConfig& c);
GeneratorWeights pack_generator(Context& ctx, const HostParams& p, const ModelConfig& c);

// What the cell-state encoder's backward needs: its input [seed | z], the first Linear's output
// before the ELU and after, and each layer's Linear output before the tanh.
struct CellStateActivations {
  Tensor cat, pre, e;
  std::vector<Tensor> layer_pre;
};

// seed [B, Dp] (normalised), z [B, S] -> h [L, B, H]; training keeps the activations in `saved`,
// generation passes none.
void cell_state_forward(Context& ctx, const GeneratorWeights& w, const Tensor& seed,
                        const Tensor& z, Tensor& h, CellStateActivations* saved = nullptr);
// dh [L, B, H] -> the encoder's weight gradients; dz [B, S] += z's (the seed takes none: it is
// the recorded pose).
void cell_state_backward(Context& ctx, GeneratorWeights& w, const CellStateActivations& s,
                         const Tensor& dh, Tensor& dz);

// How the mdn head samples (regression models ignore it): the items' Philox key and the
// temperature (0: the most likely component's mean; kernels/mdn.hpp).
struct HeadSampling {
  uint64_t seed = 0;
  float temperature = 0;
  int64_t top_k = 0;  // the token head: draw among the k most likely codes (0: all)
};

// The state of one generation: what carries from frame to frame (and chunk to chunk).
struct ArSession {
  ArDims dims;
  ArBuffers buf;
  Tensor h, pred, window, decoded, seed;
  Tensor head, keys;  // mdn: the output Linear's mixture [B, Dout] and the items' keys
  Tensor code, code_logits, code_index;  // tokens: the code in use [B, Dc], its logits, index
  float temperature = 0;
  int64_t top_k = 0;
  Tensor gru_products;  // gru_step's workspace, one for every frame
  SemScratch sem;
  bool use_sem = false;
  int sem_window = 0, sem_hop = 0;
  float sem_weight = 1.0f;
  int64_t done = 0;  // frames generated so far
  // The buffers (motion, poses) hold frames base .. base + dims.T - 1: a stream drops the frames
  // it has written out, so its memory does not grow with its length. Frames before keep_from
  // may be dropped (ar_reserve does when the buffers are full); generation keeps them all. (Only
  // a stream, whose length is unbounded, has base > 0: ar_blend's test of an item's length
  // against the window's row never applies to it.)
  int64_t base = 0, keep_from = 0;
};

// consts: in_mean | in_std | out_mean | out_std (host) with the per-item lengths appended.
// sem_weight < 0: the config's sem.weight.
// capacity: frames the motion buffers hold (streaming makes room with ar_reserve).
// cell: the cell-state encoder's activations, for training's backward (generation: null).
ArSession ar_begin(Context& ctx, const GeneratorWeights& g, const SemWeights* sem,
                   const ModelConfig& c, const std::vector<float>& stats,
                   const std::vector<float>& lengths, const Tensor& z, const Tensor& seed,
                   int64_t capacity, bool use_sem, float sem_weight = -1.0f,
                   CellStateActivations* cell = nullptr, const HeadSampling& sampling = {});
// The frames of s.done that no SEM window still to come will change (all of them without SEM).
int64_t sem_final_frames(const ArSession& s);
// Room in the buffers up to frame `frames` (exclusive): the frames before s.keep_from dropped
// first, then the buffers grown if that is not enough; the frames kept keep their values.
void ar_reserve(Context& ctx, ArSession& s, int64_t frames);

// What the backward of one generated frame needs, copied out of the session's buffers (which
// the next frame overwrites): the assembled input, the GRU's input and its state before the
// frame, the top layer's output, the GRU's gates and inner layers' outputs, and the prediction.
struct FrameActivations {
  Tensor x_in;    // [B, Kp]
  Tensor gru_in;  // [1, B, H + Kp]
  Tensor h_prev;  // [L, B, H]
  Tensor out;     // [1, B, H]
  Tensor pred;    // [B, Dout]: the output Linear's
  GruActivations gru;
};

// One frame of the network, ar_run's step before the feedback: x_in [B, Kp] (the assembled input)
// and h [L, B, H] -> h advanced and out [B, Dout] (the prediction, or the mdn head's mixture,
// which ar_run samples). gru_in [B, H + Kp] must hold x_in in its
// last Kp columns (ar_assemble and ar_step write both); its first H are written here. products
// (gru_step_products) is scratch. With `saved` the same dispatches run, and what the frame's
// backward needs is copied out.
void generator_frame(Context& ctx, const GeneratorWeights& g, const Tensor& x_in, Tensor& gru_in,
                     Tensor& h, Tensor& products, Tensor& out, FrameActivations* saved = nullptr);
// Generates frames [s.done, s.done + n) from audio [B, A, n] (those frames' embeddings).
// Training's free-running rollout is this loop (without the SEM) with `saved`: an entry a frame
// (regression heads only: the mdn head trains teacher-forced, train/gen_trainer).
// The token head draws its codes from the SEM's codebook (sem must be given), or with `codes`
// ([n / r, B, Dc], training's recorded codes; the chunk starts on a code) takes them as given.
void ar_run(Context& ctx, const GeneratorWeights& g, const SemWeights* sem, ArSession& s,
            const Tensor& audio, std::vector<FrameActivations>* saved = nullptr,
            const Tensor* codes = nullptr);

// The fed-back pose's part of the prediction, pose_t = pred_t[offset, offset + Dp) · scale +
// shift (ar_step's renormalisation, scale = out_std / in_std per column): what the rollout's
// backward carries from frame t + 1 to frame t.
struct FeedbackMap {
  Tensor scale;  // [Dp]
  int64_t offset = 0;
};
FeedbackMap feedback_map(Context& ctx, const ModelConfig& c, const std::vector<float>& stats);

// BPTT through the frames ar_run saved, t = T − 1 … 0: dpred [T, B, Dpred] (the losses') plus,
// through the feedback, frame t + 1's input pose's gradient; the GRU state's gradient carries
// from frame to frame. -> weight gradients (w.grad), daudio [B, A, T] (overwritten), dz [B, S]
// (+=) and dh0 [L, B, H] (the initial state's, overwritten). dstate [T, B, H], when given, is
// added to the gradient of the top layer's state before frame t (the token head reads it).
void rollout_backward(Context& ctx, GeneratorWeights& w, const FeedbackMap& fb,
                      const std::vector<FrameActivations>& frames, const Tensor& dpred,
                      Tensor& daudio, Tensor& dz, Tensor& dh0, const Tensor* dstate = nullptr);

// Teacher forcing (training only): frame t's input pose is the recorded pose t − 1 and the GRU
// runs in sequence mode over the window. What its backward needs:
struct TeacherForcedActivations {
  Tensor x, eip, g, out;  // [T, B, Kp], [T·B, H], [T, B, H + Kp], [T, B, H]
  GruActivations gru;
};
// poses [T, B, Dp] (recorded, normalised: pose t − 1 at row t), audio [B, A, T], z [B, S],
// h0 [L, B, H] -> pred [T, B, Dout] (the prediction, or the mdn head's mixtures). The token
// head's codes come per frame in codes [T, B, Dc].
void teacher_forced_forward(Context& ctx, const GeneratorWeights& w, const Tensor& poses,
                            const Tensor& audio, const Tensor& z, const Tensor& h0, Tensor& pred,
                            TeacherForcedActivations& s, const Tensor* codes = nullptr);
// dpred [T, B, Dout] -> weight gradients, daudio [B, A, T] (overwritten), dz (+=), dh0
// (overwritten); dstate as rollout_backward's (the top state before frame t: h0's top layer, then
// the outputs of frame t − 1).
void teacher_forced_backward(Context& ctx, GeneratorWeights& w, const TeacherForcedActivations& s,
                             const Tensor& h0, const Tensor& dpred, Tensor& daudio, Tensor& dz,
                             Tensor& dh0, const Tensor* dstate = nullptr);

}  // namespace casg::model
