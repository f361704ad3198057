// Stage 2: audio encoder, gesture encoder, cell-state encoder and generator (model/*.hpp), on
// windows of T frames whose first input pose is the recorded pose s − 1 (train/gen_batch). The
// recipe (train/gen_recipe.hpp) chooses the rollout:
//   free-running (the default): generation's own loop (model::ar_begin and ar_run, without the
//     SEM) keeps every frame's activations, and the backward runs through the whole rollout
//     (model::rollout_backward: BPTT across the GRU steps, the output Linear, the feedback and
//     the next input's assembly);
//   teacher-forced: frame t's input pose is the recorded pose t − 1, the GRU in sequence mode
//     (model::teacher_forced_forward).
// Validation is free-running, as generation is. The mdn head (--head mdn) trains and validates
// teacher-forced, by the recording's likelihood under the mixture it predicts. The token head
// (--head tokens) is fed the codes the frozen SEM gives the recorded window, and its code Linear
// learns to predict each of them from the state before it (cross-entropy, the "token" term). The
// losses are train/gen_losses. The SEM is frozen and not in the graph (at generation it refines
// finished windows). The gesture encoder sees a style clip of the recorded motion centred on the
// window and longer than it (as ZeroEGGS' style encoder does; GenBatcher::style_frame) and z is
// drawn with the reparameterisation trick (eps from a seeded RNG per iteration). A model with the
// WavLM branch reads the cache's WavLM features (already at the motion rate) through its high-level
// Linear + ELU; WavLM itself is frozen.
#include <cmath>
#include <memory>

#include "core/error.hpp"
#include "kernels/concat.hpp"
#include "kernels/reparameterize.hpp"
#include "model/audio_encoder.hpp"
#include "model/generator.hpp"
#include "model/gesture_encoder.hpp"
#include "model/statistics.hpp"
#include "train/adversary.hpp"
#include "train/gen_batch.hpp"
#include "train/gen_losses.hpp"
#include "train/token_targets.hpp"
#include "train/train_state.hpp"
#include "train/trainable.hpp"
#include "train/trainer.hpp"

namespace casg::train {

namespace {

class GenTrainer : public Trainer {
 public:
  GenTrainer(Context& ctx, model::CasgModel& m, const Cache& cache, const TrainOptions& o)
      : ctx_(ctx), m_(m), cache_(cache), o_(o) {
    apply_head(m, o);
    const model::ModelConfig& c = m.config;
    check(!c.has_wavlm() || cache.wavlm.dim == c.wavlm_dim,
          cache.dir.string() +
              ": no WavLM features of the model's width (prepare the cache with --wavlm)");
    T_ = o.window > 0 ? o.window : 64;
    const int64_t Ts = o.gen.style_frames > 0 ? o.gen.style_frames : 2 * T_;
    const int64_t stride = o.stride > 0 ? o.stride : std::max<int64_t>(1, T_ / 4);
    train_windows_ = make_windows(cache, T_, stride, false);
    val_windows_ = spread_windows(make_windows(cache, T_, stride, true), o.val_windows);
    sampler_ = WindowSampler(train_windows_, o.seed);
    stats_ = model::read_statistics(m.params, c);
    feedback_constants_ = stats_.feedback_constants();
    a_ = model::pack_audio_encoder(ctx, m.params, c);
    g_ = model::pack_gesture_encoder(ctx, m.params, c);
    gen_ = model::pack_generator(ctx, m.params, c);
    if (gen_.N > 0) tokens_ = std::make_unique<TokenTargets>(ctx, m, gen_, T_);
    Trainable::Registrar registrar(tr_, ctx);
    model::visit_audio_encoder_params(registrar, c, a_);
    model::visit_gesture_encoder_params(registrar, c, g_);
    model::visit_generator_params(registrar, c, gen_);
    adam_ = make_adam(o.adam, dp_, int64_t(train_windows_.size()), o.batch, tr_);
    fb_ = model::feedback_map(ctx, c, feedback_constants_);
    const motion::FeatureLayout lay = motion::FeatureLayout::prediction(c.joints);
    std::vector<int> parents;
    for (const motion::Joint& j : m.skeleton.joints) parents.push_back(j.parent);
    fk_ = make_forward_kinematics(ctx, lay, parents);
    losses_ =
        std::make_unique<GenLosses>(ctx, o.gen, lay, stats_, float(1.0 / cache.fps), fk_, gen_.K);
    GenBatchParts parts = losses_->batch_parts();
    parts.poses = tokens_ != nullptr;
    batcher_ = std::make_unique<GenBatcher>(ctx, cache, c, a_, stats_, T_, Ts, parts, fk_);
    if (o.gen.weights.adversarial > 0) {
      check(gen_.K == 0,
            "train gen: --adversarial needs the regression head (the mdn head's output is a "
            "mixture, not motion the discriminator can judge)");
      adversary_ = std::make_unique<Adversary>(ctx, dp_, gen_.Dpred, a_.F, T_,
                                               o.gen.weights.adversarial, o.seed, o.adam,
                                               int64_t(train_windows_.size()), o.batch, m.dir);
    }
  }

