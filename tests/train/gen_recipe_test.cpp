#include <gtest/gtest.h>

#include <cmath>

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

TEST(GenRecipe, NamedRecipesSetTheirSourcesValues) {
  const train::TrainOptions casg = train::gen_options("casg"), zeggs = train::gen_options("zeggs"),
                            paper = train::gen_options("paper");
  for (const train::TrainOptions* o : {&casg, &zeggs, &paper}) EXPECT_FALSE(o->gen.teacher_forcing);
  EXPECT_EQ(casg.gen.teacher_forcing_for, 300);  // the warm-up that measured best
  EXPECT_FALSE(casg.gen.teacher_forced_at(300));
  EXPECT_EQ(casg.gen.distance, train::Distance::l1);
  EXPECT_TRUE(casg.gen.raw_units);
  EXPECT_FALSE(casg.gen.weights.fk_terms());  // measured smoother motion in the budget
  EXPECT_EQ(casg.gen.weights.ldvl, 0.0f);
  EXPECT_FALSE(casg.adam.rectified);
  EXPECT_EQ(zeggs.adam.lr, 1e-4f);
  EXPECT_EQ(zeggs.adam.decay_every, 1000);
  EXPECT_EQ(zeggs.batch, 32);
  EXPECT_EQ(zeggs.window, 128);
  EXPECT_EQ(zeggs.gen.weights.lpos, 15.0f);
  EXPECT_EQ(zeggs.gen.weights.root_rot, 10.0f);
  EXPECT_TRUE(zeggs.adam.rectified);  // its RAdam
  // ZEGGS/train.py's loss_ldvl … loss_cdvt weights.
  const train::GenLossWeights& zw = zeggs.gen.weights;
  EXPECT_EQ(zw.ldvl, 7.0f);
  EXPECT_EQ(zw.ldvt, 8.0f);
  EXPECT_EQ(zw.cpos, 0.1f);
  EXPECT_EQ(zw.crot, 3.0f);
  EXPECT_EQ(zw.cvel, 0.06f);
  EXPECT_EQ(zw.cvrt, 1.25f);
  EXPECT_EQ(zw.cdvl, 0.06f);
  EXPECT_EQ(zw.cdvt, 1.25f);
  EXPECT_FALSE(paper.gen.weights.fk_terms());  // the paper names no kinematic terms
  EXPECT_FALSE(paper.gen.weights.root_terms());
  EXPECT_FALSE(paper.adam.rectified);
  EXPECT_EQ(paper.gen.distance, train::Distance::mse);
  EXPECT_EQ(paper.adam.lr, 1e-5f);
  EXPECT_EQ(paper.batch, 256);
  EXPECT_EQ(paper.gen.kl.at(0), 1.0f);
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
