// Decoding (formats written here with libsndfile), resampling and loudness normalisation.
#include <gtest/gtest.h>
#include <sndfile.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "core/error.hpp"
#include "io/audio.hpp"
#include "tests/error_of.hpp"

using casg::io::Audio;

namespace {

std::vector<float> sine(int sr, double hz, double seconds, float amp, int channels = 1) {
  const size_t n = size_t(sr * seconds);
  std::vector<float> x(n * channels);
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < channels; ++c)
      x[i * channels + c] = amp * float(std::sin(2 * std::numbers::pi * hz * double(i) / sr));
  return x;
}

std::filesystem::path write_sound(const std::string& name, int format, int sr, int channels,
                                  const std::vector<float>& interleaved) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("casg_audio_" + std::to_string(::getpid()) + "_" + name);
  SF_INFO info{};
  info.samplerate = sr;
  info.channels = channels;
  info.format = format;
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  EXPECT_NE(f, nullptr) << sf_strerror(nullptr);
  if (!f) return path;
  sf_writef_float(f, interleaved.data(), sf_count_t(interleaved.size() / channels));
  sf_close(f);
  return path;
}

// Amplitude and residual of the best fit of a sine at `hz`.
double fit_amplitude(const Audio& a, double hz) {
  double s = 0, c = 0;
  for (size_t i = 0; i < a.samples.size(); ++i) {
    const double ph = 2 * std::numbers::pi * hz * double(i) / a.sample_rate;
    s += a.samples[i] * std::sin(ph);
    c += a.samples[i] * std::cos(ph);
  }
  return 2 * std::hypot(s, c) / double(a.samples.size());
}

}  // namespace

