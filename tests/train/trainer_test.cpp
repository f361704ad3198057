#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>

#include "core/error.hpp"
#include "model/audio_encoder.hpp"
#include "model/casg_model.hpp"
#include "model/generator.hpp"
#include "model/gesture_encoder.hpp"
#include "motion/bvh.hpp"
#include "tests/train/synthetic_data.hpp"
#include "train/checkpoint.hpp"
#include "train/prepare.hpp"
#include "train/trainable.hpp"
#include "train/trainer.hpp"

namespace fs = std::filesystem;
using namespace casg;

namespace {

struct Fixture {
  fs::path dir;
  train::Cache cache;
  model::CasgModel model;  // with the WavLM branch when the cache has WavLM features
};

// What the fixture's cache holds beside motion and audio.
enum class Data { plain, wavlm, text };

// The synthetic dataset's cache (with WavLM features of the tiny test WavLM, or CLIP embeddings
// of the tiny test CLIP over the SEM's windows: take a has words, take b none) and a tiny model
// for it; built once per process, each kind only by the tests that use it.
Fixture make_fixture(Data data) {
  const bool wavlm = data == Data::wavlm;
  Fixture x;
  x.dir = fs::temp_directory_path() /
          ("casg_trainer_test_" + std::to_string(::getpid()) + "_" + std::to_string(int(data)));
  fs::remove_all(x.dir);
  train_fixture::write_synthetic_dataset(x.dir / "data");
  train::PrepareOptions o;
  o.data = x.dir / "data";
  o.out = x.dir / "cache";
  o.val_seconds = 0.8;
  o.verbose = false;
  if (wavlm) {
    o.wavlm_dir = fs::path(CASG_TEST_DATA) / "model/wavlm_base";
    o.wavlm_on_cpu = true;
  }
  if (data == Data::text) {
    train_fixture::embed_text_with_the_test_clip(o);
  }
  train::prepare_cache(o, train_fixture::tiny_config());
  x.cache = train::load_cache(x.dir / "cache");
  model::ModelConfig c = train_fixture::tiny_config();
  train::attach_cache_wavlm(x.cache, c);
  const motion::Motion sk = motion::read_bvh(x.dir / "cache/skeleton.bvh");
  x.model = model::init_model(c, sk, 3);
  x.model.params["norm.input.mean"].data = x.cache.in_stats.mean;
  x.model.params["norm.input.std"].data = x.cache.in_stats.std;
  x.model.params["norm.output.mean"].data = x.cache.out_stats.mean;
  x.model.params["norm.output.std"].data = x.cache.out_stats.std;
  const motion::NormStats audio = train::audio_statistics(x.cache);
  x.model.params["norm.audio.mean"].data = audio.mean;
  x.model.params["norm.audio.std"].data = audio.std;
  return x;
}

// The fixtures' folders go when the process ends.
struct Fixtures {
  std::unique_ptr<Fixture> made[3];
  ~Fixtures() {
    std::error_code ec;
    for (const auto& f : made)
      if (f) fs::remove_all(f->dir, ec);
  }
};

Fixture& fixture(Data data = Data::plain) {
  static Fixtures all;
  std::unique_ptr<Fixture>& f = all.made[int(data)];
  if (!f) f = std::make_unique<Fixture>(make_fixture(data));
  return *f;
}

train::TrainOptions options() {
  train::TrainOptions o;
  o.batch = 4;
  o.window = 0;
  o.seed = 5;
  o.adam.lr = 3e-3f;
  o.adam.clip_norm = 1.0f;
  o.dead_after = 3;
  return o;
}

std::unique_ptr<train::Trainer> make(bool sem, Context& ctx, model::CasgModel& m,
                                     train::TrainOptions o, Data data = Data::plain) {
  if (!sem && o.window == 0) o.window = 16;
  const train::Cache& cache = fixture(data).cache;
  return sem ? train::make_sem_trainer(ctx, m, cache, o)
             : train::make_gen_trainer(ctx, m, cache, o);
}

// Central differences of the probe loss against the analytic gradient, per parameter tensor
// (CPU backend, float32), on three entries of each: two at a fixed stride and the one with the
// largest analytic gradient. A tensor passes when ‖g_analytic − g_fd‖ ≤ 5 % of ‖g_fd‖ over those
// entries, so a tensor whose gradients are all small is held to their own scale (the smallest
// largest entry here is about 1e-3, and the worst tensor measured agrees to 1.3 %); the floor of
// 1e-6 only spares a tensor whose three entries have no gradient at all. The SEM's check steps
// by 1e-2. The generator's runs its frame terms as MSE (L1's kinks are not differentiable;
// l1_loss has its own test) and takes, per entry, the better of two steps: at 1e-3 float32
// rounding of the loss stays small beside small entries, and 1e-4 no longer moves the gesture
// encoder's ReLUs across the kinks near its largest entries, which the free-running rollout
// (every frame feeds the next) carries far (gesture.conv1.weight's largest entry measures 0.570
// at 1e-3, 0.604 at 3e-4, 0.639 at 1e-4, analytic 0.640). A wrong gradient disagrees at both.
// With head "mdn" the generator's one frame term is the mixture's NLL (teacher-forced).
void gradient_check(bool sem, Data data = Data::plain, bool teacher_forcing = false,
                    const std::string& head = "", float adversarial = 0.0f) {
  Context ctx = Context::cpu();
  model::CasgModel m = fixture(data).model;
  if (data == Data::plain)
    m.config.sem_upsample = "hold";  // both upsamplings: the text check's is the default
  train::TrainOptions o = options();
  o.text_weight = 0.5f;
  o.gen.distance = train::Distance::mse;
  o.gen.teacher_forcing = teacher_forcing;
  o.gen.head = head;
  o.gen.mixtures = 3;
  if (adversarial > 0) {
    // The adversarial term alone (with the KL), so that its gradient is the one checked; the
    // discriminator's patch is 29 frames.
    train::GenLossWeights& w = o.gen.weights;
    w.root_vel = w.root_vrt = w.lpos = w.lrot = w.lvel = w.lvrt = w.root_pos = w.root_rot = 0.0f;
    w.accel = w.ldvl = w.ldvt = w.cpos = w.crot = w.cvel = w.cvrt = w.cdvl = w.cdvt = 0.0f;
    w.adversarial = adversarial;
    o.window = 32;
  }
  // The adversarial term's gradients are small beside its value (the scores of a fresh
  // discriminator move little with the motion), so its steps are ten times larger.
  const std::vector<float> steps = sem               ? std::vector<float>{1e-2f}
                                   : adversarial > 0 ? std::vector<float>{1e-2f, 1e-3f}
                                                     : std::vector<float>{1e-3f, 1e-4f};
  auto t = make(sem, ctx, m, o, data);
  t->probe(true);
  auto& ps = t->trainable().params();
  std::vector<std::vector<float>> grads;
  for (train::Param& p : ps.params()) grads.push_back(ctx.read(p.grad));
  int checked = 0, bad = 0;
  size_t pi = 0;
  for (train::Param& p : ps.params()) {
    const std::vector<float>& g = grads[pi++];
    // The VQ encoder side trains by the straight-through estimator, which is by design not the
    // derivative of the loss (z_q is piecewise constant in z_e): vq_backward is checked in
    // tests/kernels/vq_train_test, the GRU chain by the generator's check. Here: the decoder
    // side and the text projection, exact gradients.
    if (p.name == "sem.codebook" || p.name.rfind("sem.encoder", 0) == 0) continue;
    float* w = p.param.data();
    const int64_t n = p.param.numel();
    const int64_t largest =
        std::max_element(g.begin(), g.end(),
                         [](float a, float b) { return std::abs(a) < std::abs(b); }) -
        g.begin();
    double gap = 0, scale = 0;
    std::ostringstream seen;
    for (const int64_t i : {int64_t(13 % n), int64_t((7919 + 13) % n), largest}) {
      const float keep = w[i];
      const double an = g[size_t(i)];
      double fd = 0;
      seen << "\n  [" << i << "] analytic " << an << ", differences";
      for (float step : steps) {
        const float h = step * std::max(1.0f, std::abs(keep));
        w[i] = keep + h;
        t->trainable().refresh(ctx);
        const double lp = t->probe(false)[0].second;
        w[i] = keep - h;
        t->trainable().refresh(ctx);
        const double lm = t->probe(false)[0].second;
        w[i] = keep;
        t->trainable().refresh(ctx);
        const double d = (lp - lm) / (2.0 * h);
        if (step == steps.front() || std::abs(d - an) < std::abs(fd - an)) fd = d;
        seen << " " << d;
      }
      gap += (fd - an) * (fd - an);
      scale += fd * fd;
    }
    ++checked;
    const double err = std::sqrt(gap) / std::max(std::sqrt(scale), 1e-6);
    if (err > 0.05) {
      ++bad;
      ADD_FAILURE() << p.name << ": relative error " << err << seen.str();
    }
  }
  EXPECT_GT(checked, 4);
  EXPECT_EQ(bad, 0);
  if (m.config.has_wavlm()) {
    bool high = false;
    for (train::Param& p : ps.params()) high = high || p.name.rfind("audio_high", 0) == 0;
    EXPECT_TRUE(high) << "the WavLM branch is not trained";
  }
}

// Steps 1..6 uninterrupted equal steps 1..3, checkpoint, fresh trainer, resume, steps 4..6.
void resume_check(bool sem, const train::TrainOptions& o = options()) {
  Context ctx = Context::cpu();
  model::CasgModel m1 = fixture().model, m2 = fixture().model, m3 = fixture().model;
  auto a = make(sem, ctx, m1, o);
  std::vector<double> full;
  for (int i = 0; i < 6; ++i) full.push_back(a->step()[0].second);
  auto b = make(sem, ctx, m2, o);
  std::vector<double> part;
  for (int i = 0; i < 3; ++i) part.push_back(b->step()[0].second);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(part[size_t(i)], full[size_t(i)]) << "same seed, step " << i;
  const fs::path ck = fixture().dir / (sem ? "sem.ckpt" : "gen.ckpt");
  train::save_checkpoint(ck, b->save_state());
  b.reset();
  auto c = make(sem, ctx, m3, o);
  c->load_state(train::load_checkpoint(ck));
  EXPECT_EQ(c->iteration(), 3);
  // Bitwise: the CPU backend's threads split work by shape and thread count only.
  for (int i = 3; i < 6; ++i)
    EXPECT_EQ(c->step()[0].second, full[size_t(i)]) << "resumed step " << i;
}

}  // namespace

