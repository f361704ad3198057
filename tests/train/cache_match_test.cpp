// check_cache_matches on the audio front end: every setting that changes the cached features
// (the sample rate, the mel's n_fft, hop, n_mels, fmin and fmax, loudness normalisation and its
// target) is compared with the model's, and every one that differs is named in one line with
// both values. The settings are listed here on purpose, not read from visit_audio_settings: a
// setting left out of that list must fail this test.
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "model/config.hpp"
#include "train/cache.hpp"

using namespace casg;

namespace {

// A cache whose header says it was prepared with `m`.
train::Cache cache_for(const model::ModelConfig& m) {
  train::Cache c;
  c.dir = "C";
  c.fps = m.fps;
  c.sample_rate = m.sample_rate;
  c.n_fft = m.n_fft;
  c.hop = m.hop;
  c.n_mels = m.n_mels;
  c.fmin = m.fmin;
  c.fmax = m.fmax;
  c.loudness_normalize = m.loudness_normalize;
  c.loudness_lufs = m.loudness_lufs;
  c.joints = m.joints;
  c.Dp = m.pose_dims();
  c.Dpred = m.prediction_dims();
  c.F = m.mel_features();
  return c;
}

// check_cache_matches' message, or "" when it accepts.
std::string refusal(const train::Cache& c, const model::ModelConfig& m) {
  try {
    train::check_cache_matches(c, m);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

struct Setting {
  const char* name;
  std::function<void(model::ModelConfig&)> change;
  std::string named;  // how the message names it, the cache's value first
};

}  // namespace

TEST(CacheMatch, EachAudioSettingThatDiffersIsNamedWithBothValues) {
  model::ModelConfig base = model::preset_config("casg-small");
  base.loudness_normalize = true;  // so that the target loudness counts
  base.loudness_lufs = -20;
  const train::Cache cache = cache_for(base);
  EXPECT_EQ(refusal(cache, base), "");
  const std::vector<Setting> settings = {
      {"sample_rate", [](auto& m) { m.sample_rate = 22050; }, "sample_rate 16000 (cache) vs 22050"},
      {"n_fft", [](auto& m) { m.n_fft = 1024; }, "n_fft 800 (cache) vs 1024"},
      {"hop", [](auto& m) { m.hop = 160; }, "hop 200 (cache) vs 160"},
      {"n_mels", [](auto& m) { m.n_mels = 64; }, "n_mels 80 (cache) vs 64"},
      {"fmin", [](auto& m) { m.fmin = 0; }, "fmin 20 (cache) vs 0"},
      {"fmax", [](auto& m) { m.fmax = 8000; }, "fmax 7600 (cache) vs 8000"},
      {"loudness_normalize", [](auto& m) { m.loudness_normalize = false; },
       "loudness_normalize true (cache) vs false"},
      {"loudness_lufs", [](auto& m) { m.loudness_lufs = -23.5; },
       "loudness_lufs -20 (cache) vs -23.5"},
  };
  for (const Setting& s : settings) {
    model::ModelConfig m = base;
    s.change(m);
    const std::string e = refusal(cache, m);
    EXPECT_NE(e.find("C: the cache's audio settings differ from the model's config: " + s.named +
                     " (model); prepare a cache with the model's config"),
              std::string::npos)
        << s.name << ": " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
  // Several at once: every one, in one line, the first with its (cache)/(model) labels.
  model::ModelConfig m = base;
  m.fmax = 8000;
  m.loudness_lufs = -16;
  m.n_mels = 64;
  const std::string e = refusal(cache, m);
  EXPECT_NE(e.find("differ from the model's config: n_mels 80 (cache) vs 64 (model), fmax 7600 vs "
                   "8000, loudness_lufs -20 vs -16; "),
            std::string::npos)
      << e;
}

// Without loudness normalisation on either side the target loudness changes no feature.
TEST(CacheMatch, TargetLoudnessCountsOnlyWhereLoudnessIsNormalised) {
  model::ModelConfig base = model::preset_config("casg-small");
  base.loudness_normalize = false;
  const train::Cache cache = cache_for(base);
  model::ModelConfig m = base;
  m.loudness_lufs = base.loudness_lufs - 3;
  EXPECT_EQ(refusal(cache, m), "");
  m.loudness_normalize = true;
  const std::string e = refusal(cache, m);
  EXPECT_NE(e.find("loudness_normalize false (cache) vs true (model), loudness_lufs"),
            std::string::npos)
      << e;
}
