// WavLM against tools/make_wavlm_fixture.py (transformers' own WavLMModel in float64) for both
// variants on both backends and both weight formats; windowed long audio against the single
// pass; load errors.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "../kernels/harness.hpp"
#include "io/npy.hpp"
#include "model/wavlm.hpp"
#include "model_test_util.hpp"

using namespace casg;
using casg::test::TempDir;

namespace {

std::filesystem::path variant_dir(const std::string& v) { return casg::test::kModelData + v; }

std::vector<float> layer_of(const io::NpyArray& a, int64_t layer) {
  const int64_t n = a.shape[1] * a.shape[2];
  return std::vector<float>(a.data.begin() + layer * n, a.data.begin() + (layer + 1) * n);
}

struct Case {
  std::string variant;
  Backend backend;
};

class WavLM : public ::testing::TestWithParam<Case> {
 protected:
  Context ctx = GetParam().backend == Backend::cpu ? Context::cpu() : Context::vulkan();
  std::filesystem::path dir = variant_dir(GetParam().variant);
  std::vector<float> input = io::read_npy(dir / "input.npy").data;
};

TEST_P(WavLM, EveryHiddenStateMatchesReference) {
  const io::NpyArray want = io::read_npy(dir / "hidden_states.npy");
  const auto m = model::WavLMModel::load(ctx, dir);
  EXPECT_EQ(m.config().stable_layer_norm, GetParam().variant == "wavlm_large");
  EXPECT_EQ(m.config().normalize_input, GetParam().variant == "wavlm_large");
  ASSERT_EQ(m.config().frames(int64_t(input.size())), want.shape[1]);
  const model::WavLMOutput out = m.forward(ctx, input);
  ASSERT_EQ(int64_t(out.hidden_states.size()), want.shape[0]);
  for (int64_t l = 0; l < want.shape[0]; ++l) {
    EXPECT_EQ(out.hidden_states[size_t(l)].shape(), (Shape{want.shape[1], want.shape[2]}));
    test::expect_close(ctx.read(out.hidden_states[size_t(l)]), layer_of(want, l), 1e-4,
                       "hidden state " + std::to_string(l));
  }
}

TEST_P(WavLM, TorchCheckpointLoadsIdentically) {
  TempDir pt("wavlm_pt_" + GetParam().variant + std::to_string(int(GetParam().backend)));
  test::copy_model(dir, pt.path(), "pytorch_model.bin");
  const auto a = model::WavLMModel::load(ctx, dir).features(ctx, input, {});
  const auto b = model::WavLMModel::load(ctx, pt.path()).features(ctx, input, {});
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a, b);
}

TEST_P(WavLM, WindowedLongAudioFollowsTheSinglePass) {
  const auto m = model::WavLMModel::load(ctx, dir);
  const int64_t E = m.config().hidden, N = m.config().frames(int64_t(input.size()));
  const auto single = m.features(ctx, input, {0, 2});
  // A window covering everything is the single pass itself.
  EXPECT_EQ(m.features(ctx, input, {0, 2}, {1.0, 0.0}), single);
  // 40-frame windows (800 samples) with 20 frames of context each side: 3 windows over 99.
  const model::WavLMWindowing small{0.05, 0.025};
  const auto win = m.features(ctx, input, {0, 2}, small);
  ASSERT_EQ(win.size(), 2u);
  ASSERT_EQ(int64_t(win[0].size()), N * E);
  // Overlap that reaches the whole signal: every window sees all of it, so stitching alone
  // decides the result.
  test::expect_close(m.features(ctx, input, {0, 2}, {0.05, 0.2})[1], single[1], 1e-5,
                     "windows with full context");
  if (m.config().layer_norm_conv) {
    // No GroupNorm: conv features, projection and the positional conv (8 frames each side <
    // 20 of overlap) are local, so the encoder input is exact under windowing.
    test::expect_close(win[0], single[0], 1e-5, "hidden state 0, windowed");
  }
  // Attention sees only the window: close to, not equal to, the single pass. A misplaced
  // window would be uncorrelated (relative error ~1.4).
  const double err = test::relative_error(win[1], single[1]);
  RecordProperty("windowed_relative_error", std::to_string(err));
  std::printf("windowed vs single pass, last hidden state: relative error %.4f\n", err);
  EXPECT_LT(err, 0.35) << "last hidden state, windowed";
  EXPECT_GT(err, 0.0) << "windows should differ from the single pass somewhere";
}

INSTANTIATE_TEST_SUITE_P(
    Variants, WavLM,
    ::testing::Values(Case{"wavlm_base", Backend::cpu}, Case{"wavlm_base", Backend::vulkan},
                      Case{"wavlm_large", Backend::cpu}, Case{"wavlm_large", Backend::vulkan}),
    [](const auto& i) {
      return i.param.variant + (i.param.backend == Backend::cpu ? "_cpu" : "_vulkan");
    });