TEST(Trainer, SemGradientMatchesFiniteDifferences) { gradient_check(true); }
TEST(Trainer, SemWithTextGradientMatchesFiniteDifferences) { gradient_check(true, Data::text); }
TEST(Trainer, GenGradientMatchesFiniteDifferences) { gradient_check(false); }
// The adversarial term's gradient, through the discriminator and the free-running rollout.
TEST(Trainer, GenWithAdversaryGradientMatchesFiniteDifferences) {
  gradient_check(false, Data::plain, false, "", 0.5f);
}
TEST(Trainer, GenTeacherForcedGradientMatchesFiniteDifferences) {
  gradient_check(false, Data::plain, true);
}
TEST(Trainer, GenWithWavlmGradientMatchesFiniteDifferences) { gradient_check(false, Data::wavlm); }
TEST(Trainer, GenMdnHeadGradientMatchesFiniteDifferences) {
  gradient_check(false, Data::plain, false, "mdn");
}
TEST(Trainer, GenTokenHeadGradientMatchesFiniteDifferences) {
  gradient_check(false, Data::plain, false, "tokens");
}
TEST(Trainer, GenTokenHeadTeacherForcedGradientMatchesFiniteDifferences) {
  gradient_check(false, Data::plain, true, "tokens");
}

// --head mdn gives the model a mixture output of the chosen width and trains it by its NLL
// alone; the frame terms are not computed.
TEST(Trainer, GenMdnHeadReconfiguresTheModelAndLogsItsNll) {
  Context ctx = Context::cpu();
  model::CasgModel m = fixture().model;
  const std::vector<float> kept = m.params.at("generator.gru.weight_ih_l0").data;
  train::TrainOptions o = options();
  o.gen.head = "mdn";
  o.gen.mixtures = 2;
  std::map<std::string, double> got;
  for (const auto& [name, v] : make(false, ctx, m, o)->probe(false)) got[name] = v;
  EXPECT_EQ(m.config.head, "mdn");
  EXPECT_EQ(m.config.mixtures, 2);
  EXPECT_EQ(m.params.at("generator.output.weight").shape,
            (std::vector<int64_t>{m.config.head_dims(), m.config.hidden}));
  EXPECT_EQ(m.params.at("generator.gru.weight_ih_l0").data, kept) << "a kept tensor changed";
  EXPECT_TRUE(std::isfinite(got.at("nll")));
  EXPECT_NE(got.at("nll"), 0.0);
  for (const char* name : {"lpos", "lrot", "lvel", "cpos", "root_pos"})
    EXPECT_EQ(got.at(name), 0.0);
}