TEST(Audio, DecodesFlacOggAndStereoPcm24) {
  const auto flac = write_sound("a.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 16000, 1,
                                sine(16000, 440, 0.5, 0.5f));
  const Audio f = casg::io::load_audio(flac);
  EXPECT_EQ(f.sample_rate, 16000);
  EXPECT_EQ(f.samples.size(), 8000u);
  EXPECT_NEAR(fit_amplitude(f, 440), 0.5, 1e-3);

  const auto ogg =
      write_sound("a.ogg", SF_FORMAT_OGG | SF_FORMAT_VORBIS, 22050, 1, sine(22050, 440, 0.5, 0.5f));
  const Audio o = casg::io::load_audio(ogg);
  EXPECT_EQ(o.sample_rate, 22050);
  EXPECT_NEAR(double(o.samples.size()), 11025, 2048);  // Vorbis may pad the last packet
  EXPECT_NEAR(fit_amplitude(o, 440), 0.5, 0.02);

  // Stereo with opposite channels averages to silence; int24 keeps full scale.
  std::vector<float> st = sine(44100, 1000, 0.25, 0.8f, 2);
  for (size_t i = 1; i < st.size(); i += 2) st[i] = -st[i];
  const auto wav = write_sound("a.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_24, 44100, 2, st);
  const Audio w = casg::io::load_audio(wav);
  EXPECT_EQ(w.sample_rate, 44100);
  float peak = 0;
  for (float v : w.samples) peak = std::max(peak, std::abs(v));
  EXPECT_LT(peak, 1e-6f);
  for (const auto& p : {flac, ogg, wav}) std::filesystem::remove(p);
}

TEST(Audio, MissingAndCorruptFilesNameTheFile) {
  try {
    casg::io::load_audio("/nonexistent/x.wav");
    FAIL();
  } catch (const casg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.wav"), std::string::npos);
  }
  const auto bad = std::filesystem::temp_directory_path() / "casg_audio_garbage.wav";
  { std::ofstream(bad) << "RIFF not really a wave file"; }
  EXPECT_THROW(casg::io::load_audio(bad), casg::Error);
  std::filesystem::remove(bad);
}

TEST(Audio, ResampleKeepsToneAndLength) {
  Audio in{44100, sine(44100, 1000, 1.0, 0.5f)};
  const Audio out = casg::io::resample(in, 16000);
  EXPECT_EQ(out.sample_rate, 16000);
  EXPECT_EQ(out.samples.size(), 16000u);
  EXPECT_NEAR(fit_amplitude(out, 1000), 0.5, 2e-3);
  // A 7.5 kHz tone above the new Nyquist (8 kHz) stays; a 10 kHz one is filtered out.
  Audio hi{44100, sine(44100, 10000, 1.0, 0.5f)};
  const Audio gone = casg::io::resample(hi, 16000);
  double energy = 0;
  for (size_t i = 2000; i < 14000; ++i) energy += gone.samples[i] * gone.samples[i];
  EXPECT_LT(std::sqrt(energy / 12000), 1e-3);
  Audio odd{22050, std::vector<float>(1001, 0.1f)};
  EXPECT_EQ(casg::io::resample(odd, 16000).samples.size(), 727u);  // ceil(1001*16000/22050)
}

TEST(Audio, LoudnessNormalisation) {
  // BS.1770: a full-scale 997 Hz sine in one channel reads -3.01 LUFS.
  Audio a{48000, sine(48000, 997, 3.0, 1.0f)};
  EXPECT_NEAR(casg::io::loudness_lufs(a), -3.01, 0.05);
  Audio b{16000, sine(16000, 997, 3.0, 0.1f)};
  EXPECT_NEAR(casg::io::normalize_loudness(b, -20.0), -23.01, 0.1);
  EXPECT_NEAR(casg::io::loudness_lufs(b), -20.0, 0.01);
  Audio silent{16000, std::vector<float>(16000, 0.0f)};
  EXPECT_TRUE(std::isinf(casg::io::normalize_loudness(silent, -20.0)));
  EXPECT_EQ(silent.samples[10], 0.0f);
}

// A float WAV holding NaN or inf, and a rate no speech file has, are refused naming the file
// (NaN used to run through the network into a BVH full of nan; 1 Hz into a 16000-fold resample).
TEST(Audio, NonFiniteSamplesAndAbsurdRatesAreRefused) {
  auto error_of = [](const std::filesystem::path& p) {
    try {
      casg::io::load_audio(p);
    } catch (const casg::Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  for (float bad : {std::nanf(""), INFINITY}) {
    std::vector<float> x = sine(16000, 220, 0.5, 0.5f);
    x[4000] = bad;
    const auto p = write_sound("nonfinite.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 16000, 1, x);
    const std::string msg = error_of(p);
    EXPECT_NE(msg.find(p.string() + ": sample 4000 (0.250 s) is not finite"), std::string::npos)
        << msg;
    std::filesystem::remove(p);
  }
  const auto slow = write_sound("one_hz.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16, 1, 1,
                                std::vector<float>(60, 0.1f));
  EXPECT_NE(error_of(slow).find("sample rate 1 Hz is outside 4000-768000 Hz"), std::string::npos)
      << error_of(slow);
  std::filesystem::remove(slow);
}

// tools/make_damaged_audio.py: a file cut short used to decode to a shorter clip with exit 0
// (a FLAC cut on a frame boundary, a WAV whose data chunk is incomplete); a streamed WAV whose
// lengths say 0xFFFFFFFF is whole and loads.
TEST(Audio, TruncatedFilesAreRefusedAndStreamedWavLoads) {
  const std::filesystem::path dir = std::string(CASG_TEST_DATA) + "/audio/damaged";
  for (const char* f : {"cut_at_frame.flac", "cut.wav"}) {
    const auto p = dir / f;
    try {
      casg::io::load_audio(p);
      ADD_FAILURE() << f << " loaded";
    } catch (const casg::Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(p.string() + ": truncated: decodes to 0.5"), std::string::npos) << msg;
      EXPECT_NE(msg.find("its header declares 1.000 s"), std::string::npos) << msg;
    }
  }
  const Audio whole = casg::io::load_audio(dir / "streamed.wav");
  EXPECT_EQ(whole.samples.size(), 16000u);
}

// load_audio's checks, on samples from elsewhere (the Python bindings' PCM): the caller's name
// in the message, the same wording as a file's.
TEST(Audio, SampleChecksOnMemoryNameTheCaller) {
  EXPECT_NO_THROW(casg::io::check_sample_rate(16000, "pcm"));
  EXPECT_EQ(casg::test::error_of([] { casg::io::check_sample_rate(100, "pcm"); }),
            "pcm: sample rate 100 Hz is outside 4000-768000 Hz");
  std::vector<float> x(8000, 0.25f);
  EXPECT_NO_THROW(casg::io::check_finite_samples(x.data(), x.size(), 16000, "pcm"));
  x[4000] = std::nanf("");
  EXPECT_EQ(casg::test::error_of(
                [&] { casg::io::check_finite_samples(x.data(), x.size(), 16000, "pcm"); }),
            "pcm: sample 4000 (0.250 s) is not finite");
}

// Finite but huge float samples (1e30) made every mel frame NaN: beyond +-kMaxSampleMagnitude a
// sample is refused like NaN, naming it; a loudness gain that would take a sample there is
// refused naming the target.
TEST(Audio, HugeSamplesAndOverflowingGainsAreRefused) {
  std::vector<float> x(8000, 0.25f);
  x[17] = casg::io::kMaxSampleMagnitude;  // the bound itself is a sample
  EXPECT_NO_THROW(casg::io::check_finite_samples(x.data(), x.size(), 16000, "pcm"));
  x[4001] = -1e30f;
  EXPECT_EQ(casg::test::error_of(
                [&] { casg::io::check_finite_samples(x.data(), x.size(), 16000, "pcm"); }),
            "pcm: sample 4001 (0.250 s) is -1e+30, beyond +-1000 (float audio is nominally "
            "within +-1)");
  const auto p = write_sound("huge.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 16000, 1, x);
  EXPECT_NE(
      casg::test::error_of([&] { casg::io::load_audio(p); }).find(p.string() + ": sample 4001"),
      std::string::npos);
  std::filesystem::remove(p);

  Audio a{16000, sine(16000, 997, 1.0, 0.1f)};
  const std::vector<float> before = a.samples;
  const std::string msg = casg::test::error_of([&] { casg::io::normalize_loudness(a, 1000.0); });
  EXPECT_EQ(msg.rfind("loudness normalisation to 1000 LUFS: the gain ", 0), 0u) << msg;
  EXPECT_NE(msg.find("beyond +-1000"), std::string::npos) << msg;
  EXPECT_EQ(a.samples, before);  // refused before any sample was scaled
  // +40 dB stays well inside the bound: applied.
  EXPECT_NO_THROW(casg::io::normalize_loudness(a, 10.0));
  EXPECT_NEAR(casg::io::loudness_lufs(a), 10.0, 0.05);
}