  const char* stage() const override { return "gen"; }

 private:
  // --head: the model's generator takes the recipe's output head (a new output Linear, seeded
  // from the training seed, when it changes).
  static void apply_head(model::CasgModel& m, const TrainOptions& o) {
    if (o.gen.head.empty()) return;
    model::ModelConfig c = m.config;
    c.head = o.gen.head;
    c.mixtures = c.mdn_head() ? o.gen.mixtures : 0;
    if (c.head != m.config.head || c.mixtures != m.config.mixtures)
      model::reconfigure(m, c, o.seed);
  }

  // Everything one forward keeps for its backward.
  struct Fwd {
    GenBatch in;
    model::AudioLowActivations audio;
    model::AudioHighActivations high;
    Tensor a3, embedding;  // the low-level encoder's [B, A, T]; with the WavLM branch's [B, A', T]
    model::GestureEncoderActivations gesture;
    Tensor stats, z;
    model::CellStateActivations cell;
    Tensor hinit;  // teacher-forced: the cell state (free-running: the session's)
    bool teacher_forced = false;
    bool grads = false;  // a backward follows: terms computed with their gradients
    model::TeacherForcedActivations tf;
    std::vector<model::FrameActivations> frames;
    Tensor pred, loss;
    TokenTargets::Window tokens;  // the token head's
  };

  // The top layer's state before each code's first frame: h0's, then frame t − 1's output.
  std::vector<Tensor> code_states(const Fwd& f) {
    const int64_t B = f.in.B, H = gen_.H, S = T_ / gen_.r;
    std::vector<Tensor> states;
    for (int64_t k = 0; k < S; ++k) {
      Tensor st = ctx_.zeros({1, B, H});
      if (!f.teacher_forced)
        slice(ctx_, f.frames[size_t(k * gen_.r)].h_prev, 0, gen_.L - 1, 1, st);
      else if (k == 0)
        slice(ctx_, f.hinit, 0, gen_.L - 1, 1, st);
      else
        slice(ctx_, f.tf.out, 0, k * gen_.r - 1, 1, st);
      states.push_back(st);
    }
    return states;
  }

  void token_forward(Fwd& f) {
    tokens_->forward(gen_, f.tokens, code_states(f), o_.gen.weights.token, f.loss,
                     GenLosses::kToken, f.grads);
  }

  // The batch's noise: this iteration's stream (train/gen_batch).
  uint64_t noise_seed() const { return o_.seed * 0x2545F4914F6CDD1Dull + uint64_t(iteration_); }

  void encode_style(Fwd& f) {
    f.stats = ctx_.zeros({f.in.B, 2 * g_.S});
    model::gesture_encoder_forward(ctx_, g_, f.in.style, f.stats, &f.gesture);
  }