// --head tokens adds the code's input columns and the code Linear; the input Linear and the
// GRU's first layer start again (their shapes change), the rest is kept, and the code term is
// logged beside the frame terms.
TEST(Trainer, GenTokenHeadReconfiguresTheModelAndLogsItsTerm) {
  Context ctx = Context::cpu();
  model::CasgModel m = fixture().model;
  const std::vector<float> kept = m.params.at("generator.output.weight").data;
  train::TrainOptions o = options();
  o.gen.head = "tokens";
  std::map<std::string, double> got;
  for (const auto& [name, v] : make(false, ctx, m, o)->probe(false)) got[name] = v;
  EXPECT_EQ(m.config.head, "tokens");
  EXPECT_EQ(m.params.at("generator.input.weight").shape,
            (std::vector<int64_t>{m.config.hidden, m.config.input_dims()}));
  EXPECT_EQ(m.params.at("generator.output.weight").data, kept);
  EXPECT_NEAR(got.at("token"), std::log(double(m.config.sem_codes)), 1.0);
  EXPECT_GT(got.at("lpos"), 0.0);
}
// The text term is the mean over the windows with words: adding word-less windows (take b's) to
// the batch leaves it as it is (each window's codes depend on that window alone).
TEST(Trainer, SemTextTermCountsOnlyWindowsWithWords) {
  Context ctx = Context::cpu();
  const train::Cache& cache = fixture(Data::text).cache;
  const int64_t W = fixture(Data::text).model.config.sem_window;
  const std::vector<train::Window> ws = train::make_windows(cache, W, cache.text_stride, false);
  const auto worded = size_t(std::count_if(ws.begin(), ws.end(), [&](const train::Window& w) {
    return train::window_text(cache, w) != nullptr;
  }));
  ASSERT_GT(worded, 0u);
  ASSERT_LT(worded, ws.size());
  ASSERT_NE(train::window_text(cache, ws.front()), nullptr);  // take a's windows come first
  auto text_term = [&](size_t batch) {
    model::CasgModel m = fixture(Data::text).model;
    train::TrainOptions o = options();
    o.batch = int64_t(batch);
    for (const auto& [name, v] : make(true, ctx, m, o, Data::text)->probe(false))
      if (name == "text") return v;
    ADD_FAILURE() << "no text term";
    return 0.0;
  };
  const double words_only = text_term(worded), all = text_term(ws.size());
  EXPECT_GT(words_only, 0.0);
  EXPECT_NEAR(all, words_only, 1e-5 * words_only);
}

