// Stage 1: the temporal SEM VQ-VAE (model/sem.hpp) on windows of sem_window poses (encoder
// layout, normalised with the model's input statistics): model::sem_forward, then its backward
// (model::sem_decoder_backward and sem_encoder_backward), output to input:
//   output Linear <- dec GRU (and its h0: tanh Linear of the codes' mean) <- codes upsampled to
//   frames <- VQ (straight-through) <- latent Linear <- mean over r frames <- enc GRU;
//   L = MSE(rec) + codebook + beta commitment
//   (+ text_weight (1 - cos(P mean(z_q), clip)) with a training-only projection P, over the
//   windows that have words, when the cache has CLIP embeddings; the cosine's gradient reaches
//   z_e straight through, like the decoder's).
#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "core/error.hpp"
#include "kernels/concat.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/reduce.hpp"
#include "kernels/vq_train.hpp"
#include "model/sem.hpp"
#include "model/statistics.hpp"
#include "train/train_state.hpp"
#include "train/trainable.hpp"
#include "train/trainer.hpp"

namespace casg::train {

namespace {

class SemTrainer : public Trainer {
 public:
  SemTrainer(Context& ctx, model::CasgModel& m, const Cache& cache, const TrainOptions& o)
      : ctx_(ctx), m_(m), cache_(cache), o_(o) {
    const model::ModelConfig& c = m.config;
    W_ = c.sem_window;
    check(!c.sem_single_code,
          "train sem: this model's SEM is the version-1 single-code design, which this casg does "
          "not train; train a new model (casg train sem --out NEW_DIR)");
    if (o.window > 0)
      check(o.window == W_,
            "train sem: the window is the model's sem.window (" + std::to_string(W_) + ")");
    w_ = model::pack_sem(ctx, m.params, c);
    use_text_ = cache.text_dim > 0 && cache.text_window == W_;
    if (cache.text_dim > 0 && !use_text_)
      std::fprintf(stderr,
                   "train sem: the cache's text windows (%d frames) differ from sem.window (%lld): "
                   "no text loss\n",
                   cache.text_window, (long long)W_);
    int64_t stride = o.stride > 0 ? o.stride : std::max<int64_t>(1, W_ / 4);
    if (use_text_)
      stride = std::max<int64_t>(1, (stride + cache.text_stride - 1) / cache.text_stride) *
               cache.text_stride;
    train_windows_ = make_windows(cache, W_, stride, false);
    val_windows_ = spread_windows(make_windows(cache, W_, stride, true), o.val_windows);
    sampler_ = WindowSampler(train_windows_, o.seed);
    const model::ModelStatistics stats = model::read_statistics(m.params, c);
    mean_ = stats.in_mean;
    std_ = stats.in_std;
    Trainable::Registrar registrar(tr_, ctx);
    model::visit_sem_params(registrar, c, w_);
    if (use_text_) {
      const int64_t E = cache.text_dim, D = w_.D;
      std::mt19937_64 rng(o.seed ^ 0x7e47ull);
      std::uniform_real_distribution<float> u(-1.0f / std::sqrt(float(D)),
                                              1.0f / std::sqrt(float(D)));
      std::vector<float> pw(size_t(E * D)), pb(static_cast<size_t>(E));
      for (float& v : pw) v = u(rng);
      for (float& v : pb) v = u(rng);
      text_proj_ = pack_linear(ctx, pw.data(), pb.data(), E, D);
      // Training's own (the model keeps no text projection; checkpoints do).
      text_g_ = tr_.linear(ctx, "sem.text_proj", text_proj_);
    }
    vq_cfg_.beta = o.beta;
    vq_cfg_.dead_after = o.dead_after;
    vq_cfg_.seed = uint32_t(o.seed);
    vq_state_ = vq_train_state(ctx, w_.codebook, vq_cfg_);
    adam_ = make_adam(o.adam, dp_, int64_t(train_windows_.size()), o.batch, tr_);
  }

  const char* stage() const override { return "sem"; }

  struct Fwd {
    int64_t Bw = 0;        // the windows with words, first in the batch
    float text_scale = 0;  // the text term's weight on this batch (step)
    Tensor x, out, text, text_in, proj, loss;
    model::SemScratch s;
  };

  bool has_words(const Window& w) const { return use_text_ && window_text(cache_, w) != nullptr; }
  // The windows with words first (in their order), so that the text term reads a prefix of the
  // batch.
  std::vector<Window> words_first(std::vector<Window> ws) const {
    std::stable_partition(ws.begin(), ws.end(), [&](const Window& w) { return has_words(w); });
    return ws;
  }

