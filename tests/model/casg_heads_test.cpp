// Generation with the sampling heads (config generator.head = "mdn" or "tokens"): their draws
// come from Philox keyed by the seed and the frame, so they are the same on both backends,
// streamed or offline, alone or in a batch; seeds change them, and temperature 0 takes no noise.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "model/config.hpp"
#include "model/pipeline.hpp"
#include "tests/model/casg_helpers.hpp"

using namespace casg;
using namespace casg::model;

namespace {

const std::vector<std::string> kHeads{"mdn", "tokens"};

std::vector<GeneratedMotion> run(Context ctx, const CasgModel& m,
                                 const std::vector<std::vector<float>>& audio, uint64_t seed,
                                 float temperature) {
  const PackedModel pm = pack_model(ctx, m);
  std::vector<GenerateInput> in;
  for (const auto& a : audio) in.push_back({a, nullptr, "test"});
  GenerateOptions opt;
  opt.seed = seed;
  opt.temperature = temperature;
  return generate(ctx, pm, in, opt);
}

}  // namespace

TEST(CasgHeads, ConfigRoundTripsAndOldConfigsAreRegression) {
  const CasgModel m = test::tiny_head_model("mdn", 0.0f);
  EXPECT_EQ(m.params.at("generator.output.weight").shape,
            (std::vector<int64_t>{3 * (1 + 2 * m.config.prediction_dims()), m.config.hidden}));
  const std::string j = config_json(m.config);
  EXPECT_NE(j.find("\"mixtures\": 3"), std::string::npos) << j;
  EXPECT_EQ(config_json(test::tiny_config()).find("mixtures"), std::string::npos);
  ModelConfig bad = m.config;
  bad.head = "gan";
  EXPECT_THROW(bad.validate(), Error);
  bad = m.config;
  bad.mixtures = 0;
  EXPECT_THROW(bad.validate(), Error);
  const CasgModel t = test::tiny_head_model("tokens", 0.0f);
  EXPECT_EQ(t.config.input_dims(), m.config.input_dims() + t.config.sem_latent);
  EXPECT_EQ(t.params.at("generator.code_head.weight").shape,
            (std::vector<int64_t>{t.config.sem_codes, t.config.hidden}));
  const std::filesystem::path file = std::filesystem::temp_directory_path() /
                                     ("casg_heads_" + std::to_string(::getpid()) + ".json");
  save_config(file, t.config);
  EXPECT_EQ(load_config(file).head, "tokens");
  std::filesystem::remove(file);
  bad = t.config;
  bad.sem_enabled = false;
  EXPECT_THROW(bad.validate(), Error);
}

TEST(CasgHeads, VulkanEqualsCpuForASeed) {
  for (const std::string& head : kHeads) {
    const CasgModel m = test::tiny_head_model(head, 0.0f);
    const auto a = test::sine_audio(2.0, 16000, 3);
    for (float temperature : {0.0f, 1.0f}) {
      const auto vk = run(Context::vulkan(), m, {a}, 11, temperature);
      const auto cpu = run(Context::cpu(), m, {a}, 11, temperature);
      ASSERT_EQ(vk[0].frames, cpu[0].frames);
      // Box–Muller's log and cos differ in the last bits between the backends; the loop feeds
      // them back, so the bound is the float loop's, not bitwise.
      EXPECT_LT(test::relative_error(vk[0].rows, cpu[0].rows), 1e-3)
          << head << " T " << temperature;
    }
  }
}

TEST(CasgHeads, SeedsChangeTheMotionAndTemperatureZeroTakesNoNoise) {
  for (const std::string& head : kHeads) {
    const CasgModel m = test::tiny_head_model(head, 0.0f);
    const auto a = test::sine_audio(1.5, 16000, 4);
    Context ctx = Context::cpu();
    const auto s1 = run(ctx, m, {a}, 1, 1.0f), s1b = run(ctx, m, {a}, 1, 1.0f),
               s2 = run(ctx, m, {a}, 2, 1.0f);
    EXPECT_EQ(s1[0].rows, s1b[0].rows);
    EXPECT_GT(test::relative_error(s1[0].rows, s2[0].rows), 1e-4) << head;
    const auto z1 = run(ctx, m, {a}, 1, 0.0f), z2 = run(ctx, m, {a}, 2, 0.0f);
    EXPECT_EQ(z1[0].rows, z2[0].rows) << head;
    for (float v : s1[0].rows) ASSERT_TRUE(std::isfinite(v));
  }
}

TEST(CasgHeads, BatchEqualsEachAlone) {
  for (const std::string& head : kHeads) {
    const CasgModel m = test::tiny_head_model(head, 0.0f);
    const std::vector<std::vector<float>> a = {test::sine_audio(1.0, 16000, 1),
                                               test::sine_audio(0.7, 16000, 2),
                                               test::sine_audio(1.3, 16000, 3)};
    for (Context ctx : {Context::vulkan(), Context::cpu()}) {
      const auto batch = run(ctx, m, a, 9, 1.0f);
      for (size_t i = 0; i < a.size(); ++i) {
        const auto single = run(ctx, m, {a[i]}, 9, 1.0f);
        ASSERT_EQ(batch[i].frames, single[0].frames);
        EXPECT_LT(test::relative_error(batch[i].rows, single[0].rows), 1e-5)
            << head << " item " << i;
      }
    }
  }
}

TEST(CasgHeads, StreamingEqualsOffline) {
  for (const std::string& head : kHeads) {
    const CasgModel m = test::tiny_head_model(head, 0.0f);
    const auto a = test::sine_audio(2.3, 16000, 8);
    Context ctx = Context::vulkan();
    const PackedModel pm = pack_model(ctx, m);
    GenerateOptions opt;
    opt.seed = 4;
    opt.temperature = 1.0f;
    const auto offline = generate(ctx, pm, {{a, nullptr, "a"}}, opt);
    StreamGenerator sg(ctx, pm, opt, nullptr);
    std::vector<float> rows;
    for (size_t at = 0; at < a.size(); at += 1234) {
      const auto g = sg.push(a.data() + at, std::min<size_t>(1234, a.size() - at));
      rows.insert(rows.end(), g.rows.begin(), g.rows.end());
    }
    const auto g = sg.finish();
    rows.insert(rows.end(), g.rows.begin(), g.rows.end());
    ASSERT_EQ(rows.size(), offline[0].rows.size());
    EXPECT_LT(test::relative_error(rows, offline[0].rows), 1e-5) << head;
  }
}