TEST(Trainer, SemRefusesAVersionOneSingleCodeSem) {
  Context ctx = Context::cpu();
  model::CasgModel m = fixture().model;
  m.config.sem_single_code = true;
  try {
    make(true, ctx, m, options());
    ADD_FAILURE() << "a single-code SEM was trained";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("version-1 single-code"), std::string::npos) << e.what();
  }
}

TEST(Trainer, SemResumeEqualsUninterrupted) { resume_check(true); }
TEST(Trainer, GenResumeEqualsUninterrupted) { resume_check(false); }
// The discriminator and its Adam come back from the checkpoint: a fresh one would score the
// resumed steps differently.
TEST(Trainer, GenWithAdversaryResumeEqualsUninterrupted) {
  train::TrainOptions o = options();
  o.window = 32;
  o.gen.weights.adversarial = 0.5f;
  resume_check(false, o);
}

TEST(Trainer, LoopLowersValidationLossAndResumesFromCheckpoint) {
  for (bool sem : {true, false}) {
    Context ctx = Context::cpu();
    model::CasgModel m = fixture().model;
    auto t = make(sem, ctx, m, options());
    train::LoopOptions lo;
    lo.iterations = 40;
    lo.val_every = 20;
    lo.checkpoint_every = 20;
    lo.checkpoint = fixture().dir / (sem ? "loop_sem.ckpt" : "loop_gen.ckpt");
    lo.log = fixture().dir / (sem ? "loop_sem.jsonl" : "loop_gen.jsonl");
    lo.progress = false;
    const train::LoopResult r = train::run_training(*t, lo);
    ASSERT_FALSE(r.first_val.empty());
    EXPECT_LT(r.last_val[0].second, r.first_val[0].second) << (sem ? "sem" : "gen");
    // --resume with a larger budget continues from iteration 40.
    model::CasgModel m2 = fixture().model;
    auto t2 = make(sem, ctx, m2, options());
    lo.iterations = 42;
    lo.resume = true;
    const train::LoopResult r2 = train::run_training(*t2, lo);
    EXPECT_EQ(r2.iterations, 42);
    EXPECT_EQ(r2.train_terms.size(), 2u);
    t2->write_back(m2);
    // A damaged checkpoint fails naming itself: a data cursor outside the windows (it used to
    // crash), a NaN Adam moment (it used to train on into NaN weights saved as trained).
    const train::Checkpoint good = train::load_checkpoint(lo.checkpoint);
    auto resume_error = [&](const train::Checkpoint& bad) {
      train::save_checkpoint(lo.checkpoint, bad);
      model::CasgModel m3 = fixture().model;
      auto t3 = make(sem, ctx, m3, options());
      try {
        train::run_training(*t3, lo);
      } catch (const Error& e) {
        return std::string(e.what());
      }
      return std::string("(no error)");
    };
    train::Checkpoint bad = good;
    bad.state["cursor"] = -5;
    const std::string cursor = resume_error(bad);
    EXPECT_EQ(cursor.rfind(lo.checkpoint.string() + ": ", 0), 0u) << cursor;
    EXPECT_NE(cursor.find("cursor -5) is outside the"), std::string::npos) << cursor;
    bad = good;
    std::string moment;
    for (auto& [name, t] : bad.tensors)
      if (name.rfind("adam.", 0) == 0) {
        t.data[0] = std::nanf("");
        moment = name;
        break;
      }
    EXPECT_NE(resume_error(bad).find("tensor '" + moment + "': element 0 is nan"),
              std::string::npos);
    bad = good;
    bad.state.erase("cursor");
    EXPECT_NE(resume_error(bad).find(lo.checkpoint.string() + ": damaged training state"),
              std::string::npos);
  }
}

