#include "eval/sem_quality.hpp"

#include <gtest/gtest.h>

#include "core/error.hpp"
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
  EXPECT_GE(q.other_agreement, 0.0);
  EXPECT_LE(q.other_agreement, 1.0);
  EXPECT_GE(q.code_changes, 0.0);
  EXPECT_LE(q.code_changes, 1.0);
}

}  // namespace
}  // namespace casg::eval
