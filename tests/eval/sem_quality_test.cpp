#include "eval/sem_quality.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/error.hpp"
#include "model/sem.hpp"
#include "motion/features.hpp"
#include "tests/model/casg_helpers.hpp"

namespace casg::eval {
namespace {

// A cache of one clip: the encoder-layout poses of `motion`, the last `val` frames validation.
train::Cache one_clip_cache(const model::ModelConfig& c, const motion::Motion& motion,
                            int64_t val) {
  const motion::FeatureClip f = motion::encode_features(motion);
  train::Cache k;
  k.fps = c.fps;
  k.joints = c.joints;
  k.Dp = c.pose_dims();
  train::CacheClip clip;
  clip.frames = f.frames;
  clip.val_from = f.frames - val;
  clip.pose = f.data;
  k.clips.push_back(clip);
  return k;
}

// The codes the SEM chooses for the validation windows of `cache`'s one clip (sem.window frames
// each, one after another, as sem_quality takes them): [window][code].
std::vector<std::vector<int>> validation_codes(const model::CasgModel& m,
                                               const train::Cache& cache) {
  const model::ModelConfig& c = m.config;
  const train::CacheClip& clip = cache.clips[0];
  const int64_t W = c.sem_window, Dp = c.pose_dims(), B = (clip.frames - clip.val_from) / W;
  const std::vector<float>& mean = m.params.at("norm.input.mean").data;
  const std::vector<float>& sd = m.params.at("norm.input.std").data;
  std::vector<float> x(size_t(W * B * Dp));
  for (int64_t b = 0; b < B; ++b)
    for (int64_t t = 0; t < W; ++t)
      for (int64_t d = 0; d < Dp; ++d)
        x[size_t((t * B + b) * Dp + d)] =
            (clip.pose.data()[(clip.val_from + b * W + t) * Dp + d] - mean[size_t(d)]) /
            sd[size_t(d)];
  Context ctx = Context::cpu();
  const model::SemWeights w = model::pack_sem(ctx, m.params, c);
  model::SemScratch s = model::sem_scratch(ctx, w, B);
  Tensor window = ctx.from({W, B, Dp}, x), decoded = ctx.zeros({W, B, Dp});
  model::sem_forward(ctx, w, window, s, decoded);
  ctx.run();
  const std::vector<float> idx = ctx.read(s.indices);
  std::vector<std::vector<int>> codes(size_t(B), std::vector<int>(size_t(s.S)));
  for (int64_t b = 0; b < B; ++b)
    for (int64_t k = 0; k < s.S; ++k)
      codes[size_t(b)][size_t(k)] = int(std::lround(idx[size_t(k * B + b)]));
  return codes;
}

std::vector<int> all_joints(int J) {
  std::vector<int> j(static_cast<size_t>(J));
  for (int i = 0; i < J; ++i) j[size_t(i)] = i;
  return j;
}

TEST(SemQuality, ErrorsAgainstTheMeanPoseAndCodebookUse) {
  const model::ModelConfig c = test::tiny_config();  // 4-frame windows, 8 codes
  const motion::Motion moving = test::tiny_skeleton(c.joints, 64, 3);
  const model::CasgModel m = model::init_model(c, moving, 5);
  const train::Cache cache = one_clip_cache(c, moving, 24);
  SemQuality q[2];
  for (int b = 0; b < 2; ++b) {
    Context ctx = b ? Context::vulkan() : Context::cpu();
    q[b] = sem_quality(ctx, m, cache, true, all_joints(c.joints), 1.0);
  }
  EXPECT_EQ(q[0].windows, 6);  // 24 validation frames, 4 a window
  EXPECT_GT(q[0].error_cm, 0.0);
  EXPECT_GT(q[0].mean_pose_error_cm, 0.0);  // the pose moves inside a window
  EXPECT_GE(q[0].codes_used, 1);
  EXPECT_LE(q[0].codes_used, 6);
  EXPECT_GE(q[0].perplexity, 1.0 - 1e-12);
  EXPECT_LE(q[0].perplexity, double(q[0].codes_used) + 1e-9);
  EXPECT_EQ(q[0].codes, 8);
  EXPECT_NEAR(q[1].error_cm, q[0].error_cm, 1e-3 * q[0].error_cm);  // Vulkan = CPU
  EXPECT_EQ(q[1].codes_used, q[0].codes_used);
  // A motion that stands still: its mean pose is itself, exactly.
  motion::Motion still = moving;
  for (int f = 1; f < still.frames; ++f)
    std::copy_n(still.values.begin(), still.skeleton.channel_count,
                still.values.begin() + f * still.skeleton.channel_count);
  Context cpu = Context::cpu();
  const SemQuality s =
      sem_quality(cpu, m, one_clip_cache(c, still, 24), false, all_joints(c.joints), 1.0);
  EXPECT_EQ(s.windows, 10);  // 40 training frames
  EXPECT_LT(s.mean_pose_error_cm, 1e-4);
  EXPECT_GT(s.error_cm, 1e-3);  // an untrained SEM does not reproduce it
  EXPECT_THROW(sem_quality(cpu, m, one_clip_cache(c, moving, 3), true, all_joints(c.joints), 1.0),
               Error);
}

// Windows with the same words and the same motion choose the same codes: the validation part is
// a 12-frame stretch twice over (windows 0-2 = 3-5), with words A B - A B C (2: none).
TEST(SemQuality, SameWordsSameCodes) {
  const model::ModelConfig c = test::tiny_config();  // 4-frame windows, 2 codes each
  const motion::Motion moving = test::tiny_skeleton(c.joints, 64, 3);
  const model::CasgModel m = model::init_model(c, moving, 5);
  train::Cache cache = one_clip_cache(c, moving, 24);
  train::CacheClip& clip = cache.clips[0];
  const int64_t Dp = cache.Dp, v = clip.val_from;
  ASSERT_EQ(v % 4, 0);
  std::vector<float> pose(clip.pose.begin(), clip.pose.end());
  std::copy_n(pose.begin() + v * Dp, 12 * Dp, pose.begin() + (v + 12) * Dp);
  clip.pose = pose;
  cache.text_dim = 3;
  cache.text_window = cache.text_stride = 4;
  std::vector<float> text(size_t(clip.frames / 4 * 3), 0.0f);
  const std::vector<std::vector<float>> words = {{1, 0, 0}, {0, 1, 0}, {0, 0, 0},
                                                 {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (size_t k = 0; k < words.size(); ++k)
    std::copy_n(words[k].begin(), 3, text.begin() + (v / 4 + int64_t(k)) * 3);
  clip.text = text;
  Context cpu = Context::cpu();
  const SemQuality q = sem_quality(cpu, m, cache, true, all_joints(c.joints), 1.0);
  EXPECT_EQ(q.codes_per_window, 2);
  EXPECT_EQ(q.same_word_pairs, 2);  // (0, 3), (1, 4)
  EXPECT_DOUBLE_EQ(q.same_word_agreement, 1.0);
  EXPECT_EQ(q.other_pairs, 8);  // the other pairs of 0 1 3 4 5
  // The figures from the codes themselves: windows 3-5 repeat 0-2's codes, so the agreement of
  // the eight pairs with different words is that of 0-1 four times (0-1, 0-4, 1-3, 3-4), 0-2
  // twice (0-5, 3-5) and 1-2 twice (1-5, 4-5).
  const std::vector<std::vector<int>> k = validation_codes(m, cache);
  ASSERT_EQ(k.size(), 6u);
  for (int b = 0; b < 3; ++b) ASSERT_EQ(k[size_t(b + 3)], k[size_t(b)]) << b;
  const auto agree = [&](int a, int b) {
    return (double(k[size_t(a)][0] == k[size_t(b)][0]) +
            double(k[size_t(a)][1] == k[size_t(b)][1])) /
           2.0;
  };
  EXPECT_DOUBLE_EQ(q.other_agreement, (4 * agree(0, 1) + 2 * agree(0, 2) + 2 * agree(1, 2)) / 8);
  // Each window has one pair of neighbouring codes: the share of the six that differ.
  double changes = 0;
  for (const std::vector<int>& w : k) changes += double(w[0] != w[1]) / 6.0;
  EXPECT_DOUBLE_EQ(q.code_changes, changes);
  // Perplexity: exp of the entropy of the twelve codes' distribution.
  std::map<int, int> count;
  for (const std::vector<int>& w : k)
    for (int code : w) ++count[code];
  double entropy = 0;
  for (const auto& [code, n] : count) entropy -= n / 12.0 * std::log(n / 12.0);
  EXPECT_EQ(q.codes_used, int(count.size()));
  EXPECT_NEAR(q.perplexity, std::exp(entropy), 1e-12);
  // The untrained SEM's codes vary enough that the figures above are not 0 or 1 by chance.
  EXPECT_GT(count.size(), 1u);
}

}  // namespace
}  // namespace casg::eval