// Every term of the recipe is logged; a term weighed 0 logs 0 and leaves the others as they were
// (its dispatches are skipped, not multiplied by 0).
TEST(Trainer, GenLogsEveryTermAndSkipsThoseWeighedZero) {
  Context ctx = Context::cpu();
  const auto run = [&](const train::TrainOptions& o) {
    model::CasgModel m = fixture().model;
    std::map<std::string, double> got;
    for (const auto& [name, v] : make(false, ctx, m, o)->probe(false)) got[name] = v;
    return got;
  };
  train::TrainOptions o = options();
  const auto all = run(o);
  for (const char* name :
       {"root_vel", "root_vrt", "lpos", "lrot", "lvel", "lvrt", "ldvl", "ldvt", "root_pos",
        "root_rot", "cpos", "crot", "cvel", "cvrt", "cdvl", "cdvt", "accel", "kl"}) {
    ASSERT_TRUE(all.count(name)) << name;
    EXPECT_GT(all.at(name), 0.0) << name;
  }
  o.gen.weights.cpos = o.gen.weights.cdvt = o.gen.weights.ldvl = 0.0f;
  const auto some = run(o);
  for (const auto& [name, v] : all) {
    if (name == "cpos" || name == "cdvt" || name == "ldvl") {
      EXPECT_EQ(some.at(name), 0.0) << name;
    } else if (name != "loss") {
      EXPECT_NEAR(some.at(name), v, 1e-6 * std::abs(v)) << name;
    }
  }
}

TEST(Trainer, VulkanStepMatchesCpu) {
  for (int stage : {0, 1, 2}) {  // sem, gen, gen with the WavLM branch
    const bool sem = stage == 0;
    const Data data = stage == 2 ? Data::wavlm : Data::plain;
    Context cpu = Context::cpu(), vk = Context::vulkan();
    model::CasgModel m1 = fixture(data).model, m2 = fixture(data).model;
    auto a = make(sem, cpu, m1, options(), data);
    auto b = make(sem, vk, m2, options(), data);
    for (int i = 0; i < 3; ++i) {
      const double x = a->step()[0].second, y = b->step()[0].second;
      // Step 0 is the same computation; later steps drift apart through Adam's normalised
      // updates of float-rounding-level gradient differences.
      EXPECT_NEAR(x, y, (i == 0 ? 2e-3 : 3e-2) * std::abs(x) + 1e-5)
          << "stage " << stage << " step " << i;
    }
  }
}