  void forward(Fwd& f) {
    const model::ModelConfig& c = m_.config;
    const int64_t B = f.in.B, T = T_, S = g_.S, Dq = gen_.Dout;
    // Audio encoder (the window's features already hold the k31 conv's context).
    f.a3 = ctx_.zeros({B, a_.A, T});
    model::audio_low_forward(ctx_, a_, f.in.feats, 0, f.a3, &f.audio);
    f.embedding = f.a3;
    if (a_.has_high) {
      Tensor high = ctx_.zeros({B, a_.A2, T});
      model::audio_high_forward(ctx_, a_, f.in.wavlm, cache_.fps, cache_.fps, high, &f.high);
      f.embedding = ctx_.zeros({B, gen_.A, T});
      concat(ctx_, {f.a3, high}, 1, f.embedding);
    }
    encode_style(f);
    f.z = ctx_.zeros({B, S});
    reparameterize(ctx_, f.stats, f.in.eps, 1.0f, f.z);
    f.pred = ctx_.zeros({T, B, Dq});
    f.loss = ctx_.zeros({GenLosses::kTerms});
    f.teacher_forced = f.teacher_forced || gen_.K > 0;
    if (tokens_) f.tokens = tokens_->encode(f.in.poses);
    if (f.teacher_forced) {
      f.hinit = ctx_.zeros({gen_.L, B, gen_.H});
      model::cell_state_forward(ctx_, gen_, f.in.seed, f.z, f.hinit, &f.cell);
      const Tensor codes = tokens_ ? tokens_->per_frame(f.tokens) : Tensor();
      model::teacher_forced_forward(ctx_, gen_, f.in.pose_prev, f.embedding, f.z, f.hinit, f.pred,
                                    f.tf, tokens_ ? &codes : nullptr);
      if (tokens_) token_forward(f);
      return;
    }
    const std::vector<float> lengths(static_cast<size_t>(B), static_cast<float>(T));
    model::ArSession s = model::ar_begin(ctx_, gen_, nullptr, c, feedback_constants_, lengths, f.z,
                                         f.in.seed, T, false, 0.0f, &f.cell);
    model::ar_run(ctx_, gen_, nullptr, s, f.embedding, &f.frames,
                  tokens_ ? &f.tokens.codes : nullptr);
    if (tokens_) token_forward(f);
    std::vector<Tensor> preds;
    for (const model::FrameActivations& a : f.frames) preds.push_back(a.pred.reshaped({1, B, Dq}));
    concat(ctx_, preds, 0, f.pred);
  }

  void backward(Fwd& f, const Tensor& dpred, Tensor& dstats) {
    const int64_t B = f.in.B, T = T_;
    Tensor dembedding = ctx_.zeros({B, gen_.A, T}), dz = ctx_.zeros({B, g_.S}),
           dh0 = ctx_.zeros({gen_.L, B, gen_.H});
    const Tensor dstate = tokens_ ? tokens_->backward(gen_, f.tokens) : Tensor();
    const Tensor* ds = tokens_ ? &dstate : nullptr;
    if (f.teacher_forced)
      model::teacher_forced_backward(ctx_, gen_, f.tf, f.hinit, dpred, dembedding, dz, dh0, ds);
    else
      model::rollout_backward(ctx_, gen_, fb_, f.frames, dpred, dembedding, dz, dh0, ds);
    model::cell_state_backward(ctx_, gen_, f.cell, dh0, dz);
    reparameterize_backward(ctx_, f.stats, f.z, dz, dstats);
    model::gesture_encoder_backward(ctx_, g_, f.in.style, f.gesture, dstats);
    Tensor da3 = dembedding;
    if (a_.has_high) {
      da3 = ctx_.zeros({B, a_.A, T});
      Tensor dhigh = ctx_.zeros({B, a_.A2, T});
      concat_backward(ctx_, dembedding, 1, {&da3, &dhigh});
      model::audio_high_backward(ctx_, a_, f.high, dhigh);
    }
    model::audio_low_backward(ctx_, a_, f.in.feats, f.audio, da3);
  }

  // The logged terms of a loss tensor, and the adversarial term's (one read).
  Terms read_terms(const Tensor& loss) {
    if (!adversary_) return losses_->terms(ctx_.read(loss));
    const std::vector<std::vector<float>> r = ctx_.read({&loss, &adversary_->loss()});
    Terms t = losses_->terms(r[0]);
    adversary_->add_terms(t, r[1]);
    return t;
  }