  // Batch assembly on the host (ws: words_first): [W, B, Dp] normalised poses and [Bw, E] text
  // of the windows with words.
  void assemble(Fwd& f, const std::vector<Window>& ws) {
    f.Bw = std::count_if(ws.begin(), ws.end(), [&](const Window& w) { return has_words(w); });
    f.text_scale = o_.text_weight;
    const int64_t B = int64_t(ws.size()), Dp = w_.Dp;
    std::vector<float> x(size_t(W_ * B * Dp)), t;
    for (int64_t b = 0; b < B; ++b) {
      const CacheClip& c = cache_.clips[size_t(ws[size_t(b)].clip)];
      for (int64_t i = 0; i < W_; ++i) {
        const float* src = c.pose.data() + (ws[size_t(b)].start + i) * Dp;
        float* dst = x.data() + (i * B + b) * Dp;
        for (int64_t d = 0; d < Dp; ++d) dst[d] = (src[d] - mean_[size_t(d)]) / std_[size_t(d)];
      }
      if (b < f.Bw) {
        const float* src = window_text(cache_, ws[size_t(b)]);
        t.insert(t.end(), src, src + cache_.text_dim);
      }
      c.release();  // the window is copied: its pages leave memory (train/clip_rows.hpp)
    }
    f.x = ctx_.from({W_, B, Dp}, x);
    if (f.Bw > 0) f.text = ctx_.from({f.Bw, cache_.text_dim}, t);
  }

  void forward(Fwd& f, int64_t B, bool training) {
    f.s = model::sem_scratch(ctx_, w_, B, training);
    f.out = ctx_.zeros({W_, B, w_.Dp});
    f.loss = ctx_.zeros({4});  // rec | codebook | commitment | text
    model::sem_forward(ctx_, w_, f.x, f.s, f.out);
    if (f.Bw > 0) {
      f.text_in = ctx_.zeros({f.Bw, w_.D});
      f.proj = ctx_.zeros({f.Bw, cache_.text_dim});
      slice(ctx_, f.s.code_mean, 0, 0, f.Bw, f.text_in);
      linear_forward(ctx_, f.text_in, text_proj_, f.proj);
    }
  }

  Terms step() override {
    // This rank's part of the global batch (train/data_parallel.hpp), the windows with words
    // first over the whole batch, so that the parts together are one rank's batch.
    const std::vector<Window> global = words_first(sampler_.next(dp_.global_batch(o_.batch)));
    const std::vector<Window> ws = dp_.part_of(global);
    tr_.params().zero_grads(ctx_);
    Fwd f;
    Tensor vql;
    forward_backward(f, ws, vql, global);
    if (dp_.single()) return finish_step(f, vql, {});
    // The gradients averaged, and the loss values and code counts summed, over the ranks; the
    // counts (all ranks') then feed the dead codes and the usage as one rank's batch would.
    std::vector<std::vector<float>> sums =
        dp_.average_gradients(ctx_, tr_.params(), {&f.loss, &vql, &vq_state_.counts});
    ctx_.write(vq_state_.counts, sums[2].data());
    for (auto* v : {&sums[0], &sums[1]})
      for (float& x : *v) x /= float(dp_.size());
    return finish_step(f, vql, sums, int64_t(global.size()));
  }

  // The optimizer step, the dead codes and the terms; `sums` (loss | vql | counts) the ranks'
  // values, or empty on one rank, where they are read with the step's submission.
  Terms finish_step(Fwd& f, const Tensor& vql, const std::vector<std::vector<float>>& sums,
                    int64_t global_batch = 0) {
    Tensor clip = adam_.step(ctx_, tr_.params());
    tr_.refresh(ctx_);
    ctx_.run();
    if (vq_cfg_.dead_after > 0)
      reseeded_ += sums.empty() ? vq_reseed_dead(ctx_, vq_cfg_, vq_state_, w_.codebook, f.s.latent)
                                : reseed_over_ranks(f, global_batch, sums[2]);
    usage_ = vq_usage(ctx_, vq_state_);
    ++iteration_;
    std::vector<const Tensor*> reads;
    if (sums.empty()) reads = {&f.loss, &vql};
    if (!clip.empty()) reads.push_back(&clip);
    std::vector<std::vector<float>> r = ctx_.read(reads);
    if (!sums.empty()) r.insert(r.begin(), sums.begin(), sums.begin() + 2);
    const std::vector<float>& l = r[0];  // rec | codebook | commitment | text
    Terms t = terms(l[0], r[1][0], r[1][1], l[3]);
    if (!clip.empty()) t.push_back({"grad_norm", std::sqrt(double(r[2][1]))});
    return t;
  }