// microsoft/wavlm-large asks for normalised input in its preprocessor_config.json; without that
// file the samples go in as given, as transformers' WavLMModel takes them.
TEST(WavLMInput, WithoutPreprocessorConfigTheSamplesGoInAsGiven) {
  const auto dir = variant_dir("wavlm_large");
  const std::vector<float> input = io::read_npy(dir / "input.npy").data;
  const io::NpyArray want = io::read_npy(dir / "hidden_states_unnormalized.npy");
  TempDir raw("wavlm_raw");
  test::copy_model(dir, raw.path(), "model.safetensors");
  std::filesystem::remove(raw.path() / "preprocessor_config.json");
  for (Backend b : {Backend::cpu, Backend::vulkan}) {
    Context ctx = b == Backend::cpu ? Context::cpu() : Context::vulkan();
    const auto m = model::WavLMModel::load(ctx, raw.path());
    EXPECT_FALSE(m.config().normalize_input);
    const model::WavLMOutput out = m.forward(ctx, input);
    for (int64_t l = 0; l < want.shape[0]; ++l)
      test::expect_close(ctx.read(out.hidden_states[size_t(l)]), layer_of(want, l), 1e-4,
                         "hidden state " + std::to_string(l) + ", unnormalised");
  }
}

TEST(WavLMBuckets, MatchTorch) {
  // HF WavLMAttention._relative_positions_bucket's values (torch, float32 log).
  const std::vector<int64_t> rel = {0,   1,    -1,  79,  80,  -80,   81,
                                    100, -100, 250, 799, 800, -5000, 5000};
  const std::vector<int64_t> b320 = {0,   161, 1,   239, 240, 80,  240,
                                     247, 87,  279, 319, 319, 159, 319};
  const std::vector<int64_t> b64 = {0, 33, 1, 63, 63, 31, 63, 63, 31, 63, 63, 63, 31, 63};
  for (size_t i = 0; i < rel.size(); ++i) {
    EXPECT_EQ(model::wavlm_bucket(rel[i], 320, 800), b320[i]) << rel[i];
    EXPECT_EQ(model::wavlm_bucket(rel[i], 64, 48), b64[i]) << rel[i];
  }
}

TEST(WavLMConfig, PublishedDefaults) {
  const model::WavLMConfig c;
  EXPECT_EQ(c.total_stride(), 320);
  EXPECT_EQ(c.receptive_field(), 400);
  EXPECT_EQ(c.frames(16000), 49);  // HF: 1 s of 16 kHz audio -> 49 frames
  EXPECT_EQ(c.frames(399), 0);
}

TEST(WavLMErrors, MissingAndMisshapenTensorsNameFileAndTensor) {
  Context ctx = Context::cpu();
  const auto src = variant_dir("wavlm_base");
  {
    TempDir dir("wavlm_missing");
    test::copy_model(src, dir.path(), "config.json");
    test::rewrite_weights(src / "model.safetensors", dir.path() / "model.safetensors",
                          "encoder.pos_conv_embed.conv.weight_g");
    const std::string err = test::error_of([&] { model::WavLMModel::load(ctx, dir.path()); });
    EXPECT_NE(err.find("model.safetensors"), std::string::npos) << err;
    EXPECT_NE(err.find("encoder.pos_conv_embed.conv.weight_g"), std::string::npos) << err;
  }
  {
    TempDir dir("wavlm_shape");
    test::copy_model(src, dir.path(), "config.json");
    test::rewrite_weights(src / "model.safetensors", dir.path() / "model.safetensors", "",
                          "encoder.layers.1.attention.gru_rel_pos_linear.weight");
    const std::string err = test::error_of([&] { model::WavLMModel::load(ctx, dir.path()); });
    EXPECT_NE(err.find("model.safetensors"), std::string::npos) << err;
    EXPECT_NE(err.find("encoder.layers.1.attention.gru_rel_pos_linear.weight"), std::string::npos)
        << err;
    EXPECT_NE(err.find("[9, 8]"), std::string::npos) << err;
  }
  {
    TempDir dir("wavlm_config");
    auto cfg = nlohmann::json::parse(std::ifstream(src / "config.json"));
    cfg["feat_extract_norm"] = "batch";
    std::ofstream(dir.path() / "config.json") << cfg.dump();
    const std::string err = test::error_of([&] { model::WavLMModel::load(ctx, dir.path()); });
    EXPECT_NE(err.find("config.json: 'feat_extract_norm'"), std::string::npos) << err;
  }
  {
    // Sizes that would only allocate (10^6 layers used to take 2.7 GB), a rate of 0 Hz (it used
    // to be blamed on the WAV): refused naming the file and the key, before any tensor is read.
    TempDir dir("wavlm_sizes");
    auto cfg = nlohmann::json::parse(std::ifstream(src / "config.json"));
    cfg["num_hidden_layers"] = 1000000;
    std::ofstream(dir.path() / "config.json") << cfg.dump();
    std::string err = test::error_of([&] { model::WavLMModel::load(ctx, dir.path()); });
    EXPECT_NE(err.find("config.json: 'num_hidden_layers' is 1000000, must be 1-256"),
              std::string::npos)
        << err;
    std::ofstream(dir.path() / "config.json")
        << nlohmann::json::parse(std::ifstream(src / "config.json")).dump();
    std::ofstream(dir.path() / "preprocessor_config.json") << R"({"sampling_rate": 0})";
    err = test::error_of([&] { model::WavLMModel::load(ctx, dir.path()); });
    EXPECT_NE(err.find("preprocessor_config.json: 'sampling_rate' is 0, must be 4000-768000"),
              std::string::npos)
        << err;
  }
  const auto m = model::WavLMModel::load(ctx, src);
  EXPECT_NE(test::error_of([&] { m.forward(ctx, std::vector<float>(29, 0.1f)); }).find("too short"),
            std::string::npos);
  EXPECT_NE(
      test::error_of([&] { m.features(ctx, std::vector<float>(100, 0.1f), {3}); }).find("layer 3"),
      std::string::npos);
}

}  // namespace
