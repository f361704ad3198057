// Mel spectrogram vs. tools/make_audio_fixtures.py fixtures (real librosa 0.10.2.post1), plus
// analytic checks that need no fixture.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "audio/mel.hpp"
#include "core/error.hpp"
#include "io/audio.hpp"
#include "io/npy.hpp"

using namespace casg::audio;

namespace {

const std::string kData = std::string(CASG_TEST_DATA) + "/audio/";

// Worst error relative to the reference's largest value, so quiet bins don't dominate.
double max_rel_error(const RowMatrix& got, const casg::io::NpyArray& want) {
  EXPECT_EQ(want.shape.size(), 2u);
  EXPECT_EQ(got.rows(), want.shape[0]);
  EXPECT_EQ(got.cols(), want.shape[1]);
  if (got.rows() != want.shape[0] || got.cols() != want.shape[1]) return 1e9;
  double peak = 0, err = 0;
  for (size_t i = 0; i < want.data.size(); ++i)
    peak = std::max(peak, double(std::abs(want.data[i])));
  for (Eigen::Index r = 0; r < got.rows(); ++r)
    for (Eigen::Index c = 0; c < got.cols(); ++c)
      err = std::max(err, std::abs(double(got(r, c)) - want.data[size_t(r * got.cols() + c)]));
  return err / peak;
}

}  // namespace

TEST(Mel, CasgSettingsMatchReference) {
  const auto audio = casg::io::load_audio(kData + "speech_16k.wav");
  ASSERT_EQ(audio.sample_rate, 16000);
  RowMatrix mel = mel_spectrogram_cpu(audio.samples, casg_mel_params());
  EXPECT_LT(max_rel_error(mel, casg::io::read_npy(kData + "speech_mel_casg.npy")), 2e-6);
  power_to_db(mel);
  const auto want = casg::io::read_npy(kData + "speech_mel_casg_db.npy");
  ASSERT_EQ(size_t(mel.size()), want.data.size());
  double worst = 0;
  for (size_t i = 0; i < want.data.size(); ++i)
    worst = std::max(worst, double(std::abs(mel.data()[i] - want.data[i])));
  EXPECT_LT(worst, 0.02);  // dB; float32 GEMM vs float64 FFT near the -80 dB floor
}

TEST(Mel, LibrosaDefaultsOnStereo22k) {
  const auto audio = casg::io::load_audio(kData + "clicks_22k_stereo.wav");
  ASSERT_EQ(audio.sample_rate, 22050);
  MelParams p;  // every default
  p.sr = audio.sample_rate;
  const RowMatrix mel = mel_spectrogram_cpu(audio.samples, p);
  EXPECT_EQ(mel.rows(), 1 + 22050 / 512);
  EXPECT_LT(max_rel_error(mel, casg::io::read_npy(kData + "clicks_mel_default.npy")), 2e-6);
}

TEST(Mel, HtkNoNormMagnitudeShortWindowReflect) {
  const auto audio = casg::io::load_audio(kData + "speech_16k.wav");
  MelParams p;
  p.sr = 16000, p.n_fft = 512, p.hop = 160, p.win = 400, p.pad_mode = PadMode::Reflect;
  p.power = 1, p.n_mels = 40, p.fmin = 50, p.fmax = 6000;
  p.scale = MelScale::Htk, p.norm = MelNorm::None;
  EXPECT_LT(max_rel_error(mel_spectrogram_cpu(audio.samples, p),
                          casg::io::read_npy(kData + "speech_mel_htk.npy")),
            2e-6);
}

TEST(Mel, OddFftUncentred) {
  const auto audio = casg::io::load_audio(kData + "speech_16k.wav");
  MelParams p;
  p.sr = 16000, p.n_fft = 801, p.hop = 333, p.center = false, p.n_mels = 32;
  const RowMatrix mel = mel_spectrogram_cpu(audio.samples, p);
  EXPECT_EQ(mel.rows(), 1 + (long(audio.samples.size()) - 801) / 333);
  EXPECT_LT(max_rel_error(mel, casg::io::read_npy(kData + "speech_mel_odd.npy")), 2e-6);
}

TEST(Mel, SineAtBinCentreHasHannPower) {
  // A sine on bin k of a periodic Hann STFT has |X_k| = A * n_fft / 4.
  MelParams p = casg_mel_params();
  const int k = 37;
  std::vector<float> y(16000);
  for (size_t n = 0; n < y.size(); ++n)
    y[n] = 0.5f * float(std::sin(2 * std::numbers::pi * k * double(n) / p.n_fft));
  const RowMatrix frames = frame_signal(y.data(), y.size(), p);
  const RowMatrix power = stft_power_cpu(frames, dft_basis(p), 2.0);
  const double expect = std::pow(0.5 * p.n_fft / 4, 2);
  EXPECT_NEAR(power(40, k) / expect, 1.0, 1e-4);
  EXPECT_NEAR(power(40, k + 1) / expect, 0.25, 1e-4);  // Hann main lobe: neighbours at -6 dB
  EXPECT_LT(power(40, k + 3) / expect, 1e-6);
}

