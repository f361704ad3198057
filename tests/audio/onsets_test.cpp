// Onset strength and detection vs. tools/make_audio_fixtures.py fixtures (real librosa
// 0.10.2.post1).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "audio/onsets.hpp"
#include "io/atomic_file.hpp"
#include "io/audio.hpp"

using namespace casg::audio;

namespace {

void check_against(const std::string& wav, const std::string& json_name) {
  const std::string dir = std::string(CASG_TEST_DATA) + "/audio/";
  const auto audio = casg::io::load_audio(dir + wav);
  const auto want = nlohmann::json::parse(casg::io::read_file(dir + json_name));
  OnsetParams p;
  p.sr = want["sr"].get<double>();
  p.hop = want["hop"].get<int>();
  ASSERT_EQ(audio.sample_rate, int(p.sr));
  const std::vector<float> env = onset_strength(audio.samples, p);
  const auto want_env = want["envelope"].get<std::vector<double>>();
  ASSERT_EQ(env.size(), want_env.size());
  double peak = 0;
  for (double v : want_env) peak = std::max(peak, v);
  for (size_t i = 0; i < env.size(); ++i) EXPECT_NEAR(env[i], want_env[i], 1e-3 * peak) << i;
  EXPECT_EQ(onset_detect(env, p.sr, p.hop), want["frames"].get<std::vector<int>>());
}

}  // namespace

TEST(Onsets, SpeechAt16kHop512) { check_against("speech_16k.wav", "speech_onsets.json"); }
TEST(Onsets, ClicksAtLibrosaDefaults) {
  check_against("clicks_22k_stereo.wav", "clicks_onsets.json");
}

TEST(Onsets, DefaultPeakParamsUseFloorDivision) {
  const PeakPick p = onset_peak_params(22050, 512);
  EXPECT_EQ(p.pre_max, 1);  // 661.5 // 512
  EXPECT_EQ(p.pre_avg, 4);  // 2205 // 512
  EXPECT_EQ(p.post_avg, 5);
  EXPECT_EQ(p.wait, 1);
  const PeakPick q = onset_peak_params(16000, 512);
  EXPECT_EQ(q.pre_max, 0);
  EXPECT_EQ(q.wait, 0);
}

TEST(Onsets, PeakPickHandWorked) {
  // pre/post max 1, avg over [n-1, n+1), delta 0.1, wait 2.
  const std::vector<float> x{0.0f, 1.0f, 0.0f, 0.9f, 0.0f, 0.0f, 0.5f, 0.5f, 0.0f};
  const PeakPick p{1, 2, 1, 2, 2, 0.1f};
  // n=1 peak (skip 2,3); n=6: max(x[5..7])=0.5 ok, mean 0.333+0.1<=0.5 -> peak; 7 skipped.
  EXPECT_EQ(peak_pick(x, p), (std::vector<int>{1, 6}));
  EXPECT_TRUE(onset_detect(std::vector<float>(10, 0.3f), 16000, 512).empty());
}