  // One forward + backward (gradients accumulated into the ParamSet's) of the global batch's
  // windows from `first` on (train/gen_batch); a training step's also steps the discriminator.
  void forward_backward(const std::vector<Window>& ws, int64_t first = 0,
                        bool train_adversary = false) {
    Fwd f;
    const uint64_t seed = noise_seed();
    f.in = batcher_->make(ws, &seed, first);
    f.teacher_forced = o_.gen.teacher_forced_at(iteration_);
    f.grads = true;
    forward(f);
    Tensor dpred = ctx_.zeros(f.pred.shape()), dstats = ctx_.zeros(f.stats.shape());
    losses_->compute(f.in, f.pred, f.stats, iteration_, f.loss, &dpred, &dstats);
    if (adversary_) adversary_->step(f.in.target, f.pred, f.in.feats, train_adversary, &dpred);
    backward(f, dpred, dstats);
    last_loss_ = f.loss;
  }

 public:
  Terms probe(bool with_grads) override {
    std::vector<Window> ws(
        train_windows_.begin(),
        train_windows_.begin() + int64_t(std::min(train_windows_.size(), size_t(o_.batch))));
    if (with_grads) {
      tr_.params().zero_grads(ctx_);
      forward_backward(ws);
      ctx_.run();
      return read_terms(last_loss_);
    }
    Fwd f;
    const uint64_t seed = noise_seed();
    f.in = batcher_->make(ws, &seed);
    f.teacher_forced = o_.gen.teacher_forced_at(iteration_);
    forward(f);
    losses_->compute(f.in, f.pred, f.stats, iteration_, f.loss, nullptr, nullptr);
    if (adversary_) adversary_->step(f.in.target, f.pred, f.in.feats, false, nullptr);
    return read_terms(f.loss);
  }
  Trainable& trainable() override { return tr_; }

  Rollout probe_rollout() override {
    Fwd f;
    f.in = batcher_->make({train_windows_.front()});
    forward(f);
    Rollout r{ctx_.read(f.in.feats), ctx_.read(f.in.style), ctx_.read(f.in.seed),
              ctx_.read(f.a3),       ctx_.read(f.z),        ctx_.read(f.pred)};
    for (size_t i = 0; i < r.pred.size(); ++i) {
      const size_t d = i % stats_.out_std.size();
      r.pred[i] = r.pred[i] * stats_.out_std[d] + stats_.out_mean[d];
    }
    return r;
  }

  Terms step() override {
    // This rank's part of the global batch (train/data_parallel.hpp).
    const std::vector<Window> global = sampler_.next(dp_.global_batch(o_.batch));
    const std::vector<Window> ws = dp_.part_of(global);
    tr_.params().zero_grads(ctx_);
    forward_backward(ws, int64_t(dp_.part(global.size()).first), true);
    std::vector<const Tensor*> losses{&last_loss_};
    if (adversary_) losses.push_back(&adversary_->loss());
    std::vector<std::vector<float>> mean;  // several ranks: the mean of theirs
    if (!dp_.single()) {
      mean = dp_.average_gradients(ctx_, tr_.params(), losses);
      for (std::vector<float>& l : mean)
        for (float& v : l) v /= float(dp_.size());
    }
    Tensor clip = adam_.step(ctx_, tr_.params());
    tr_.refresh(ctx_);
    ++iteration_;
    // The step and the read-back in one submission.
    std::vector<const Tensor*> reads;
    if (dp_.single()) reads = losses;
    if (!clip.empty()) reads.push_back(&clip);
    std::vector<std::vector<float>> r = ctx_.read(reads);
    if (!dp_.single()) r.insert(r.begin(), mean.begin(), mean.end());
    Terms t = losses_->terms(r[0]);
    if (adversary_) adversary_->add_terms(t, r[1]);
    if (!clip.empty()) t.push_back({"grad_norm", std::sqrt(double(r.back()[1]))});
    return t;
  }

  // With several ranks, each takes its part of the windows and the sums are added up.
  Terms validate() override {
    if (val_windows_.empty()) return {};
    constexpr int kTerms = GenLosses::kTerms;
    std::vector<double> sum(kTerms + 1, 0.0);  // the terms' sums | windows
    const std::vector<Window> mine = dp_.part_of(val_windows_);
    for (size_t i = 0; i < mine.size(); i += size_t(o_.batch)) {
      std::vector<Window> ws(mine.begin() + int64_t(i),
                             mine.begin() + int64_t(std::min(mine.size(), i + size_t(o_.batch))));
      Fwd f;
      f.in = batcher_->make(ws);  // z = mu; free-running whatever the training mode
      forward(f);
      losses_->compute(f.in, f.pred, f.stats, iteration_, f.loss, nullptr, nullptr);
      const std::vector<float> l = ctx_.read(f.loss);
      for (int k = 0; k < kTerms; ++k) sum[size_t(k)] += double(l[size_t(k)]) * double(ws.size());
      sum[kTerms] += double(ws.size());
    }
    dp_.sum(sum, "the validation losses");
    std::vector<float> mean(kTerms);
    for (int k = 0; k < kTerms; ++k) mean[size_t(k)] = float(sum[size_t(k)] / sum[kTerms]);
    return losses_->terms(mean);
  }

