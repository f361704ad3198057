#include "model/generator.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "kernels/activation.hpp"
#include "kernels/concat.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/gru_backward.hpp"
#include "kernels/linear.hpp"
#include "kernels/mdn.hpp"
#include "kernels/mean_time.hpp"
#include "kernels/philox.hpp"
#include "kernels/token_sample.hpp"
#include "kernels/transpose.hpp"
#include "motion/features.hpp"

namespace casg::model {

namespace {

void visit_cell_state_params(ParamVisitor& v, const ModelConfig& c, GeneratorWeights& w) {
  const int64_t H = c.hidden;
  GeneratorWeights::Grads& g = w.grad;
  v.linear("generator.cell.linear", H, c.pose_dims() + c.style_dim, 0, w.cell_in, g.cell_in);
  w.cell_out.resize(size_t(c.layers)), g.cell_out.resize(size_t(c.layers));
  for (int l = 0; l < c.layers; ++l)
    v.linear("generator.cell.out" + std::to_string(l), H, H, 0, w.cell_out[size_t(l)],
             g.cell_out[size_t(l)]);
}

void visit_frame_step_params(ParamVisitor& v, const ModelConfig& c, GeneratorWeights& w) {
  const int64_t H = c.hidden, in = c.input_dims(), Kp = c.input_padded();
  GeneratorWeights::Grads& g = w.grad;
  v.linear("generator.input", H, in, Kp, w.input, g.input);
  // The GRU's input [ELU(Linear(x)) | x] is stored unpadded ([3H, H + input_dims]); padding x
  // to Kp means zero columns at the end.
  v.gru("generator.gru", H + in, H, c.layers, H + Kp, w.gru, g.gru);
  v.linear("generator.output", c.head_dims(), H, 0, w.output, g.output);
  if (c.token_head()) v.linear("generator.code_head", c.sem_codes, H, 0, w.code_head, g.code_head);
}

}  // namespace

void visit_generator_params(ParamVisitor& v, const ModelConfig& c, GeneratorWeights& w) {
  visit_cell_state_params(v, c, w);
  visit_frame_step_params(v, c, w);
}

std::vector<std::string> frame_step_parameter_names(const ModelConfig& c) {
  GeneratorWeights w;
  std::vector<std::string> names;
  for (const ParamSpec& s : list_params([&](ParamVisitor& v) { visit_frame_step_params(v, c, w); }))
    names.push_back(s.name);
  return names;
}

GeneratorWeights pack_generator(Context& ctx, const HostParams& p, const ModelConfig& c) {
  GeneratorWeights w;
  w.H = c.hidden;
  w.L = c.layers;
  w.Kp = c.input_padded();
  w.Dp = c.pose_dims();
  w.Dpred = c.prediction_dims();
  w.K = c.mdn_head() ? c.mixtures : 0;
  w.Dout = c.head_dims();
  w.S = c.style_dim;
  w.A = c.audio_embed_dims();
  if (c.token_head()) {
    w.N = c.sem_codes;
    w.Dc = c.token_dims();
    w.r = c.sem_stride;
    w.code_col = c.pose_dims() + w.A + w.S;
  }
  PackVisitor pack(ctx, p);
  visit_generator_params(pack, c, w);
  return w;
}

void cell_state_backward(Context& ctx, GeneratorWeights& w, const CellStateActivations& s,
                         const Tensor& dh, Tensor& dz) {
  const int64_t B = s.cat.dim(0), H = w.H;
  Tensor de = ctx.zeros({B, H}), del = ctx.zeros({B, H});
  for (int64_t l = 0; l < w.L; ++l) {
    Tensor dhl = ctx.zeros({1, B, H}), dpre = ctx.zeros({B, H});
    LinearGrads& g = w.grad.cell_out[size_t(l)];
    slice(ctx, dh, 0, l, 1, dhl);
    activation_backward(ctx, s.layer_pre[size_t(l)], dhl.reshaped({B, H}), dpre, Activation::tanh);
    linear_backward(ctx, dpre, s.e, w.cell_out[size_t(l)], &del, &g.w_t, &g.b);
    add(ctx, de, del, de);  // e feeds every layer
  }
  Tensor dpre = ctx.zeros({B, H}), dcat = ctx.zeros({B, w.Dp + w.S});
  activation_backward(ctx, s.pre, de, dpre, Activation::elu);
  linear_backward(ctx, dpre, s.cat, w.cell_in, &dcat, &w.grad.cell_in.w_t, &w.grad.cell_in.b);
  Tensor dseed = ctx.zeros({B, w.Dp}), dzc = ctx.zeros({B, w.S});
  concat_backward(ctx, dcat, 1, {&dseed, &dzc});
  add(ctx, dz, dzc, dz);
}

void cell_state_forward(Context& ctx, const GeneratorWeights& w, const Tensor& seed,
                        const Tensor& z, Tensor& h, CellStateActivations* saved) {
  const int64_t B = seed.dim(0);
  expect_shape("cell state encoder", "seed", seed, {B, w.Dp});
  expect_shape("cell state encoder", "z", z, {B, w.S});
  expect_shape("cell state encoder", "h", h, {w.L, B, w.H});
  // Runs once a generation: one unfused path serves both, keeping what training needs.
  CellStateActivations local;
  CellStateActivations& s = saved ? *saved : local;
  s.cat = ctx.zeros({B, w.Dp + w.S});
  s.pre = ctx.zeros({B, w.H});
  s.e = ctx.zeros({B, w.H});
  concat(ctx, {seed, z}, 1, s.cat);
  linear_forward(ctx, s.cat, w.cell_in, s.pre);
  activation_forward(ctx, s.pre, s.e, Activation::elu);
  s.layer_pre.clear();
  std::vector<Tensor> layers;
  for (int64_t l = 0; l < w.L; ++l) {
    Tensor pre = ctx.zeros({B, w.H}), out = ctx.zeros({1, B, w.H});
    linear_forward(ctx, s.e, w.cell_out[size_t(l)], pre);
    activation_forward(ctx, pre, out, Activation::tanh);
    s.layer_pre.push_back(pre);
    layers.push_back(out);
  }
  concat(ctx, layers, 0, h);
}

ArSession ar_begin(Context& ctx, const GeneratorWeights& g, const SemWeights* sem,
                   const ModelConfig& c, const std::vector<float>& stats,
                   const std::vector<float>& lengths, const Tensor& z, const Tensor& seed,
                   int64_t capacity, bool use_sem, float sem_weight, CellStateActivations* cell,
                   const HeadSampling& sampling) {
  ArSession s;
  const int64_t B = z.dim(0);
  ArDims& d = s.dims;
  d.B = B;
  d.Dp = g.Dp;
  d.Dpred = g.Dpred;
  d.A = c.audio_embed_dims();
  d.S = g.S;
  d.Kp = g.Kp;
  d.H = g.H;
  d.Ta = 1;
  d.T = std::max<int64_t>(capacity, 1);
  d.dt = static_cast<float>(1.0 / c.fps);
  check(int64_t(lengths.size()) == B, "generator: one length per batch item");
  std::vector<float> consts = stats;
  consts.insert(consts.end(), lengths.begin(), lengths.end());
  s.buf.consts = ctx.from({int64_t(consts.size())}, consts);
  s.buf.audio = ctx.zeros({B, d.A, 1});
  s.buf.z = z;
  s.buf.motion = ctx.zeros({d.T, B, d.Dm()});
  s.buf.poses = ctx.zeros({d.T, B, d.Dp});
  s.buf.x_in = ctx.zeros({B, d.Kp});
  s.buf.gru_in = ctx.zeros({B, d.H + d.Kp});
  s.h = ctx.zeros({g.L, B, g.H});
  s.gru_products = gru_step_products(ctx, g.gru, B);
  s.pred = ctx.zeros({B, d.Dpred});
  if (g.K > 0 || g.N > 0) {
    // Every item takes the same key: an item's frames do not depend on its batch (stream 0).
    s.keys = philox_keys(ctx, std::vector<RngStream>(size_t(B), RngStream{sampling.seed, 0}));
    s.temperature = sampling.temperature;
    s.top_k = sampling.top_k;
  }
  if (g.K > 0) s.head = ctx.zeros({B, g.Dout});
  if (g.N > 0) {
    s.code = ctx.zeros({B, g.Dc});
    s.code_logits = ctx.zeros({B, g.N});
    s.code_index = ctx.zeros({B});
  }
  s.sem_weight = sem_weight >= 0 ? sem_weight : static_cast<float>(c.sem_weight);
  s.use_sem = use_sem && sem && s.sem_weight > 0;  // weight 0 changes nothing: no SEM pass
  if (s.use_sem) {
    s.sem_window = c.sem_window;
    s.sem_hop = c.sem_window - c.sem_window / 2;
    s.window = ctx.zeros({c.sem_window, B, d.Dp});
    s.decoded = ctx.zeros({c.sem_window, B, d.Dp});
    s.sem = sem_scratch(ctx, *sem, B);
  }
  cell_state_forward(ctx, g, seed, z, s.h, cell);
  s.seed = seed;  // pose -1: frame 0's input is assembled from it by the first ar_run
  return s;
}

int64_t sem_final_frames(const ArSession& s) {
  if (!s.use_sem) return s.done;
  // The next window to decode ends at the first scheduled end after s.done and starts W before it.
  const int64_t W = s.sem_window, hop = s.sem_hop;
  const int64_t next_end = s.done < W ? W : W + ((s.done - W) / hop + 1) * hop;
  return std::max<int64_t>(0, next_end - W);
}

void ar_reserve(Context& ctx, ArSession& s, int64_t frames) {
  if (frames - s.base <= s.dims.T) return;
  check(s.keep_from >= s.base && s.keep_from <= s.done, "generator: frames to keep out of range");
  const int64_t rows = frames - s.keep_from, dropped = s.keep_from - s.base;
  // Growing doubles, so a generation of unknown length copies each frame O(1) times.
  const int64_t T = rows <= s.dims.T ? s.dims.T : std::max(rows, 2 * s.dims.T);
  std::vector<float> motion = ctx.read(s.buf.motion), poses = ctx.read(s.buf.poses);
  motion.erase(motion.begin(), motion.begin() + dropped * s.dims.B * s.dims.Dm());
  poses.erase(poses.begin(), poses.begin() + dropped * s.dims.B * s.dims.Dp);
  motion.resize(static_cast<size_t>(T * s.dims.B * s.dims.Dm()), 0.0f);
  poses.resize(static_cast<size_t>(T * s.dims.B * s.dims.Dp), 0.0f);
  s.base = s.keep_from;
  s.dims.T = T;
  s.buf.motion = ctx.from({T, s.dims.B, s.dims.Dm()}, motion);
  s.buf.poses = ctx.from({T, s.dims.B, s.dims.Dp}, poses);
}

namespace {

Tensor copy_of(Context& ctx, const Tensor& x) {
  Tensor y = ctx.zeros(x.shape());
  slice(ctx, x, 0, 0, x.dim(0), y);
  return y;
}

}  // namespace

void generator_frame(Context& ctx, const GeneratorWeights& g, const Tensor& x_in, Tensor& gru_in,
                     Tensor& h, Tensor& products, Tensor& out, FrameActivations* saved) {
  const int64_t B = x_in.dim(0), H = g.H;
  if (saved) {
    saved->x_in = copy_of(ctx, x_in);
    saved->h_prev = copy_of(ctx, h);
    saved->gru = gru_activations(ctx, g.gru, 1, B);
  }
  linear_into(ctx, x_in, g.input, gru_in,
              {.rows = B, .y_stride = H + g.Kp, .act = Activation::elu});
  gru_step(ctx, g.gru, gru_in, h, products, saved ? &saved->gru : nullptr);
  linear_into(ctx, h, g.output, out, {.rows = B, .x_offset = (g.L - 1) * B * H});
  if (saved) {
    saved->gru_in = copy_of(ctx, gru_in).reshaped({1, B, H + g.Kp});
    saved->out = ctx.zeros({1, B, H});
    slice(ctx, h, 0, g.L - 1, 1, saved->out);
    saved->pred = copy_of(ctx, out);
  }
}

namespace {

// The token head's part of frame t's input: every r frames a new code (the recorded one, or one
// drawn from code_head's logits over the state before the frame), then the code in use into
// x_in and gru_in's code columns (ar_step and ar_assemble leave them 0).
void feed_code(Context& ctx, const GeneratorWeights& g, const SemWeights* sem, ArSession& s,
               int64_t t, int64_t t0, const Tensor* codes) {
  const int64_t B = s.dims.B, H = g.H;
  if (t % g.r == 0) {
    if (codes) {
      Tensor row = s.code.reshaped({1, B, g.Dc});
      slice(ctx, *codes, 0, (t - t0) / g.r, 1, row);
    } else {
      check(sem != nullptr, "generator: the token head draws from the SEM's codebook");
      linear_into(ctx, s.h, g.code_head, s.code_logits, {.rows = B, .x_offset = (g.L - 1) * B * H});
      token_sample(ctx, s.code_logits, s.keys, sem->codebook.codes, uint32_t(t), s.temperature,
                   s.top_k, s.code_index, s.code);
    }
  }
  slice_backward(ctx, s.code, 1, g.code_col, s.buf.x_in);
  slice_backward(ctx, s.code, 1, H + g.code_col, s.buf.gru_in);
}

}  // namespace

void ar_run(Context& ctx, const GeneratorWeights& g, const SemWeights* sem, ArSession& s,
            const Tensor& audio, std::vector<FrameActivations>* saved, const Tensor* codes) {
  ArDims& d = s.dims;
  check(!saved || g.K == 0, "generator: the mdn head has no free-running backward");
  check(audio.rank() == 3 && audio.dim(0) == d.B && audio.dim(1) == d.A,
        "generator: audio embeddings " + shape_str(audio.shape()) + ", expected [" +
            std::to_string(d.B) + ", " + std::to_string(d.A) + ", frames]");
  const int64_t n = audio.dim(2), t0 = s.done;
  if (n == 0) return;
  ar_reserve(ctx, s, t0 + n);
  // The kernels index the buffers' rows: frame t is row t - s.base. The frame number itself
  // (the mdn and token heads' noise, the codes' and SEM windows' schedules) stays t. Row 0 is
  // the origin's frame only at frame 0: a stream keeps the frame before the next one it makes.
  const int64_t r0 = t0 - s.base;
  s.buf.audio = audio;
  d.Ta = n;
  d.audio_base = r0;
  // This chunk's first input: pose t0 - 1 (or the seed, already in x_in) with audio t0.
  ar_assemble(ctx, d, s.buf, t0 == 0 ? &s.seed : nullptr, r0);
  check(!codes || t0 % std::max<int64_t>(g.r, 1) == 0,
        "generator: recorded codes start on a code's first frame");
  for (int64_t t = t0; t < t0 + n; ++t) {
    if (g.N > 0) feed_code(ctx, g, sem, s, t, t0, codes);
    FrameActivations* frame = saved ? &saved->emplace_back() : nullptr;
    if (g.K > 0) {
      generator_frame(ctx, g, s.buf.x_in, s.buf.gru_in, s.h, s.gru_products, s.head, frame);
      mdn_sample(ctx, s.head, s.keys, g.K, MdnLimits{}, uint32_t(t), s.temperature, s.pred);
    } else {
      generator_frame(ctx, g, s.buf.x_in, s.buf.gru_in, s.h, s.gru_products, s.pred, frame);
    }
    ar_step(ctx, d, s.buf, s.pred, t - s.base);
    if (s.use_sem && t + 1 >= s.sem_window && (t + 1 - s.sem_window) % s.sem_hop == 0) {
      const int64_t w0 = t + 1 - s.sem_window - s.base;  // the window's first row
      slice(ctx, s.buf.poses, 0, w0, s.sem_window, s.window);
      sem_forward(ctx, *sem, s.window, s.sem, s.decoded);
      ar_blend(ctx, d, s.buf, s.decoded, w0, s.sem_window, s.sem_hop, s.sem_weight);
    }
  }
  s.done = t0 + n;
}

FeedbackMap feedback_map(Context& ctx, const ModelConfig& c, const std::vector<float>& stats) {
  const int64_t Dp = c.pose_dims(), Dq = c.prediction_dims();
  check(int64_t(stats.size()) == 2 * Dp + 2 * Dq, "generator: statistics of another model");
  FeedbackMap m;
  m.offset = motion::FeatureLayout::prediction(c.joints).root_velocity;
  std::vector<float> scale(static_cast<size_t>(Dp));
  const float* in_std = stats.data() + Dp;
  const float* out_std = stats.data() + 2 * Dp + Dq;
  for (int64_t i = 0; i < Dp; ++i) scale[size_t(i)] = out_std[m.offset + i] / in_std[i];
  m.scale = ctx.from({Dp}, scale);
  return m;
}

namespace {

// The input's columns after the pose, [audio | z | code | 0 pad], time-major: audio [B, A, T],
// z [B, S], the token head's codes [T, B, Dc] -> [T, B, Kp − Dp] (training's teacher-forced
// window).
Tensor time_major_inputs(Context& ctx, const GeneratorWeights& w, const Tensor& audio,
                         const Tensor& z, const Tensor* codes) {
  const int64_t B = audio.dim(0), T = audio.dim(2), A = w.A, pad = w.Kp - w.Dp - A - w.S - w.Dc;
  Tensor a_bta = ctx.zeros({B, T, A}), a_tba = ctx.zeros({T, B, A}), zrep = ctx.zeros({T, B, w.S}),
         out = ctx.zeros({T, B, w.Kp - w.Dp});
  transpose(ctx, audio, a_bta);
  transpose_blocks(ctx, a_bta, B, T, A, a_tba);
  axpby(ctx, 0.0f, zrep, 1.0f, z, zrep);  // z on every frame
  std::vector<Tensor> parts{a_tba, zrep};
  if (w.Dc > 0) {
    check(codes != nullptr, "generator: the token head's window needs its codes");
    parts.push_back(*codes);
  }
  if (pad > 0) parts.push_back(ctx.zeros({T, B, pad}));
  concat(ctx, parts, 2, out);
  return out;
}

// time_major_inputs' backward: dinputs [T, B, Kp − Dp] -> daudio [B, A, T] (overwritten) and
// dz [B, S] (+=: z feeds every frame); the codes take none (the SEM's codebook is frozen).
void time_major_inputs_backward(Context& ctx, const GeneratorWeights& w, const Tensor& dinputs,
                                Tensor& daudio, Tensor& dz) {
  const int64_t T = dinputs.dim(0), B = dinputs.dim(1), A = w.A, S = w.S;
  const int64_t pad = w.Kp - w.Dp - A - S - w.Dc;
  Tensor da_tba = ctx.zeros({T, B, A}), dzrep = ctx.zeros({T, B, S}), dcodes, dpad, dz_sum;
  std::vector<Tensor*> parts{&da_tba, &dzrep};
  if (w.Dc > 0) {
    dcodes = ctx.zeros({T, B, w.Dc});
    parts.push_back(&dcodes);
  }
  if (pad > 0) {
    dpad = ctx.zeros({T, B, pad});
    parts.push_back(&dpad);
  }
  concat_backward(ctx, dinputs, 2, parts);
  dz_sum = ctx.zeros({1, B * S});
  mean_time_forward(ctx, dzrep.reshaped({1, T, B * S}), dz_sum);
  scale(ctx, dz_sum, float(T), 0.0f, dz_sum);
  add(ctx, dz, dz_sum.reshaped({B, S}), dz);
  Tensor da_bta = ctx.zeros({B, T, A});
  transpose_blocks(ctx, da_tba, T, B, A, da_bta);
  transpose(ctx, da_bta, daudio);
}

}  // namespace

void rollout_backward(Context& ctx, GeneratorWeights& w, const FeedbackMap& fb,
                      const std::vector<FrameActivations>& frames, const Tensor& dpred,
                      Tensor& daudio, Tensor& dz, Tensor& dh0, const Tensor* dstate) {
  const int64_t T = int64_t(frames.size()), B = dpred.dim(1), H = w.H, L = w.L, Dp = w.Dp,
                Kp = w.Kp, Dq = w.Dpred;
  check(w.K == 0, "rollout backward: the mdn head trains teacher-forced");
  expect_shape("rollout backward", "dpred", dpred, {T, B, Dq});
  GeneratorWeights::Grads& g = w.grad;
  Tensor dinputs = ctx.zeros({T, B, Kp - Dp});
  Tensor dh, dpose;  // from frame t + 1: its state's and its input pose's gradients
  for (int64_t t = T - 1; t >= 0; --t) {
    const FrameActivations& f = frames[size_t(t)];
    Tensor dp = ctx.zeros({1, B, Dq});
    slice(ctx, dpred, 0, t, 1, dp);
    dp = dp.reshaped({B, Dq});
    if (!dpose.empty()) {  // the feedback: frame t + 1's input pose came from this prediction
      mul(ctx, dpose, fb.scale, dpose);
      slice_backward(ctx, dpose, 1, fb.offset, dp);
    }
    Tensor dout = ctx.zeros({B, H}), dg = ctx.zeros({1, B, H + Kp}), dh_prev = ctx.zeros({L, B, H});
    linear_backward(ctx, dp, f.out.reshaped({B, H}), w.output, &dout, &g.output.w_t, &g.output.b);
    gru_backward(ctx, w.gru, f.gru_in, f.h_prev, f.gru, f.out, dout.reshaped({1, B, H}),
                 dh.empty() ? nullptr : &dh, &dg, &dh_prev, g.gru);
    if (dstate) {  // the top layer's state before frame t
      Tensor ds = ctx.zeros({1, B, H});
      slice(ctx, *dstate, 0, t, 1, ds);
      slice_backward(ctx, ds, 0, L - 1, dh_prev);
    }
    dh = dh_prev;
    Tensor dei = ctx.zeros({B, H}), dxg = ctx.zeros({B, Kp}), eip = ctx.zeros({B, H}),
           deip = ctx.zeros({B, H}), dx = ctx.zeros({B, Kp});
    concat_backward(ctx, dg.reshaped({B, H + Kp}), 1, {&dei, &dxg});
    // The forward fused the input Linear with its ELU: the pre-activation is recomputed.
    linear_forward(ctx, f.x_in, w.input, eip);
    activation_backward(ctx, eip, dei, deip, Activation::elu);
    linear_backward(ctx, deip, f.x_in, w.input, &dx, &g.input.w_t, &g.input.b);
    add(ctx, dx, dxg, dx);
    Tensor drest = ctx.zeros({B, Kp - Dp});
    dpose = ctx.zeros({B, Dp});  // at t = 0 the recorded seed's: unused
    concat_backward(ctx, dx, 1, {&dpose, &drest});
    slice_backward(ctx, drest.reshaped({1, B, Kp - Dp}), 0, t, dinputs);
  }
  axpby(ctx, 0.0f, dh0, 1.0f, dh, dh0);
  time_major_inputs_backward(ctx, w, dinputs, daudio, dz);
}

void teacher_forced_forward(Context& ctx, const GeneratorWeights& w, const Tensor& poses,
                            const Tensor& audio, const Tensor& z, const Tensor& h0, Tensor& pred,
                            TeacherForcedActivations& s, const Tensor* codes) {
  const int64_t T = poses.dim(0), B = poses.dim(1), H = w.H, Kp = w.Kp, Dq = w.Dout;
  s.x = ctx.zeros({T, B, Kp});
  concat(ctx, {poses, time_major_inputs(ctx, w, audio, z, codes)}, 2, s.x);
  s.eip = ctx.zeros({T * B, H});
  Tensor ei = ctx.zeros({T, B, H});
  linear_forward(ctx, s.x.reshaped({T * B, Kp}), w.input, s.eip);
  activation_forward(ctx, s.eip, ei, Activation::elu);
  s.g = ctx.zeros({T, B, H + Kp});
  concat(ctx, {ei, s.x}, 2, s.g);
  s.out = ctx.zeros({T, B, H});
  s.gru = gru_activations(ctx, w.gru, T, B);
  gru_forward(ctx, w.gru, s.g, h0, s.out, nullptr, &s.gru);
  Tensor pflat = pred.reshaped({T * B, Dq});
  linear_forward(ctx, s.out.reshaped({T * B, H}), w.output, pflat);
}

void teacher_forced_backward(Context& ctx, GeneratorWeights& w, const TeacherForcedActivations& s,
                             const Tensor& h0, const Tensor& dpred, Tensor& daudio, Tensor& dz,
                             Tensor& dh0, const Tensor* dstate) {
  const int64_t T = s.x.dim(0), B = s.x.dim(1), H = w.H, Dp = w.Dp, Kp = w.Kp, Dq = w.Dout;
  GeneratorWeights::Grads& g = w.grad;
  Tensor dout = ctx.zeros({T * B, H});
  linear_backward(ctx, dpred.reshaped({T * B, Dq}), s.out.reshaped({T * B, H}), w.output, &dout,
                  &g.output.w_t, &g.output.b);
  if (dstate && T > 1) {  // the state before frame t is frame t − 1's output
    Tensor later = ctx.zeros({T - 1, B, H}), dout_t = dout.reshaped({T, B, H});
    slice(ctx, *dstate, 0, 1, T - 1, later);
    slice_backward(ctx, later, 0, 0, dout_t);
  }
  Tensor dg = ctx.zeros({T, B, H + Kp});
  gru_backward(ctx, w.gru, s.g, h0, s.gru, s.out, dout.reshaped({T, B, H}), nullptr, &dg, &dh0,
               g.gru);
  if (dstate) {  // and before frame 0, h0's
    Tensor first = ctx.zeros({1, B, H});
    slice(ctx, *dstate, 0, 0, 1, first);
    slice_backward(ctx, first, 0, w.L - 1, dh0);
  }
  Tensor dei = ctx.zeros({T, B, H}), dxg = ctx.zeros({T, B, Kp});
  concat_backward(ctx, dg, 2, {&dei, &dxg});
  Tensor deip = ctx.zeros({T * B, H});
  activation_backward(ctx, s.eip, dei.reshaped({T * B, H}), deip, Activation::elu);
  Tensor dx = ctx.zeros({T * B, Kp});
  linear_backward(ctx, deip, s.x.reshaped({T * B, Kp}), w.input, &dx, &g.input.w_t, &g.input.b);
  add(ctx, dx, dxg.reshaped({T * B, Kp}), dx);
  Tensor dpose = ctx.zeros({T, B, Dp}), dinputs = ctx.zeros({T, B, Kp - Dp});  // poses: data
  concat_backward(ctx, dx.reshaped({T, B, Kp}), 2, {&dpose, &dinputs});
  time_major_inputs_backward(ctx, w, dinputs, daudio, dz);
}

}  // namespace casg::model