  // vq_reseed_dead over the global batch: the picks from its code counts (summed over the
  // ranks), each picked row (latent rows are s · B + b, b the window) sent by the rank whose part
  // holds its window.
  int64_t reseed_over_ranks(const Fwd& f, int64_t global_batch, const std::vector<float>& counts) {
    const int64_t B = f.x.shape()[1], S = f.s.S, D = w_.D;
    std::vector<VqReseed> picks = vq_pick_dead(vq_cfg_, vq_state_, counts, S * global_batch);
    if (picks.empty()) return 0;
    const int64_t first = int64_t(dp_.part(size_t(global_batch)).first);
    const std::vector<float> latent = ctx_.read(f.s.latent);
    std::vector<float> rows(picks.size() * size_t(D), 0.0f);
    for (size_t j = 0; j < picks.size(); ++j) {
      const int64_t s = picks[j].row / global_batch, b = picks[j].row % global_batch - first;
      if (b >= 0 && b < B)
        std::copy_n(latent.data() + (s * B + b) * D, D, rows.data() + j * size_t(D));
      picks[j].row = int64_t(j);
    }
    dp_.ranks().sum(rows.data(), rows.size(), "the rows of re-seeded codes");
    vq_reseed(ctx_, vq_state_, w_.codebook, picks, ctx_.from({int64_t(picks.size()), D}, rows));
    return int64_t(picks.size());
  }

  Terms probe(bool with_grads) override {
    const std::vector<Window> ws = words_first(std::vector<Window>(
        train_windows_.begin(),
        train_windows_.begin() + std::min(train_windows_.size(), size_t(o_.batch))));
    (void)with_grads;  // the backward always runs here (the VQ loss values come from it)
    tr_.params().zero_grads(ctx_);
    Fwd f;
    Tensor vql;
    VqTrainState keep = vq_state_;
    keep.counts = ctx_.zeros(vq_state_.counts.shape());
    keep.sums = ctx_.zeros(vq_state_.sums.shape());
    std::swap(keep, vq_state_);
    forward_backward(f, ws, vql, ws);
    std::swap(keep, vq_state_);
    const auto r = ctx_.read({&f.loss, &vql});
    return terms(r[0][0], r[1][0], r[1][1], r[0][3]);
  }
  Trainable& trainable() override { return tr_; }

  // ws: this rank's part of `global` (the whole batch on one rank).
  void forward_backward(Fwd& f, const std::vector<Window>& ws, Tensor& vql,
                        const std::vector<Window>& global) {
    assemble(f, ws);
    // The text term is a mean over the global batch's windows with words: this part's mean
    // weighs its share of them (times the ranks, whose average the gradients become).
    if (f.Bw > 0) {
      const int64_t with_words = std::count_if(global.begin(), global.end(),
                                               [&](const Window& w) { return has_words(w); });
      f.text_scale = o_.text_weight * float(dp_.size() * f.Bw) / float(with_words);
    }
    const int64_t B = int64_t(ws.size()), D = w_.D, Dp = w_.Dp;
    forward(f, B, true);
    Tensor dout = ctx_.zeros({W_ * B, Dp});
    mse_loss(ctx_, f.out.reshaped({W_ * B, Dp}), f.x.reshaped({W_ * B, Dp}), f.loss, &dout,
             {1.0f, nullptr, false, 0});
    Tensor dq = ctx_.zeros({f.s.S * B, D}), dmean = ctx_.zeros({B, D});
    model::sem_decoder_backward(ctx_, w_, f.s, dout.reshaped({W_, B, Dp}), dq, dmean);
    if (f.Bw > 0) {  // the text term reads the codes' mean of the windows with words
      Tensor dproj = ctx_.zeros({f.Bw, cache_.text_dim}), dtext = ctx_.zeros({f.Bw, D});
      cosine_loss(ctx_, f.proj, f.text, f.loss, &dproj, {f.text_scale, nullptr, false, 3});
      linear_backward(ctx_, dproj, f.text_in, text_proj_, &dtext, &text_g_.w_t, &text_g_.b);
      slice_backward(ctx_, dtext, 0, 0, dmean);
    }
    vql = ctx_.zeros({2});
    model::sem_encoder_backward(ctx_, w_, f.x, f.s, dq, dmean, vq_cfg_, vq_state_, vql);
  }

  Terms terms(double rec, double cb, double com, double text) const {
    Terms t{{"loss", rec + cb + com + text}, {"rec", rec}, {"codebook", cb}, {"commitment", com}};
    if (use_text_) t.push_back({"text", text});
    return t;
  }

