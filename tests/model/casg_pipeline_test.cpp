// Whole generation: the SEM on and off, batches, backends, quantised weights, streaming.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "model/one_step_error.hpp"
#include "model/pipeline.hpp"
#include "model/quantize.hpp"
#include "tests/model/casg_helpers.hpp"

using namespace casg;
using namespace casg::model;
using casg::test::randn;
using casg::test::run_generate;
using casg::test::Tiny;

TEST(CasgPipeline, SemOnOffAndWeight) {
  Tiny t;
  const auto a = test::sine_audio(1.0, 16000, 3);
  const auto on = run_generate(Context::vulkan(), t.m, {a}, true);
  const auto off = run_generate(Context::vulkan(), t.m, {a}, false);
  const auto on_cpu = run_generate(Context::cpu(), t.m, {a}, true);
  const auto off_cpu = run_generate(Context::cpu(), t.m, {a}, false);
  EXPECT_LT(test::relative_error(on[0].rows, on_cpu[0].rows), 1e-5);
  EXPECT_LT(test::relative_error(off[0].rows, off_cpu[0].rows), 1e-5);
  ASSERT_EQ(on[0].frames, 30);
  // The first window [0, W) is refined when frame W - 1 is done: its root pose (integrated
  // before the refinement) is the same with and without SEM, its other columns are not.
  const int64_t W = t.m.config.sem_window, Dq = t.m.config.prediction_dims();
  double root_diff = 0, rest_diff = 0;
  for (int64_t f = 0; f < W; ++f)
    for (int64_t i = 0; i < Dq; ++i) {
      const double dlt = std::abs(on[0].rows[f * Dq + i] - off[0].rows[f * Dq + i]);
      (i < 9 ? root_diff : rest_diff) = std::max(i < 9 ? root_diff : rest_diff, dlt);
    }
  EXPECT_EQ(root_diff, 0.0);
  EXPECT_GT(rest_diff, 1e-3);
  EXPECT_GT(test::relative_error(on[0].rows, off[0].rows), 1e-4);
  // Weight 0 = off.
  CasgModel m0 = t.m;
  m0.config.sem_weight = 0;
  const auto w0 = run_generate(Context::vulkan(), m0, {a}, true);
  EXPECT_LT(test::relative_error(w0[0].rows, off[0].rows), 1e-6);
  // Refinement, not replacement: the generator is fed its own poses, so the whole root (columns
  // 0..14: pose and velocities) is the same with the SEM on, and the joint columns move by the
  // weight times the crossfaded SEM correction: half the weight, half the change.
  GenerateOptions half;
  half.sem_weight = 0.5f;
  Context ctx = Context::vulkan();
  const auto h = generate(ctx, pack_model(ctx, t.m), {{a, nullptr, "a"}}, half);
  double worst = 0, moved = 0;
  for (int64_t f = 0; f < on[0].frames; ++f)
    for (int64_t i = 0; i < Dq; ++i) {
      const size_t at = size_t(f * Dq + i);
      if (i < 15) {
        EXPECT_EQ(on[0].rows[at], off[0].rows[at]) << "frame " << f << " column " << i;
      }
      const double full = on[0].rows[at] - off[0].rows[at], part = h[0].rows[at] - off[0].rows[at];
      worst = std::max(worst, std::abs(part - 0.5 * full));
      moved = std::max(moved, std::abs(full));
    }
  EXPECT_GT(moved, 1e-3);
  EXPECT_LT(worst, 1e-4 * moved);
}

// Windows every hop frames: their crossfade weights rise from near 0, and where two windows
// cover a frame the weights sum to 1, for even and odd windows.
TEST(CasgPipeline, SemCrossfadeWeightsSumToOneWhereWindowsOverlap) {
  for (int64_t W : {4, 17, 32}) {
    const int64_t hop = W - W / 2, overlap = W - hop;
    EXPECT_LT(sem_crossfade(0, W, hop), 0.3f) << W;
    EXPECT_LT(sem_crossfade(W - 1, W, hop), 0.3f) << W;
    for (int64_t k = hop; k < W; ++k)
      EXPECT_NEAR(sem_crossfade(k, W, hop) + sem_crossfade(k - hop, W, hop), 1.0f, 1e-6)
          << W << " " << k;
    for (int64_t k = overlap; k < hop; ++k)
      EXPECT_EQ(sem_crossfade(k, W, hop), 1.0f) << W << " " << k;
  }
  EXPECT_EQ(sem_crossfade(0, 1, 1), 1.0f);  // one frame, no overlap
}

