// CLIP text tower against tools/make_clip_fixture.py (a float64 torch reference of the published
// architecture) on both backends and both weight formats; config variants and load errors.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../kernels/harness.hpp"
#include "model/clip_text.hpp"
#include "model_test_util.hpp"

using namespace casg;
using casg::test::TempDir;

namespace {

const std::filesystem::path kClip = casg::test::kModelData + "clip";

nlohmann::json expected() {
  std::ifstream in(kClip / "expected.json");
  return nlohmann::json::parse(in);
}

std::vector<float> floats(const nlohmann::json& j) {
  std::vector<float> v;
  for (double d : j.get<std::vector<double>>()) v.push_back(float(d));
  return v;
}

std::vector<int32_t> ints(const nlohmann::json& j) { return j.get<std::vector<int32_t>>(); }

class ClipText : public ::testing::TestWithParam<Backend> {
 protected:
  Context ctx = GetParam() == Backend::cpu ? Context::cpu() : Context::vulkan();
};

TEST_P(ClipText, MatchesReferenceOnBothIdSequences) {
  const auto e = expected();
  const auto m = model::ClipTextModel::load(ctx, kClip);  // model.safetensors
  EXPECT_EQ(m.config().width, 32);
  EXPECT_EQ(m.config().projection_dim, 24);
  EXPECT_TRUE(m.has_projection());
  EXPECT_EQ(m.pool_index(ints(e["ids"])), 0);
  EXPECT_EQ(m.pool_index(ints(e["ids2"])), 5);
  test::expect_close(m.embed(ctx, ints(e["ids"]), false), floats(e["embedding"]), 1e-4, "ids");
  test::expect_close(m.embed(ctx, ints(e["ids2"]), false), floats(e["embedding2"]), 1e-4, "ids2");
}

TEST_P(ClipText, TorchCheckpointLoadsIdentically) {
  TempDir dir("clip_pt_" + std::to_string(int(GetParam())));
  test::copy_model(kClip, dir.path(), "pytorch_model.bin");
  const auto ids = ints(expected()["ids2"]);
  const auto a = model::ClipTextModel::load(ctx, kClip).embed(ctx, ids, false);
  const auto b = model::ClipTextModel::load(ctx, dir.path()).embed(ctx, ids, false);
  EXPECT_EQ(a, b);
}

TEST_P(ClipText, NormalizedEmbeddingHasUnitNorm) {
  const auto e = expected();
  const auto m = model::ClipTextModel::load(ctx, kClip);
  const auto v = m.embed(ctx, ints(e["ids"]), true);
  double s = 0;
  for (float x : v) s += double(x) * x;
  EXPECT_NEAR(std::sqrt(s), 1.0, 1e-5);
  auto want = floats(e["embedding"]);
  double n = 0;
  for (float x : want) n += double(x) * x;
  for (float& x : want) x = float(x / std::sqrt(n));
  test::expect_close(v, want, 1e-4, "normalized");
}

INSTANTIATE_TEST_SUITE_P(Backends, ClipText, ::testing::Values(Backend::cpu, Backend::vulkan),
                         [](const auto& i) { return i.param == Backend::cpu ? "cpu" : "vulkan"; });

TEST(ClipTextConfig, FullClipConfigWithTextConfig) {
  TempDir dir("clip_full");
  auto cfg = nlohmann::json::parse(std::ifstream(kClip / "config.json"));
  const int64_t proj = cfg["projection_dim"];
  cfg.erase("projection_dim");
  nlohmann::json full = {{"architectures", {"CLIPModel"}},
                         {"projection_dim", proj},
                         {"text_config", cfg},
                         {"vision_config", {{"hidden_size", 768}}}};
  std::ofstream(dir.path() / "config.json") << full.dump();
  std::filesystem::copy_file(kClip / "model.safetensors", dir.path() / "model.safetensors");
  Context ctx = Context::cpu();
  const auto m = model::ClipTextModel::load(ctx, dir.path());
  EXPECT_EQ(m.config().projection_dim, proj);
  EXPECT_EQ(m.config().layers, 2);
  const auto e = expected();
  test::expect_close(m.embed(ctx, ints(e["ids"]), false), floats(e["embedding"]), 1e-4, "full");
}

TEST(ClipTextErrors, ConfigValuesOutOfRangeAreNamedBeforeAnythingIsRead) {
  TempDir dir("clip_ranges");
  const auto good = nlohmann::json::parse(std::ifstream(kClip / "config.json"));
  const std::vector<std::pair<nlohmann::json, std::string>> cases = {
      {{{"num_hidden_layers", 1000000}}, "'num_hidden_layers' is 1000000, must be 1-256"},
      {{{"vocab_size", int64_t(1) << 40}}, "'vocab_size' is 1099511627776, must be 1-16777216"},
      {{{"hidden_size", 0}}, "'hidden_size' is 0, must be 1-65536"},
      {{{"max_position_embeddings", -77}}, "'max_position_embeddings' is -77, must be 1-65536"},
      {{{"layer_norm_eps", 1e308}}, "'layer_norm_eps' is 1e+308, must be 1e-12-0.1"},
      {{{"eos_token_id", 500}}, "'eos_token_id' is 500, must be 0-499"},
      {{{"intermediate_size", 256.9}}, "'intermediate_size' must be an integer"},
      {{{"num_attention_heads", 5}}, "'num_attention_heads' does not divide hidden_size"},
  };
  for (const auto& [change, want] : cases) {
    auto cfg = good;
    cfg.update(change);
    std::ofstream(dir.path() / "config.json") << cfg.dump();
    const std::string err =
        test::error_of([&] { model::read_clip_text_config(dir.path() / "config.json"); });
    EXPECT_NE(err.find("config.json: " + want), std::string::npos) << err;
  }
}

TEST(ClipTextErrors, MissingTensorIsNamedWithTheFile) {
  TempDir dir("clip_missing");
  test::copy_model(kClip, dir.path(), "config.json");
  test::rewrite_weights(kClip / "model.safetensors", dir.path() / "model.safetensors",
                        "text_model.encoder.layers.1.mlp.fc2.bias");
  Context ctx = Context::cpu();
  const std::string err = test::error_of([&] { model::ClipTextModel::load(ctx, dir.path()); });
  EXPECT_NE(err.find("model.safetensors"), std::string::npos) << err;
  EXPECT_NE(err.find("text_model.encoder.layers.1.mlp.fc2.bias"), std::string::npos) << err;
}

TEST(ClipTextErrors, WrongShapeIsNamedWithTheFile) {
  TempDir dir("clip_shape");
  test::copy_model(kClip, dir.path(), "config.json");
  test::rewrite_weights(kClip / "model.safetensors", dir.path() / "model.safetensors", "",
                        "text_model.encoder.layers.0.mlp.fc1.weight");
  Context ctx = Context::cpu();
  const std::string err = test::error_of([&] { model::ClipTextModel::load(ctx, dir.path()); });
  EXPECT_NE(err.find("model.safetensors"), std::string::npos) << err;
  EXPECT_NE(err.find("text_model.encoder.layers.0.mlp.fc1.weight"), std::string::npos) << err;
  EXPECT_NE(err.find("[65, 32]"), std::string::npos) << err;
}

TEST(ClipTextErrors, BadIdsAndMissingWeights) {
  Context ctx = Context::cpu();
  const auto m = model::ClipTextModel::load(ctx, kClip);
  EXPECT_NE(test::error_of([&] {
              m.embed(ctx, {1, 500}, false);
            }).find("token id 500"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] {
              m.embed(ctx, std::vector<int32_t>(17, 1), false);
            }).find("17 token ids"),
            std::string::npos);
  TempDir dir("clip_noweights");
  test::copy_model(kClip, dir.path(), "config.json");
  EXPECT_NE(test::error_of([&] {
              model::ClipTextModel::load(ctx, dir.path());
            }).find("no model.safetensors or pytorch_model.bin"),
            std::string::npos);
}

}  // namespace