  Checkpoint save_state() override {
    Checkpoint c;
    save_trained(ctx_, tr_, adam_, c);
    if (adversary_) adversary_->save(c);
    c.state = {{"stage", "gen"},
               {"iteration", iteration_},
               {"epoch", sampler_.epoch()},
               {"cursor", sampler_.cursor()},
               {"seed", o_.seed}};
    return c;
  }

  void load_state(const Checkpoint& c) override {
    check(c.state.value("stage", "") == "gen",
          "train gen: the checkpoint is not a stage-2 (gen) checkpoint");
    load_trained(ctx_, tr_, adam_, m_.params, c);
    if (adversary_) adversary_->load(c);
    iteration_ = state_position(c, "iteration", "train gen");
    sampler_.seek(state_position(c, "epoch", "train gen"),
                  state_position(c, "cursor", "train gen"));
  }

  void write_back(model::CasgModel& m) override {
    tr_.to_model(ctx_, m.params);
    if (adversary_ && !m.dir.empty()) adversary_->write(m.dir);
    // Default style: mean mu over the training windows, at most kStyleWindows of them spread
    // evenly (a whole forward per window: all of a large dataset's would take longer than
    // training it briefly, and the mean of thousands moves no further).
    const int64_t S = g_.S;
    const std::vector<Window> windows = spread_windows(train_windows_, kStyleWindows);
    std::vector<double> acc(static_cast<size_t>(S), 0.0);
    int64_t n = 0;
    for (size_t i = 0; i < windows.size(); i += size_t(o_.batch)) {
      std::vector<Window> ws(
          windows.begin() + int64_t(i),
          windows.begin() + int64_t(std::min(windows.size(), i + size_t(o_.batch))));
      Fwd f;
      f.in = batcher_->make(ws);
      encode_style(f);  // the style depends on the gesture encoder only
      const std::vector<float> st = ctx_.read(f.stats);
      for (size_t b = 0; b < ws.size(); ++b)
        for (int64_t s = 0; s < S; ++s) acc[size_t(s)] += st[b * size_t(2 * S) + size_t(s)];
      n += int64_t(ws.size());
    }
    model::ModelStatistics style;
    style.default_style.resize(static_cast<size_t>(S));
    for (int64_t s = 0; s < S; ++s)
      style.default_style[size_t(s)] = float(acc[size_t(s)] / double(std::max<int64_t>(n, 1)));
    model::write_statistics(m.params, m.config, style);
  }

 private:
  static constexpr int64_t kStyleWindows = 4096;
  Context& ctx_;
  model::CasgModel& m_;
  const Cache& cache_;
  TrainOptions o_;
  int64_t T_ = 64;  // window frames
  std::vector<Window> train_windows_, val_windows_;
  WindowSampler sampler_;
  model::ModelStatistics stats_;
  std::vector<float> feedback_constants_;
  model::AudioEncoderWeights a_;
  model::GestureEncoderWeights g_;
  model::GeneratorWeights gen_;
  std::unique_ptr<TokenTargets> tokens_;  // the token head's, when the model has one
  Trainable tr_;
  Adam adam_;
  model::FeedbackMap fb_;
  ForwardKinematics fk_;
  std::unique_ptr<GenLosses> losses_;
  std::unique_ptr<GenBatcher> batcher_;
  std::unique_ptr<Adversary> adversary_;  // the adversarial term's, when its weight is above 0
  Tensor last_loss_;
};

}  // namespace

std::unique_ptr<Trainer> make_gen_trainer(Context& ctx, model::CasgModel& m, const Cache& cache,
                                          const TrainOptions& o) {
  return std::make_unique<GenTrainer>(ctx, m, cache, o);
}

}  // namespace casg::train