TEST(CasgPipeline, BatchOfThreeEqualsSingles) {
  Tiny t;
  const motion::Motion style = test::tiny_skeleton(4, 30, 11, 5);
  const std::vector<std::vector<float>> a = {test::sine_audio(1.0, 16000, 1),
                                             test::sine_audio(0.7, 16000, 2),
                                             test::sine_audio(1.3, 16000, 3)};
  for (Context ctx : {Context::vulkan(), Context::cpu()}) {
    const auto batch = run_generate(ctx, t.m, a, true, &style);
    ASSERT_EQ(batch.size(), 3u);
    for (size_t i = 0; i < 3; ++i) {
      const auto single = run_generate(ctx, t.m, {a[i]}, true, &style);
      EXPECT_EQ(batch[i].frames, single[0].frames);
      EXPECT_EQ(batch[i].frames, motion_frame_count(a[i].size(), t.m.config));
      EXPECT_LT(test::relative_error(batch[i].rows, single[0].rows), 1e-5) << "item " << i;
    }
  }
}

TEST(CasgPipeline, VulkanMatchesCpuOver300FramesCasgSmall) {
  const motion::Motion sk = test::tiny_skeleton(75, 40, 4, 5);
  const CasgModel m = init_model(preset_config("casg-small"), sk, 9);
  const auto a = test::sine_audio(10.0, 16000, 5);
  const auto vk = run_generate(Context::vulkan(), m, {a}, true, &sk);
  const auto cpu = run_generate(Context::cpu(), m, {a}, true, &sk);
  ASSERT_EQ(vk[0].frames, 300);
  const double e = test::relative_error(vk[0].rows, cpu[0].rows);
  EXPECT_LT(e, 1e-3);
  std::printf("casg-small, 300 frames: Vulkan vs CPU relative error %.3g\n", e);
}

// Weights stored in f16 or q8 (model/quantize.hpp): the Linear and GRU matrices whose rows are
// multiples of 4, nothing else; both backends see the same dequantised values, so they agree as
// closely as with f32, and the output stays near the f32 model's.
TEST(CasgPipeline, QuantisedWeightsAgreeAcrossBackends) {
  const motion::Motion sk = test::tiny_skeleton(75, 40, 4, 5);
  const CasgModel f32 = init_model(preset_config("casg-small"), sk, 9);
  const auto a = test::sine_audio(3.0, 16000, 5);
  const auto want = run_generate(Context::cpu(), f32, {a}, true, &sk);
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::q8}) {
    CasgModel m = f32;
    const int n = quantize_params(m.params, f);
    int expected = 0;
    for (const auto& [name, p] : f32.params) {
      const bool gemv_weight = name.find(".weight") != std::string::npos && p.shape.size() == 2 &&
                               name.find("proj") == std::string::npos;
      EXPECT_EQ(quantizable(name, p), gemv_weight) << name;
      expected += gemv_weight;
      if (gemv_weight)
        EXPECT_TRUE(m.params.at(name).quantized) << name;
      else
        EXPECT_EQ(m.params.at(name).data, p.data) << name << " changed";
    }
    EXPECT_EQ(n, expected);
    const auto vk = run_generate(Context::vulkan(), m, {a}, true, &sk);
    const auto cpu = run_generate(Context::cpu(), m, {a}, true, &sk);
    ASSERT_EQ(vk[0].frames, cpu[0].frames);
    const double backends = test::relative_error(vk[0].rows, cpu[0].rows),
                 to_f32 = test::relative_error(cpu[0].rows, want[0].rows);
    EXPECT_LT(backends, 1e-3) << weight_format_name(f);
    EXPECT_GT(to_f32, 0.0) << weight_format_name(f) << ": the weights did not change";
    EXPECT_LT(to_f32, f == WeightFormat::f16 ? 1e-2 : 1e-1) << weight_format_name(f);
    std::printf("casg-small %s, %lld frames: Vulkan vs CPU %.3g, against f32 %.3g\n",
                weight_format_name(f), (long long)vk[0].frames, backends, to_f32);
  }
}

