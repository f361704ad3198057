#include "model/generator.hpp"

#include <algorithm>

#include "kernels/activation.hpp"
#include "kernels/concat.hpp"
#include "kernels/linear.hpp"
#include "model/params.hpp"

namespace casg::model {

GeneratorWeights pack_generator(Context& ctx, const HostParams& p, const ModelConfig& c) {
  GeneratorWeights w;
  w.H = c.hidden;
  w.L = c.layers;
  w.Kp = c.input_padded();
  w.Dp = c.pose_dims();
  w.Dpred = c.prediction_dims();
  w.S = c.style_dim;
  w.cell_in = pack_linear_param(ctx, p, "generator.cell.linear");
  for (int l = 0; l < c.layers; ++l)
    w.cell_out.push_back(pack_linear_param(ctx, p, "generator.cell.out" + std::to_string(l)));
  w.input = pack_linear_param(ctx, p, "generator.input", w.Kp);
  // The GRU's input [ELU(Linear(x)) | x] is stored unpadded ([3H, H + input_dims]); padding x
  // to Kp means zero columns at the end.
  w.gru = pack_gru_param(ctx, p, "generator.gru", w.H + c.input_dims(), w.H, c.layers, w.H + w.Kp);
  w.output = pack_linear_param(ctx, p, "generator.output");
  return w;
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
                   int64_t capacity, bool use_sem, float sem_weight) {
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
  s.sem_weight = sem_weight >= 0 ? sem_weight : static_cast<float>(c.sem_weight);
  s.use_sem = use_sem && sem && s.sem_weight > 0;  // weight 0 changes nothing: no SEM pass
  if (s.use_sem) {
    s.sem_window = c.sem_window;
    s.sem_hop = c.sem_window - c.sem_window / 2;
    s.window = ctx.zeros({c.sem_window, B, d.Dp});
    s.decoded = ctx.zeros({c.sem_window, B, d.Dp});
    s.sem = sem_scratch(ctx, *sem, B);
  }
  cell_state_forward(ctx, g, seed, z, s.h);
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

void ar_reserve(Context& ctx, ArSession& s, int64_t capacity) {
  if (capacity <= s.dims.T) return;
  const int64_t T = std::max(capacity, 2 * s.dims.T);
  std::vector<float> motion = ctx.read(s.buf.motion), poses = ctx.read(s.buf.poses);
  motion.resize(static_cast<size_t>(T * s.dims.B * s.dims.Dm()), 0.0f);
  poses.resize(static_cast<size_t>(T * s.dims.B * s.dims.Dp), 0.0f);
  s.dims.T = T;
  s.buf.motion = ctx.from({T, s.dims.B, s.dims.Dm()}, motion);
  s.buf.poses = ctx.from({T, s.dims.B, s.dims.Dp}, poses);
}

void generator_frame(Context& ctx, const GeneratorWeights& g, const Tensor& x_in, Tensor& gru_in,
                     Tensor& h, Tensor& products, Tensor& pred) {
  const int64_t B = x_in.dim(0);
  linear_into(ctx, x_in, g.input, gru_in,
              {.rows = B, .y_stride = g.H + g.Kp, .act = Activation::elu});
  gru_step(ctx, g.gru, gru_in, h, products);
  linear_into(ctx, h, g.output, pred, {.rows = B, .x_offset = (g.L - 1) * B * g.H});
}

void ar_run(Context& ctx, const GeneratorWeights& g, const SemWeights* sem, ArSession& s,
            const Tensor& audio) {
  ArDims& d = s.dims;
  check(audio.rank() == 3 && audio.dim(0) == d.B && audio.dim(1) == d.A,
        "generator: audio embeddings " + shape_str(audio.shape()) + ", expected [" +
            std::to_string(d.B) + ", " + std::to_string(d.A) + ", frames]");
  const int64_t n = audio.dim(2), t0 = s.done;
  if (n == 0) return;
  ar_reserve(ctx, s, t0 + n);
  s.buf.audio = audio;
  d.Ta = n;
  d.audio_base = t0;
  // This chunk's first input: pose t0 - 1 (or the seed, already in x_in) with audio t0.
  ar_assemble(ctx, d, s.buf, t0 == 0 ? &s.seed : nullptr, t0);
  for (int64_t t = t0; t < t0 + n; ++t) {
    generator_frame(ctx, g, s.buf.x_in, s.buf.gru_in, s.h, s.gru_products, s.pred);
    ar_step(ctx, d, s.buf, s.pred, t);
    if (s.use_sem && t + 1 >= s.sem_window && (t + 1 - s.sem_window) % s.sem_hop == 0) {
      const int64_t w0 = t + 1 - s.sem_window;
      slice(ctx, s.buf.poses, 0, w0, s.sem_window, s.window);
      sem_forward(ctx, *sem, s.window, s.sem, s.decoded);
      ar_blend(ctx, d, s.buf, s.decoded, w0, s.sem_window, s.sem_hop, s.sem_weight);
    }
  }
  s.done = t0 + n;
}

}  // namespace casg::model
