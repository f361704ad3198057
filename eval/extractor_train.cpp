// Training the extractor: BEAT's autoencoder on the cache's windows through train::run_training
// (the same log, progress bar and validation schedule as `casg train`), then the directory.
#include <chrono>
#include <cmath>

#include "core/error.hpp"
#include "eval/extractor_model.hpp"
#include "io/output_dir.hpp"
#include "model/session.hpp"
#include "motion/bvh.hpp"
#include "motion/features.hpp"
#include "train/optimizer.hpp"

namespace casg::eval {

namespace fs = std::filesystem;

namespace {

train::Terms terms(const std::vector<float>& loss) {
  return {{"loss", double(loss[0]) + double(loss[1])}, {"l1", loss[0]}, {"delta", loss[1]}};
}

}  // namespace

struct ExtractorTrainer::State {
  Context& ctx;
  const train::Cache& cache;
  Extractor e;
  ExtractorTrainOptions o;
  std::vector<int> cols;
  ExtractorNet net;
  train::Trainable tr;
  ExtractorGrads g;
  train::Adam adam;
  std::vector<train::Window> train_w, val_w;
  train::WindowSampler sampler;

  State(Context& c, const train::Cache& k, const Extractor& x, const ExtractorTrainOptions& opt)
      : ctx(c), cache(k), e(x), o(opt), cols(x.config.input_columns()) {}

