#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "core/error.hpp"
#include "train/cache.hpp"
#include "train/trainer.hpp"

using namespace casg;

// ZeroEGGS' generalized logistic (modules.py: center 7500, B 0.005, capped at 0.2 on a mean over
// 64 dims), here on a sum over dims: / 64.
TEST(GenRecipe, KlAnnealIsZeroEggsLogisticCapped) {
  const train::KlSchedule zeggs = train::gen_options("zeggs").gen.kl;
  for (int64_t it : {0, 1000, 5000, 7000, 7223, 7500, 20000}) {
    const double logistic = 1.0 / (1.0 + std::exp(-0.005 * (double(it) - 7500.0)));
    EXPECT_NEAR(zeggs.at(it), std::min(0.2, logistic) / 64.0, 1e-9) << it;
  }
  EXPECT_NEAR(zeggs.at(0), 5.2e-17 / 64, 1e-18);
  train::KlSchedule fixed;
  fixed.cap = 0.01f;
  EXPECT_EQ(fixed.at(0), 0.01f);
  EXPECT_EQ(fixed.at(100000), 0.01f);
}

namespace {

// Every loss weight of the recipe, by its log name.
using Weight = float train::GenLossWeights::*;
const std::pair<const char*, Weight> kWeights[] = {
    {"root_vel", &train::GenLossWeights::root_vel}, {"root_vrt", &train::GenLossWeights::root_vrt},
    {"lpos", &train::GenLossWeights::lpos},         {"lrot", &train::GenLossWeights::lrot},
    {"lvel", &train::GenLossWeights::lvel},         {"lvrt", &train::GenLossWeights::lvrt},
    {"root_pos", &train::GenLossWeights::root_pos}, {"root_rot", &train::GenLossWeights::root_rot},
    {"accel", &train::GenLossWeights::accel},       {"ldvl", &train::GenLossWeights::ldvl},
    {"ldvt", &train::GenLossWeights::ldvt},         {"cpos", &train::GenLossWeights::cpos},
    {"crot", &train::GenLossWeights::crot},         {"cvel", &train::GenLossWeights::cvel},
    {"cvrt", &train::GenLossWeights::cvrt},         {"cdvl", &train::GenLossWeights::cdvl},
    {"cdvt", &train::GenLossWeights::cdvt}};

// The frame terms on the prediction's own feature groups (ZeroEGGS' loss_root_vel … loss_lvrt).
bool frame_term(const std::string& name) {
  for (const char* n : {"root_vel", "root_vrt", "lpos", "lrot", "lvel", "lvrt"})
    if (name == n) return true;
  return false;
}

}  // namespace

// Each recipe's KL weight never falls, and reaches its cap: an annealed one (casg, zeggs) from a
// small fraction of it, where the logistic top / (1 + e^(−rate (it − center))) meets the cap,
// i.e. at center − ln(top / cap − 1) / rate; the paper's from the first iteration.
TEST(GenRecipe, KlWeightRisesToItsCapAndStays) {
  for (const char* recipe : {"casg", "zeggs", "paper"}) {
    const train::KlSchedule kl = train::gen_options(recipe).gen.kl;
    float last = kl.at(0);
    for (int64_t it = 1; it <= 40000; it += 7) {
      ASSERT_GE(kl.at(it), last) << recipe << " " << it;
      last = kl.at(it);
    }
    EXPECT_EQ(kl.at(1000000), kl.cap) << recipe;
    if (kl.rate == 0.0f) {
      EXPECT_EQ(kl.at(0), kl.cap) << recipe;
      continue;
    }
    EXPECT_LT(kl.at(0), 0.1 * kl.cap) << recipe;
    ASSERT_LT(kl.cap, kl.top) << recipe;
    const double meets = kl.center - std::log(kl.top / kl.cap - 1.0) / kl.rate;
    EXPECT_LT(kl.at(int64_t(std::floor(meets))), kl.cap) << recipe;
    EXPECT_EQ(kl.at(int64_t(std::ceil(meets))), kl.cap) << recipe;
  }
}