  // Over every validation window, a batch at a time (memory stays at a batch's, whatever the
  // validation set's size); each term is the mean over its windows, as one batch would give it.
  // With several ranks, each takes its part of the windows and the sums are added up.
  Terms validate() override {
    if (val_windows_.empty()) return {};
    double rec = 0, cb = 0, text = 0;
    int64_t windows = 0, with_words = 0;
    const std::vector<Window> mine = dp_.part_of(val_windows_);
    for (size_t i = 0; i < mine.size(); i += size_t(o_.batch)) {
      const std::vector<Window> ws = words_first(
          std::vector<Window>(mine.begin() + int64_t(i),
                              mine.begin() + int64_t(std::min(mine.size(), i + size_t(o_.batch)))));
      Fwd f;
      assemble(f, ws);
      const int64_t B = int64_t(ws.size()), Dp = w_.Dp;
      forward(f, B, false);
      mse_loss(ctx_, f.out.reshaped({W_ * B, Dp}), f.x.reshaped({W_ * B, Dp}), f.loss, nullptr,
               {1.0f, nullptr, false, 0});
      // The VQ terms' values: codebook = commitment / beta = mean ‖z_e − e‖².
      const int64_t rows = f.s.S * B;
      Tensor diff = ctx_.zeros({rows, w_.D});
      axpby(ctx_, 1.0f, f.s.latent, -1.0f, f.s.quantized, diff);
      reduce_sum(ctx_, diff, f.loss, 1, 1.0f / float(rows * w_.D), true);
      if (f.Bw > 0)
        cosine_loss(ctx_, f.proj, f.text, f.loss, nullptr, {o_.text_weight, nullptr, false, 3});
      const std::vector<float> l = ctx_.read(f.loss);
      rec += double(l[0]) * double(B);
      cb += double(l[1]) * double(B);
      text += double(l[3]) * double(f.Bw);
      windows += B;
      with_words += f.Bw;
    }
    std::vector<double> all{rec, cb, text, double(windows), double(with_words)};
    dp_.sum(all, "the validation losses");
    const double n = all[3];
    return terms(all[0] / n, all[1] / n, o_.beta * all[1] / n, all[4] > 0 ? all[2] / all[4] : 0.0);
  }

  Terms extra() override {
    return {{"perplexity", usage_.perplexity},
            {"dead_codes", double(usage_.dead)},
            {"reseeded", double(reseeded_)}};
  }

  Checkpoint save_state() override {
    Checkpoint c;
    save_trained(ctx_, tr_, adam_, c);
    auto put = [&](const char* n, const Tensor& t) {
      if (!t.empty()) c.tensors[n] = {t.shape(), ctx_.read(t)};
    };
    put("vq.cluster_size", vq_state_.cluster_size);
    put("vq.embed_avg", vq_state_.embed_avg);
    put("vq.counts", vq_state_.counts);
    put("vq.sums", vq_state_.sums);
    std::ostringstream rng;
    rng << vq_state_.rng;
    c.state = {{"stage", "sem"},
               {"iteration", iteration_},
               {"epoch", sampler_.epoch()},
               {"cursor", sampler_.cursor()},
               {"vq_rng", rng.str()},
               {"unused_steps", vq_state_.unused_steps},
               {"reseeded", reseeded_},
               {"seed", o_.seed}};
    return c;
  }

  void load_state(const Checkpoint& c) override {
    check(c.state.value("stage", "") == "sem",
          "train sem: the checkpoint is not a stage-1 (sem) checkpoint");
    load_trained(ctx_, tr_, adam_, m_.params, c);
    auto get = [&](const char* n, Tensor& t) {
      if (!t.empty() && c.tensors.count(n)) ctx_.write(t, c.tensors.at(n).data.data());
    };
    get("vq.cluster_size", vq_state_.cluster_size);
    get("vq.embed_avg", vq_state_.embed_avg);
    get("vq.counts", vq_state_.counts);
    get("vq.sums", vq_state_.sums);
    std::istringstream rng(c.state.at("vq_rng").get<std::string>());
    rng >> vq_state_.rng;
    vq_state_.unused_steps = c.state.at("unused_steps").get<std::vector<int64_t>>();
    reseeded_ = c.state.at("reseeded");
    iteration_ = state_position(c, "iteration", "train sem");
    sampler_.seek(state_position(c, "epoch", "train sem"),
                  state_position(c, "cursor", "train sem"));
  }

  void write_back(model::CasgModel& m) override { tr_.to_model(ctx_, m.params); }

 private:
  Context& ctx_;
  model::CasgModel& m_;
  const Cache& cache_;
  TrainOptions o_;
  int64_t W_ = 0;
  model::SemWeights w_;
  LinearWeights text_proj_;
  bool use_text_ = false;
  std::vector<Window> train_windows_, val_windows_;
  WindowSampler sampler_;
  std::vector<float> mean_, std_;
  Trainable tr_;
  LinearGrads text_g_;
  VqTrainConfig vq_cfg_;
  VqTrainState vq_state_;
  Adam adam_;
  VqUsage usage_;
  int64_t reseeded_ = 0;
};

}  // namespace

std::unique_ptr<Trainer> make_sem_trainer(Context& ctx, model::CasgModel& m, const Cache& cache,
                                          const TrainOptions& o) {
  return std::make_unique<SemTrainer>(ctx, m, cache, o);
}

}  // namespace casg::train
