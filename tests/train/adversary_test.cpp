// The adversarial term's training (train/adversary) through the stage-2 trainer: its terms
// logged and its generator term in the total, both backends' discriminator steps alike, the
// discriminator written into the model folder's training state (not into the model's tensors)
// and a later run of that model starting from it, and the window it needs.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>

#include "core/error.hpp"
#include "model/casg_model.hpp"
#include "tests/train/synthetic_data.hpp"
#include "train/adversary.hpp"
#include "train/checkpoint.hpp"
#include "train/prepare.hpp"
#include "train/setup.hpp"
#include "train/trainer.hpp"

namespace fs = std::filesystem;
using namespace casg;

namespace {

struct Fixture {
  fs::path dir;
  train::Cache cache;
  model::CasgModel model;
};

// The synthetic dataset's cache and a tiny model for it, once per process.
Fixture& fixture() {
  static Fixture x = [] {
    Fixture f;
    f.dir = fs::temp_directory_path() / ("casg_adversary_test_" + std::to_string(::getpid()));
    fs::remove_all(f.dir);
    train_fixture::write_synthetic_dataset(f.dir / "data");
    train::PrepareOptions o;
    o.data = f.dir / "data";
    o.out = f.dir / "cache";
    o.val_seconds = 0.8;
    o.verbose = false;
    train::prepare_cache(o, train_fixture::tiny_config());
    f.cache = train::load_cache(f.dir / "cache");
    f.model = train::init_model_for_cache(f.cache, train_fixture::tiny_config(), false, 3);
    return f;
  }();
  return x;
}

struct Cleanup {
  ~Cleanup() {
    std::error_code ec;
    fs::remove_all(fixture().dir, ec);
  }
};

train::TrainOptions options(float adversarial) {
  train::TrainOptions o;
  o.batch = 4;
  o.window = 32;  // the discriminator's patch is 29 frames
  o.seed = 5;
  o.adam.lr = 3e-3f;
  o.adam.clip_norm = 1.0f;
  o.gen.weights.adversarial = adversarial;
  return o;
}

std::map<std::string, double> by_name(const train::Terms& t) {
  std::map<std::string, double> m;
  for (const auto& [k, v] : t) m[k] = v;
  return m;
}

TEST(Adversary, LogsItsTermsAndAddsTheGeneratorsToTheTotal) {
  static Cleanup cleanup;
  Context ctx = Context::cpu();
  model::CasgModel m0 = fixture().model, m1 = fixture().model;
  const auto off =
      by_name(train::make_gen_trainer(ctx, m0, fixture().cache, options(0))->probe(false));
  const auto on =
      by_name(train::make_gen_trainer(ctx, m1, fixture().cache, options(0.5f))->probe(false));
  EXPECT_EQ(off.count("adv_d"), 0u);
  EXPECT_EQ(off.count("adv_g"), 0u);
  ASSERT_EQ(on.count("adv_g"), 1u);
  ASSERT_EQ(on.count("adv_d"), 1u);
  EXPECT_GT(on.at("adv_g"), 0.0);
  EXPECT_EQ(on.at("adv_d"), 0.0);  // a probe does not train the discriminator
  EXPECT_NEAR(on.at("loss"), off.at("loss") + on.at("adv_g"), 1e-5 * on.at("loss"));
  for (const auto& [name, v] : off)
    if (name != "loss") {
      EXPECT_EQ(on.at(name), v) << name;
    }
}

// The discriminator's steps on Vulkan follow the CPU's: the same terms, step after step.
TEST(Adversary, VulkanStepsMatchCpu) {
  static Cleanup cleanup;
  Context cpu = Context::cpu(), vk = Context::vulkan();
  model::CasgModel m1 = fixture().model, m2 = fixture().model;
  auto a = train::make_gen_trainer(cpu, m1, fixture().cache, options(0.5f));
  auto b = train::make_gen_trainer(vk, m2, fixture().cache, options(0.5f));
  for (int i = 0; i < 3; ++i) {
    const auto x = by_name(a->step()), y = by_name(b->step());
    for (const char* k : {"adv_d", "adv_g", "loss"}) {
      EXPECT_GT(x.at(k), 0.0) << k;
      EXPECT_NEAR(x.at(k), y.at(k), (i == 0 ? 2e-3 : 3e-2) * x.at(k)) << k << " step " << i;
    }
  }
}

TEST(Adversary, WritesTheDiscriminatorBesideTheModelAndStartsFromIt) {
  static Cleanup cleanup;
  Context ctx = Context::cpu();
  model::CasgModel m = fixture().model;
  m.dir = fixture().dir / "model";
  auto t = train::make_gen_trainer(ctx, m, fixture().cache, options(0.5f));
  for (int i = 0; i < 3; ++i) t->step();
  t->write_back(m);
  const fs::path file = train::discriminator_state_path(m.dir);
  ASSERT_TRUE(fs::exists(file));
  const train::Checkpoint c = train::load_checkpoint(file);
  EXPECT_EQ(c.state.value("module", ""), "discriminator");
  EXPECT_EQ(c.tensors.count("discriminator.conv0.weight"), 1u);
  EXPECT_EQ(c.tensors.count("adversary.adam.step"), 1u);
  for (const auto& [name, p] : m.params) EXPECT_NE(name.rfind("discriminator", 0), 0u) << name;
  // A later run of this model starts from that discriminator and its Adam, not a fresh one.
  model::CasgModel again = m, fresh = m;
  fresh.dir.clear();
  const auto d = [&](model::CasgModel& model) {
    return train::make_gen_trainer(ctx, model, fixture().cache, options(0.5f))
        ->save_state()
        .tensors.at("discriminator.conv0.weight")
        .data;
  };
  EXPECT_EQ(d(again), c.tensors.at("discriminator.conv0.weight").data);
  EXPECT_NE(d(fresh), c.tensors.at("discriminator.conv0.weight").data);
}

TEST(Adversary, NeedsWindowsAsLongAsItsPatch) {
  static Cleanup cleanup;
  Context ctx = Context::cpu();
  model::CasgModel m = fixture().model;
  train::TrainOptions o = options(0.5f);
  o.window = 16;
  try {
    train::make_gen_trainer(ctx, m, fixture().cache, o);
    ADD_FAILURE() << "trained on windows shorter than the patch";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("at least 29 frames"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--window 16"), std::string::npos) << e.what();
  }
}

}  // namespace