// casg: ZeroEGGS' rollout and frame terms with nothing else, free-running after a
// teacher-forced warm-up, plain Adam.
TEST(GenRecipe, CasgIsZeroEggsFrameTermsAfterAWarmUp) {
  const train::TrainOptions casg = train::gen_options("casg"), zeggs = train::gen_options("zeggs");
  for (const auto& [name, w] : kWeights) {
    if (frame_term(name))
      EXPECT_EQ(casg.gen.weights.*w, zeggs.gen.weights.*w) << name;
    else
      EXPECT_EQ(casg.gen.weights.*w, 0.0f) << name;
  }
  EXPECT_EQ(casg.gen.distance, zeggs.gen.distance);
  EXPECT_EQ(casg.gen.raw_units, zeggs.gen.raw_units);
  EXPECT_FALSE(casg.adam.rectified);
  ASSERT_GT(casg.gen.teacher_forcing_for, 0);
  EXPECT_TRUE(casg.gen.teacher_forced_at(0));
  EXPECT_TRUE(casg.gen.teacher_forced_at(casg.gen.teacher_forcing_for - 1));
  EXPECT_FALSE(casg.gen.teacher_forced_at(casg.gen.teacher_forcing_for));
  train::GenRecipe forced = casg.gen;  // --teacher-forcing: every iteration
  forced.teacher_forcing = true;
  EXPECT_TRUE(forced.teacher_forced_at(1000000));
}

// zeggs: ZEGGS/train.py at 4992d9a, free-running from the start, with RAdam, every term there at
// its weight there (loss_root_vel … loss_cdvt) and not the paper's acceleration term; 256 frames
// at its 60 fps are 128 at our 30.
TEST(GenRecipe, ZeggsIsZeroEggsTrainPy) {
  const train::TrainOptions zeggs = train::gen_options("zeggs");
  const std::map<std::string, float> train_py = {
      {"root_vel", 0.1f}, {"root_vrt", 5.0f}, {"lpos", 15.0f},    {"lrot", 15.0f},
      {"lvel", 10.0f},    {"lvrt", 7.0f},     {"root_pos", 0.1f}, {"root_rot", 10.0f},
      {"ldvl", 7.0f},     {"ldvt", 8.0f},     {"cpos", 0.1f},     {"crot", 3.0f},
      {"cvel", 0.06f},    {"cvrt", 1.25f},    {"cdvl", 0.06f},    {"cdvt", 1.25f}};
  for (const auto& [name, w] : kWeights) {
    const auto it = train_py.find(name);
    EXPECT_EQ(zeggs.gen.weights.*w, it == train_py.end() ? 0.0f : it->second) << name;
  }
  EXPECT_FALSE(zeggs.gen.teacher_forced_at(0));
  EXPECT_EQ(zeggs.gen.distance, train::Distance::l1);
  EXPECT_TRUE(zeggs.adam.rectified);
  EXPECT_EQ(zeggs.adam.lr, 1e-4f);
  EXPECT_EQ(zeggs.batch, 32);
  EXPECT_EQ(zeggs.window, 128);
}

// paper: CASG §4's MSE of positions, rotations and their velocities plus MAE of accelerations,
// each at 1 (it names no λ), no other term; a constant KL weight; Adam at lr 1e-5, batch 256.
TEST(GenRecipe, PaperIsCasgSection4) {
  const train::TrainOptions paper = train::gen_options("paper");
  for (const auto& [name, w] : kWeights)
    EXPECT_EQ(paper.gen.weights.*w, frame_term(name) || std::string(name) == "accel" ? 1.0f : 0.0f)
        << name;
  EXPECT_EQ(paper.gen.distance, train::Distance::mse);
  EXPECT_FALSE(paper.gen.teacher_forced_at(0));
  EXPECT_FALSE(paper.adam.rectified);
  EXPECT_EQ(paper.adam.lr, 1e-5f);
  EXPECT_EQ(paper.batch, 256);
  EXPECT_EQ(paper.gen.kl.at(0), 1.0f);
  EXPECT_EQ(paper.gen.kl.at(1000000), 1.0f);
}

TEST(GenRecipe, UnknownRecipeIsNamed) {
  try {
    train::gen_options("fancy");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown --recipe 'fancy'"), std::string::npos)
        << e.what();
  }
}

// The audio statistics: per-feature means and one std pooled around them, training frames only.
TEST(GenRecipe, AudioStatisticsUseTheTrainingFramesOnly) {
  train::Cache c;
  c.F = 2;
  train::CacheClip a;
  a.frames = 4;
  a.val_from = 3;  // frame 3 is validation: ignored
  a.audio = std::vector<float>{1, 10, 3, 10, 5, 16, 100, 100};
  c.clips.push_back(a);
  const motion::NormStats s = train::audio_statistics(c);
  ASSERT_EQ(s.mean.size(), 2u);
  EXPECT_FLOAT_EQ(s.mean[0], 3.0f);
  EXPECT_FLOAT_EQ(s.mean[1], 12.0f);
  // deviations: (-2, 0, 2) and (-2, -2, 4): (4 + 0 + 4 + 4 + 4 + 16) / 6 = 32 / 6
  EXPECT_NEAR(s.std[0], std::sqrt(32.0 / 6.0), 1e-5);
  EXPECT_EQ(s.std[0], s.std[1]);
  c.clips[0].val_from = 0;
  EXPECT_THROW(train::audio_statistics(c), Error);
}