// The same gradients on both backends, for every parameter: the SEM with its text term, and the
// generator in both rollouts with the WavLM branch (its inputs reach every stage). This catches a
// temporary freed before the recorded step runs (its memory handed to a later tensor), which a loss
// curve hides.
TEST(Trainer, VulkanGradientsMatchCpu) {
  // sem, gen free-running, gen teacher-forced, the mdn head, the token head, gen free-running
  // with the adversarial term
  for (int mode : {0, 1, 2, 3, 4, 5}) {
    const bool sem = mode == 0, teacher_forcing = mode == 2;
    const Data data = sem ? Data::text : Data::wavlm;
    Context cpu = Context::cpu(), vk = Context::vulkan();
    model::CasgModel m1 = fixture(data).model, m2 = fixture(data).model;
    train::TrainOptions o = options();
    o.gen.teacher_forcing = teacher_forcing;
    if (mode == 3) o.gen.head = "mdn";
    if (mode == 4) o.gen.head = "tokens";
    if (mode == 5) {
      o.window = 32;
      o.gen.weights.adversarial = 0.5f;
    }
    auto a = make(sem, cpu, m1, o, data);
    auto b = make(sem, vk, m2, o, data);
    a->probe(true);
    b->probe(true);
    auto& pa = a->trainable().params().params();
    auto& pb = b->trainable().params().params();
    ASSERT_EQ(pa.size(), pb.size());
    for (size_t i = 0; i < pa.size(); ++i) {
      const std::vector<float> ga = cpu.read(pa[i].grad), gb = vk.read(pb[i].grad);
      double num = 0, den = 0;
      for (size_t k = 0; k < ga.size(); ++k) {
        num += (double(ga[k]) - gb[k]) * (double(ga[k]) - gb[k]);
        den += double(ga[k]) * ga[k];
      }
      EXPECT_LE(std::sqrt(num), 1e-3 * std::sqrt(den) + 1e-7)
          << pa[i].name << " (mode " << mode << ")";
    }
  }
}

// Trained the way it is run: generation's modules (model/audio_encoder, gesture_encoder,
// generator's ar_run with its fused feedback kernel), given the inputs the trainer saw, produce
// what the trainer's free-running forward produced, frame by frame.
TEST(Trainer, FreeRunningForwardEqualsGeneration) {
  Context ctx = Context::cpu();
  model::CasgModel m = fixture().model;
  auto t = make(false, ctx, m, options());
  const train::Trainer::Rollout r = t->probe_rollout();
  const model::ModelConfig& c = m.config;
  const model::PackedModel pm = model::pack_model(ctx, m);
  const int64_t F = c.mel_features(), A = c.audio_dim, S = c.style_dim, Dp = c.pose_dims(),
                Dq = c.prediction_dims();
  const int64_t Tf = int64_t(r.feats.size()) / F, T = Tf - (c.audio_kernel - 1),
                Ts = int64_t(r.style.size()) / Dp;
  ASSERT_EQ(int64_t(r.pred.size()), T * Dq);
  const auto rel = [](const std::vector<float>& a, const std::vector<float>& b) {
    double num = 0, den = 0;
    for (size_t i = 0; i < a.size(); ++i)
      num += (double(a[i]) - b[i]) * (double(a[i]) - b[i]), den += double(b[i]) * b[i];
    return std::sqrt(num / std::max(den, 1e-30));
  };
  Tensor audio = ctx.zeros({1, A, T}), stats = ctx.zeros({1, 2 * S});
  model::audio_low_forward(ctx, pm.audio, ctx.from({1, F, Tf}, r.feats), 0, audio);
  EXPECT_LT(rel(ctx.read(audio), r.audio), 1e-5);
  model::gesture_encoder_forward(ctx, pm.gesture, ctx.from({1, Dp, Ts}, r.style), stats);
  const std::vector<float> st = ctx.read(stats);
  EXPECT_LT(rel(std::vector<float>(st.begin(), st.begin() + S), r.z), 1e-5);
  model::ArSession s = model::ar_begin(ctx, pm.generator, nullptr, c, pm.stats, {float(T)},
                                       ctx.from({1, S}, r.z), ctx.from({1, Dp}, r.seed), T, false);
  model::ar_run(ctx, pm.generator, nullptr, s, ctx.from({1, A, T}, r.audio));
  const std::vector<float> motion = ctx.read(s.buf.motion);  // [T, 1, Dq + 8]
  std::vector<float> generated, trained;
  for (int64_t f = 0; f < T; ++f)
    for (int64_t d = 9; d < Dq; ++d) {  // from the root velocity on; 0-8 hold the integrated root
      generated.push_back(motion[size_t(f * (Dq + 8) + d)]);
      trained.push_back(r.pred[size_t(f * Dq + d)]);
    }
  EXPECT_LT(rel(generated, trained), 1e-4);
  EXPECT_GT(T, 8);
}