  // Everything one pass keeps alive until its work has run.
  struct Pass {
    Tensor x, loss, drecon;
    Trace t;
  };
  // The normalised windows [B, D, W] -> reconstruction and loss; with grads, the backward too.
  void run_pass(const std::vector<train::Window>& ws, bool grads, Pass& p);
};

ExtractorTrainer::ExtractorTrainer(Context& ctx, const train::Cache& cache, const Extractor& e,
                                   const ExtractorTrainOptions& o)
    : s_(std::make_unique<State>(ctx, cache, e, o)) {
  State& s = *s_;
  check(o.batch >= 1, "train-extractor: the batch must hold at least one window");
  check(cache.Dp == motion::FeatureLayout::encoder(e.config.joints).dims,
        cache.dir.string() + ": poses of " + std::to_string(cache.Dp) +
            " floats, not the encoder layout of " + std::to_string(e.config.joints) + " joints");
  // The windows first: a window longer than every clip is refused before the network's
  // buffers, sized by the window, are made.
  s.train_w = train::make_windows(cache, e.config.window, e.config.stride, false);
  s.val_w = train::make_windows(cache, e.config.window, e.config.stride, true);
  check(!s.train_w.empty(), cache.dir.string() + ": no training window of " +
                                std::to_string(e.config.window) +
                                " frames (every training part is shorter; see --window)");
  s.net = pack_extractor(ctx, e.config, e.params);
  s.g = register_extractor(ctx, s.net, s.tr);
  s.sampler = train::WindowSampler(s.train_w, o.seed);
  train::AdamConfig ac;
  ac.lr = o.lr;
  ac.beta1 = o.beta1;
  ac.beta2 = o.beta2;
  s.adam = train::Adam(ac);
}

ExtractorTrainer::~ExtractorTrainer() = default;

void ExtractorTrainer::State::run_pass(const std::vector<train::Window>& ws, bool grads, Pass& p) {
  const int64_t B = int64_t(ws.size()), D = int64_t(cols.size()), W = e.config.window,
                Dp = cache.Dp;
  std::vector<float> x(size_t(B * D * W));
  for (int64_t b = 0; b < B; ++b) {
    const train::CacheClip& c = cache.clips[size_t(ws[size_t(b)].clip)];
    fill_window(e, cols, c.pose.data() + ws[size_t(b)].start * Dp, Dp, x.data() + b * D * W);
    c.release();  // the window is copied: its pages leave memory (train/clip_rows.hpp)
  }
  p.x = ctx.from({B, D, W}, x);
  encode_forward(ctx, net, p.x, p.t);
  decode_forward(ctx, net, p.t);
  p.loss = ctx.zeros({2});
  if (!grads) {
    reconstruction_loss(ctx, p.t.recon, p.x, o.delta_weight, p.loss, nullptr);
    return;
  }
  p.drecon = ctx.zeros(p.t.recon.shape());
  reconstruction_loss(ctx, p.t.recon, p.x, o.delta_weight, p.loss, &p.drecon);
  autoencoder_backward(ctx, net, p.t, p.drecon, g);
}

train::Terms ExtractorTrainer::step() {
  State& s = *s_;
  const std::vector<train::Window> ws = s.sampler.next(s.o.batch);
  s.tr.params().zero_grads(s.ctx);
  State::Pass p;
  s.run_pass(ws, true, p);
  s.adam.step(s.ctx, s.tr.params());
  s.tr.refresh(s.ctx);
  s.ctx.run();
  ++iteration_;
  return terms(s.ctx.read(p.loss));
}

train::Terms ExtractorTrainer::evaluate(const std::vector<train::Window>& windows) {
  State& s = *s_;
  // Every window has as many elements, so the mean over all is the window-weighted mean of
  // the batches' means.
  constexpr size_t kBatch = 256;
  double l1 = 0, delta = 0;
  for (size_t i = 0; i < windows.size(); i += kBatch) {
    const std::vector<train::Window> ws(
        windows.begin() + long(i), windows.begin() + long(std::min(windows.size(), i + kBatch)));
    State::Pass p;
    s.run_pass(ws, false, p);
    const std::vector<float> l = s.ctx.read(p.loss);
    l1 += double(l[0]) * double(ws.size());
    delta += double(l[1]) * double(ws.size());
  }
  const double n = double(windows.size());
  return terms({float(l1 / n), float(delta / n)});
}

train::Terms ExtractorTrainer::validate() {
  return s_->val_w.empty() ? train::Terms{} : evaluate(s_->val_w);
}

train::Terms ExtractorTrainer::probe(bool with_grads) {
  State& s = *s_;
  const std::vector<train::Window> ws(
      s.train_w.begin(), s.train_w.begin() + long(std::min(s.train_w.size(), size_t(s.o.batch))));
  if (with_grads) s.tr.params().zero_grads(s.ctx);
  State::Pass p;
  s.run_pass(ws, with_grads, p);
  s.ctx.run();
  return terms(s.ctx.read(p.loss));
}

train::Trainable& ExtractorTrainer::trainable() { return s_->tr; }

train::Checkpoint ExtractorTrainer::save_state() {
  fail("train-extractor: no checkpoints (a run takes minutes: start it again)");
}

void ExtractorTrainer::load_state(const train::Checkpoint&) {
  fail("train-extractor: no checkpoints (a run takes minutes: start it again)");
}

void ExtractorTrainer::write_back(model::CasgModel&) {
  fail(
      "train-extractor: an extractor is not a CASG model (its weights are written by "
      "train_extractor)");
}

const std::vector<train::Window>& ExtractorTrainer::train_windows() const { return s_->train_w; }

model::HostParams ExtractorTrainer::weights() {
  model::HostParams hp;
  s_->tr.to_host(s_->ctx, hp);
  return hp;
}

Extractor initial_extractor(const train::Cache& cache, const ExtractorTrainOptions& o) {
  Extractor e;
  e.config = o.config;
  e.config.fps = cache.fps;
  e.config.joints = cache.joints;
  try {
    e.config.validate();
  } catch (const Error& x) {
    fail(std::string("train-extractor: ") + x.what());
  }
  const fs::path sk = cache.dir / "skeleton.bvh";
  const motion::Motion m = motion::read_bvh(sk);
  check(m.skeleton.size() == cache.joints,
        sk.string() + ": has " + std::to_string(m.skeleton.size()) +
            " joints, the cache's index says " + std::to_string(cache.joints));
  for (const motion::Joint& j : m.skeleton.joints) e.joints.push_back(j.name);
  // The cache's input statistics (grouped std: docs/EVAL_EXTRACTOR.md says why).
  check(cache.in_stats.dims() == cache.Dp, (cache.dir / "stats_input.json").string() + ": has " +
                                               std::to_string(cache.in_stats.dims()) +
                                               " dims, the poses " + std::to_string(cache.Dp));
  for (int c : e.config.input_columns()) {
    e.mean.push_back(cache.in_stats.mean[size_t(c)]);
    e.std.push_back(cache.in_stats.std[size_t(c)]);
  }
  e.params = init_extractor_params(e.config, o.seed);
  return e;
}

ExtractorTrainReport train_extractor(const fs::path& cache_dir, const fs::path& out_dir,
                                     const ExtractorTrainOptions& o) {
  const Backend backend = model::backend_named(o.device, "train-extractor: the device");
  check(o.lr > 0 && std::isfinite(o.lr), "train-extractor: the learning rate must be positive");
  check(o.iterations >= 0 && o.minutes >= 0,
        "train-extractor: iterations and minutes cannot be negative");
  io::OutputDir out(out_dir, kExtractorDir, o.overwrite, {cache_dir});
  const train::Cache cache = train::load_cache(cache_dir);
  Extractor e = initial_extractor(cache, o);
  Context ctx = model::make_context(backend);
  ExtractorTrainer t(ctx, cache, e, o);
  train::LoopOptions lo;
  lo.iterations = o.iterations;
  lo.minutes = o.minutes;
  if (lo.iterations == 0 && lo.minutes == 0)
    lo.iterations = ExtractorTrainOptions::default_iterations;
  lo.val_every = o.val_every;
  lo.checkpoint_every = 0;
  lo.log = out.temp() / "train-extractor.jsonl";
  lo.progress = o.verbose;
  ExtractorTrainReport rep;
  const auto t0 = std::chrono::steady_clock::now();
  const train::LoopResult r = train::run_training(t, lo);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rep.iterations = r.iterations;
  rep.train_loss = t.evaluate(t.train_windows()).front().second;
  rep.val_loss = r.last_val.empty() ? NAN : r.last_val.front().second;
  e.params = t.weights();
  auto finite = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  e.training = {{"cache", fs::absolute(cache_dir).lexically_normal().string()},
                {"iterations", rep.iterations},
                {"batch", o.batch},
                {"lr", o.lr},
                {"adam_betas", {o.beta1, o.beta2}},
                {"delta_weight", o.delta_weight},
                {"seed", o.seed},
                {"device", o.device},
                {"train_windows", t.train_windows().size()},
                {"train_loss", finite(rep.train_loss)},
                {"val_loss", finite(rep.val_loss)},
                {"seconds", rep.seconds}};
  save_extractor(e, out.temp());
  out.commit();  // replaces an old extractor only now that the new one is whole
  return rep;
}

}  // namespace casg::eval