TEST(Mel, FftPowerMatchesTheDftGemm) {
  // Every size kissfft factors differently: a power of two, CASG's 800 = 2^5 5^2, an odd prime,
  // and 2 (DC and Nyquist alone); a shorter window padded to n_fft too.
  const auto audio = casg::io::load_audio(kData + "speech_16k.wav");
  for (const auto [n_fft, win] :
       std::vector<std::pair<int, int>>{{2048, 0}, {800, 0}, {509, 0}, {2, 0}, {1024, 400}}) {
    MelParams p;
    p.sr = 16000;
    p.n_fft = n_fft;
    p.win = win;
    p.hop = std::max(1, n_fft / 4);
    const RowMatrix frames =
        frame_signal(audio.samples.data(), std::min<size_t>(audio.samples.size(), 20000), p);
    const RowMatrix gemm = stft_power_cpu(frames, dft_basis(p), 2.0);
    const RowMatrix fft = stft_power_fft(frames, stft_window(p), 2.0);
    ASSERT_EQ(fft.rows(), gemm.rows());
    ASSERT_EQ(fft.cols(), gemm.cols());
    ASSERT_TRUE(fft.allFinite());
    const double peak = gemm.cwiseAbs().maxCoeff();
    EXPECT_LT((fft - gemm).cwiseAbs().maxCoeff(), 1e-4 * peak) << n_fft;
    EXPECT_LT((stft_power_fft(frames, stft_window(p), 1.0).array().square() - fft.array())
                  .abs()
                  .maxCoeff(),
              1e-4 * peak);
  }
  EXPECT_THROW(stft_power_fft(RowMatrix::Zero(2, 8), std::vector<double>(7, 1.0), 2.0),
               casg::Error);
}

TEST(Mel, FrameCounts) {
  MelParams p = casg_mel_params();
  EXPECT_EQ(stft_frame_count(16000, p), 81);
  EXPECT_EQ(stft_frame_count(16199, p), 81);
  EXPECT_EQ(stft_frame_count(16200, p), 82);
  p.center = false;
  EXPECT_EQ(stft_frame_count(800, p), 1);
  EXPECT_THROW(stft_frame_count(799, p), casg::Error);
}

TEST(Mel, FilterbankSlaneyAreaNorm) {
  // With Slaney norm every triangle has unit area in Hz (2 / width times height 1 over
  // width/2): sum of weights times bin spacing ~ 1 for filters much wider than a bin.
  MelParams p;
  p.sr = 16000, p.n_fft = 4096, p.n_mels = 20;
  const RowMatrix fb = mel_filterbank(p);
  ASSERT_EQ(fb.rows(), 20);
  ASSERT_EQ(fb.cols(), 2049);
  for (int m = 0; m < 20; ++m) EXPECT_NEAR(fb.row(m).sum() * p.sr / p.n_fft, 1.0, 0.02) << m;
  EXPECT_NEAR(hz_to_mel(1000, MelScale::Slaney), 15.0, 1e-12);
  EXPECT_NEAR(mel_to_hz(hz_to_mel(5123, MelScale::Slaney), MelScale::Slaney), 5123, 1e-9);
  EXPECT_NEAR(hz_to_mel(700, MelScale::Htk), 2595 * std::log10(2.0), 1e-9);
}

TEST(Mel, PowerToDbFloorsAtTopDb) {
  RowMatrix s(1, 4);
  s << 1.0f, 1e-3f, 1e-12f, 0.0f;
  power_to_db(s);
  EXPECT_FLOAT_EQ(s(0, 0), 0.0f);
  EXPECT_NEAR(s(0, 1), -30.0f, 1e-4);
  EXPECT_FLOAT_EQ(s(0, 2), -80.0f);
  EXPECT_FLOAT_EQ(s(0, 3), -80.0f);
  RowMatrix t(1, 2);
  t << 100.0f, 0.0f;
  power_to_db(t, 10.0, 1e-10, -1);  // ref 10, no floor
  EXPECT_NEAR(t(0, 0), 10.0f, 1e-5);
  EXPECT_NEAR(t(0, 1), -110.0f, 1e-4);
}

TEST(Mel, BadParametersAreErrors) {
  MelParams p;
  p.win = 4096;
  EXPECT_THROW(p.validate(), casg::Error);
  p = MelParams{};
  p.fmin = 12000;
  EXPECT_THROW(mel_filterbank(p), casg::Error);
  p = MelParams{};
  p.hop = 0;
  EXPECT_THROW(p.validate(), casg::Error);
}

// On a caller's buffer (the Python bindings pass a NumPy array's memory): a span in the middle of
// a larger buffer gives the spectrogram of those samples alone.
TEST(Mel, CallersBufferEqualsItsCopy) {
  const auto audio = casg::io::load_audio(kData + "speech_16k.wav");
  const size_t first = 1234, n = audio.samples.size() / 2;
  const std::vector<float> copy(audio.samples.begin() + long(first),
                                audio.samples.begin() + long(first + n));
  const MelPlan plan(casg_mel_params());
  const RowMatrix a = mel_spectrogram_cpu(audio.samples.data() + first, n, plan),
                  b = mel_spectrogram_cpu(copy, plan);
  ASSERT_EQ(a.rows(), stft_frame_count(n, plan.params));
  EXPECT_TRUE(a == b);
}
