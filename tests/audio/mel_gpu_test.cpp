// The mel spectrogram on a Context against the CPU path of audio/mel.hpp (itself checked
// against librosa in mel_test.cpp): Vulkan and the CPU backend, several parameter sets, frame
// blocks, guard regions around the output, and power_to_db with the host-side top_db floor.
#include <gtest/gtest.h>

#include "../kernels/harness.hpp"
#include "audio/mel_gpu.hpp"
#include "io/audio.hpp"

using namespace casg;
using namespace casg::audio;

namespace {

const std::string kData = std::string(CASG_TEST_DATA) + "/audio/";

std::vector<float> flat(const RowMatrix& m) {
  return std::vector<float>(m.data(), m.data() + m.size());
}

struct Setting {
  const char* name;
  MelParams p;
};

std::vector<Setting> settings(double sr) {
  MelParams casg = casg_mel_params();
  casg.sr = sr;
  MelParams librosa;  // every default: n_fft 2048, hop 512, 128 mels
  librosa.sr = sr;
  MelParams odd = casg;  // odd n_fft, short window, reflect padding, magnitude, HTK
  odd.n_fft = 801;
  odd.win = 640;
  odd.hop = 160;
  odd.pad_mode = PadMode::Reflect;
  odd.power = 1;
  odd.scale = MelScale::Htk;
  odd.norm = MelNorm::None;
  MelParams edge = casg;  // edge padding, uncentred
  edge.pad_mode = PadMode::Edge;
  MelParams nocenter = casg;
  nocenter.center = false;
  return {
      {"casg", casg}, {"librosa", librosa}, {"odd", odd}, {"edge", edge}, {"nocenter", nocenter}};
}

class MelGpu : public ::testing::TestWithParam<Backend> {
 protected:
  Context ctx = GetParam() == Backend::cpu ? Context::cpu() : Context::vulkan();
  io::Audio audio = io::load_audio(kData + "speech_16k.wav");
};

TEST_P(MelGpu, MatchesCpuPathInBlocks) {
  for (const Setting& s : settings(audio.sample_rate)) {
    SCOPED_TRACE(s.name);
    const RowMatrix want = mel_spectrogram_cpu(audio.samples, s.p);
    MelGpuPlan plan(ctx, s.p);
    plan.block_frames = 100;  // several blocks and a ragged last one
    test::Guarded out(ctx, {want.rows(), want.cols()});
    mel_spectrogram(ctx, audio.samples.data(), audio.samples.size(), plan, out.tensor());
    test::expect_close(out.read(), flat(want), 1e-4, s.name);
  }
}

TEST_P(MelGpu, PowerToDbWithHostFloor) {
  const MelParams p = casg_mel_params();
  RowMatrix want = mel_spectrogram_cpu(audio.samples, p);
  power_to_db(want);
  const RowMatrix got = mel_spectrogram_host(ctx, audio.samples, p, /*db=*/true, 80.0);
  test::expect_close(flat(got), flat(want), 1e-4, "dB");
  EXPECT_NEAR(got.maxCoeff() - got.minCoeff(), 80.0f, 1e-3);
  // Without the floor the quietest frames go below max - 80.
  const RowMatrix raw = mel_spectrogram_host(ctx, audio.samples, p, true, -1.0);
  EXPECT_LT(raw.minCoeff(), got.minCoeff());
}

TEST_P(MelGpu, ShortAndEmptySignals) {
  const MelParams p = casg_mel_params();
  for (size_t n : {size_t(0), size_t(1), size_t(7), size_t(399), size_t(1000)}) {
    SCOPED_TRACE(n);
    std::vector<float> x = test::random_vector(n, uint32_t(n) + 1);
    const RowMatrix want = mel_spectrogram_cpu(x, p);
    test::expect_close(flat(mel_spectrogram_host(ctx, x, p)), flat(want), 1e-4, "short");
  }
  MelParams r = p;  // a constant signal: only the DC bin has energy, so keep it in band 0
  r.pad_mode = PadMode::Reflect;
  r.fmin = 0;
  const std::vector<float> one = {0.5f};
  test::expect_close(flat(mel_spectrogram_host(ctx, one, r)), flat(mel_spectrogram_cpu(one, r)),
                     1e-4, "one sample, reflect");
}

INSTANTIATE_TEST_SUITE_P(Backends, MelGpu, ::testing::Values(Backend::cpu, Backend::vulkan),
                         [](const auto& i) { return i.param == Backend::cpu ? "cpu" : "vulkan"; });

}  // namespace