// The one-step error (model/one_step_error.hpp): zero for the model against itself, and on each
// backend small for f16 and larger, still small, for q8. The two backends agree on it: the same
// dequantised weights, the same states.
TEST(CasgPipeline, OneStepErrorOfQuantisedWeights) {
  const motion::Motion sk = test::tiny_skeleton(75, 40, 4, 5);
  const CasgModel f32 = init_model(preset_config("casg-small"), sk, 9);
  const auto a = test::sine_audio(2.0, 16000, 5);
  CasgModel f16 = f32, q8 = f32;
  quantize_params(f16.params, WeightFormat::f16);
  quantize_params(q8.params, WeightFormat::q8);
  std::vector<double> means;
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    const PackedModel pf = pack_model(ctx, f32), ph = pack_model(ctx, f16),
                      pq = pack_model(ctx, q8);
    const OneStepError self = one_step_error(ctx, pf, pf, a, 40);
    EXPECT_EQ(self.frames, 40);
    EXPECT_EQ(self.max, 0.0);
    const OneStepError half = one_step_error(ctx, pf, ph, a, 40),
                       q = one_step_error(ctx, pf, pq, a, 40);
    EXPECT_GT(half.mean, 0.0);
    EXPECT_LT(half.max, 1e-3);
    EXPECT_GT(q.mean, half.mean);
    EXPECT_LT(q.max, 1e-2);
    EXPECT_EQ(one_step_error(ctx, pf, pq, a, 1000000).frames, 60);  // the whole clip
    means.push_back(q.mean);
    std::printf("casg-small one-step error on %s: f16 mean %.3g max %.3g, q8 mean %.3g max %.3g\n",
                ctx.is_cpu() ? "cpu" : "vulkan", half.mean, half.max, q.mean, q.max);
  }
  EXPECT_NEAR(means[0], means[1], 0.02 * means[0]);
}

TEST(CasgPipeline, StreamingEqualsOffline) {
  Tiny t;
  const auto a = test::sine_audio(2.3, 16000, 8);
  for (bool sem : {true, false}) {
    Context ctx = Context::vulkan();
    const PackedModel pm = pack_model(ctx, t.m);
    GenerateOptions opt;
    opt.sem = sem;
    const auto offline = generate(ctx, pm, {{a, nullptr, "a"}}, opt);
    StreamGenerator sg(ctx, pm, opt, nullptr);
    std::vector<float> rows;
    int64_t frames = 0;
    for (size_t at = 0; at < a.size(); at += 1234) {
      const size_t n = std::min<size_t>(1234, a.size() - at);
      const auto g = sg.push(a.data() + at, n);
      rows.insert(rows.end(), g.rows.begin(), g.rows.end());
      frames += g.frames;
      if (at > 16000) {
        EXPECT_GT(frames, 0);  // frames come out before the end
      }
    }
    const auto g = sg.finish();
    rows.insert(rows.end(), g.rows.begin(), g.rows.end());
    frames += g.frames;
    ASSERT_EQ(frames, offline[0].frames);
    EXPECT_LT(test::relative_error(rows, offline[0].rows), 1e-5) << "sem " << sem;
  }
}

// PCM in memory takes load_model_audio's steps: resampled to the model's rate by io::resample,
// length checked with the caller's name.
TEST(CasgPipeline, PrepareModelAudioResamplesAndNamesTheInput) {
  const ModelConfig c = preset_config("casg-small");
  io::Audio a{22050, test::sine_audio(1.0, 22050, 1)};
  const io::Audio got = prepare_model_audio(a, c, "pcm");
  const io::Audio want = io::resample(a, c.sample_rate);
  EXPECT_EQ(got.sample_rate, c.sample_rate);
  EXPECT_EQ(got.samples, want.samples);
  try {
    prepare_model_audio(io::Audio{16000, std::vector<float>(100, 0.1f)}, c, "pcm");
    ADD_FAILURE() << "a 100-sample clip was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pcm: the audio is too short"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(prepare_model_audio(io::Audio{16000, {}}, c, "pcm"), Error);
}
