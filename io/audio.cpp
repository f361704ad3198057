#include "io/audio.hpp"

#include <ebur128.h>
#include <sndfile.h>
#include <soxr.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>

#include "core/error.hpp"

namespace casg::io {

namespace {

std::string seconds_text(double seconds) {
  char s[32];
  std::snprintf(s, sizeof s, "%.3f s", seconds);
  return s;
}

// A file cut short decodes without a libsndfile error when the cut falls on a FLAC frame
// boundary (STREAMINFO still declares the full length), and a WAV is sized by its bytes (the
// header's data length only shows in libsndfile's log, as "data : N (should be M)"). Either is
// a damaged file: refused, as a cut inside a FLAC frame already is ("decoder lost sync").
void check_complete(SNDFILE* file, const SF_INFO& info, const Audio& got, const std::string& name) {
  const auto fail_short = [&](double declared_seconds) {
    fail(name + ": truncated: decodes to " + seconds_text(got.seconds()) +
         " but its header declares " + seconds_text(declared_seconds));
  };
  if ((info.format & SF_FORMAT_TYPEMASK) == SF_FORMAT_FLAC) {
    if (info.frames > 0 && sf_count_t(got.samples.size()) < info.frames)
      fail_short(double(info.frames) / info.samplerate);
    return;
  }
  char log[4096] = {};
  sf_command(file, SFC_GET_LOG_INFO, log, sizeof log);
  for (const char* line = log; *line;) {
    const char* end = std::strchr(line, '\n');
    const std::string l(line, end ? size_t(end - line) : std::strlen(line));
    long long header = 0, actual = 0;
    // Streaming writers (ffmpeg or sox to a pipe) leave 0 or 0xFFFFFFFF there: not a cut.
    if (std::sscanf(l.c_str(), "data : %lld (should be %lld)", &header, &actual) == 2 &&
        actual < header && header < 0x7FFFFFFF) {
      // Bytes per frame from what decoded turn the header's byte count into seconds.
      const double frame_bytes =
          got.samples.empty() ? 0.0 : double(actual) / double(got.samples.size());
      fail_short(frame_bytes > 0 ? double(header) / frame_bytes / info.samplerate : 0.0);
    }
    if (!end) break;
    line = end + 1;
  }
}

}  // namespace

std::string sndfile_open_error() {
  const std::string why = sf_strerror(nullptr);
  // What libsndfile says for a header whose rate or channel count does not fit its fields.
  if (why.find("SF_INFO struct incomplete") != std::string::npos)
    return why + " (the header's sample rate or channel count is out of range)";
  return why;
}

void check_wav_header_rate(const std::filesystem::path& path, const std::string& name) {
  std::ifstream f(path, std::ios::binary);
  char head[4096] = {};
  f.read(head, sizeof head);
  const size_t n = size_t(f.gcount());
  if (n < 12 || std::memcmp(head, "RIFF", 4) != 0 || std::memcmp(head + 8, "WAVE", 4) != 0) return;
  const auto u32 = [&](size_t at) {
    uint32_t v;
    std::memcpy(&v, head + at, 4);
    return v;
  };
  for (size_t at = 12; at + 16 <= n;) {  // chunks: id, little-endian size, body padded to even
    if (std::memcmp(head + at, "fmt ", 4) == 0) {
      const uint32_t rate = u32(at + 12);  // after the format tag and channel count
      if (rate < uint32_t(kMinSampleRate) || rate > uint32_t(kMaxSampleRate))
        fail(name + ": the WAV header declares " + std::to_string(rate) + " Hz, outside the " +
             std::to_string(kMinSampleRate) + "-" + std::to_string(kMaxSampleRate) +
             " Hz casg reads");
      return;
    }
    const uint64_t size = u32(at + 4);
    at += 8 + size + (size & 1);
  }
}

Audio load_audio(const std::filesystem::path& path) {
  const std::string name = path.string();
  check(std::filesystem::exists(path), name + ": no such file");
  SF_INFO info{};
  std::unique_ptr<SNDFILE, int (*)(SNDFILE*)> file(sf_open(name.c_str(), SFM_READ, &info),
                                                   sf_close);
  if (!file) {
    check_wav_header_rate(path, name);
    fail(name + ": cannot decode audio: " + sndfile_open_error());
  }
  check(info.channels > 0 && info.samplerate > 0, name + ": audio has no channels or rate");
  check_sample_rate(info.samplerate, name);
  const int channels = info.channels;
  Audio out;
  out.sample_rate = info.samplerate;
  // Read in blocks: some formats (MP3, OGG) report an approximate or unknown frame count, and
  // a header's count is reserved only up to a bound (a damaged one may claim 2^36 frames).
  std::vector<float> block(size_t(4096) * channels);
  if (info.frames > 0) out.samples.reserve(size_t(std::min<sf_count_t>(info.frames, 1 << 24)));
  for (;;) {
    const sf_count_t got = sf_readf_float(file.get(), block.data(), 4096);
    if (got <= 0) break;
    // A few bytes of FLAC can decode to seconds of silence: bound the decoded length itself.
    check(out.samples.size() + size_t(got) <= kMaxAudioSamples,
          name + ": decodes to more than " + std::to_string(kMaxAudioSamples) +
              " samples; split the audio into shorter files");
    for (sf_count_t f = 0; f < got; ++f) {
      float sum = 0.0f;
      for (int c = 0; c < channels; ++c) sum += block[size_t(f) * channels + c];
      out.samples.push_back(channels == 1 ? sum : sum / float(channels));
    }
  }
  check(sf_error(file.get()) == SF_ERR_NO_ERROR,
        name + ": error while decoding audio: " + sf_strerror(file.get()));
  check_complete(file.get(), info, out, name);
  check_finite_samples(out.samples.data(), out.samples.size(), out.sample_rate, name);
  return out;
}

void check_sample_rate(int rate, const std::string& name) {
  // Speech rates only: resampling a 1 Hz file to 16 kHz would multiply it 16000-fold.
  check(rate >= kMinSampleRate && rate <= kMaxSampleRate,
        name + ": sample rate " + std::to_string(rate) + " Hz is outside " +
            std::to_string(kMinSampleRate) + "-" + std::to_string(kMaxSampleRate) + " Hz");
}

std::string unusable_sample(double v) {
  if (!std::isfinite(v)) return "is not finite";
  char s[96];
  std::snprintf(s, sizeof s, "is %g, beyond +-%g (float audio is nominally within +-1)", v,
                double(kMaxSampleMagnitude));
  return s;
}

void check_finite_samples(const float* samples, size_t n, int rate, const std::string& name) {
  // A float file may hold NaN or inf, or values so large that the mel power overflows to NaN;
  // either would run through every layer into the BVH.
  for (size_t i = 0; i < n; ++i) {
    if (usable_sample(samples[i])) continue;
    fail(name + ": sample " + std::to_string(i) + " (" + seconds_text(double(i) / rate) + ") " +
         unusable_sample(samples[i]));
  }
}

Audio resample(const Audio& in, int rate) {
  check(in.sample_rate > 0 && rate > 0, "resample: sample rates must be positive");
  if (in.sample_rate == rate) return in;
  const size_t out_len =
      size_t(std::ceil(double(in.samples.size()) * double(rate) / double(in.sample_rate)));
  Audio out;
  out.sample_rate = rate;
  out.samples.assign(out_len, 0.0f);
  if (in.samples.empty()) return out;
  const soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
  const soxr_quality_spec_t quality = soxr_quality_spec(SOXR_HQ, 0);
  size_t done = 0;
  soxr_error_t err =
      soxr_oneshot(in.sample_rate, rate, 1, in.samples.data(), in.samples.size(), nullptr,
                   out.samples.data(), out_len, &done, &io, &quality, nullptr);
  check(err == nullptr, std::string("resample: libsoxr failed: ") + (err ? err : ""));
  // soxr may deliver a sample less than ceil(); the tail stays zero (librosa's fix_length pads).
  return out;
}

double loudness_lufs(const Audio& audio) {
  check(audio.sample_rate > 0, "loudness: audio has no sample rate");
  std::unique_ptr<ebur128_state, void (*)(ebur128_state*)> st(
      ebur128_init(1, unsigned(audio.sample_rate), EBUR128_MODE_I),
      [](ebur128_state* s) { ebur128_destroy(&s); });
  check(st != nullptr, "loudness: libebur128 could not start");
  check(ebur128_add_frames_float(st.get(), audio.samples.data(), audio.samples.size()) ==
            EBUR128_SUCCESS,
        "loudness: libebur128 rejected the samples");
  double lufs = 0;
  check(ebur128_loudness_global(st.get(), &lufs) == EBUR128_SUCCESS,
        "loudness: libebur128 could not measure");
  return lufs;
}

double normalize_loudness(Audio& audio, double target_lufs) {
  const double lufs = loudness_lufs(audio);
  // Silence (or nothing): no gain would reach the target.
  if (!std::isfinite(lufs) || audio.samples.empty()) return lufs;
  const double gain = std::pow(10.0, (target_lufs - lufs) / 20.0);
  // The gain is refused, not clipped, when it would take a sample past what load_audio accepts:
  // a target of +1000 LUFS turns every sample into inf and every feature into NaN.
  const auto peak = std::max_element(audio.samples.begin(), audio.samples.end(),
                                     [](float a, float b) { return std::abs(a) < std::abs(b); });
  const double scaled = double(*peak) * gain;
  check(std::abs(scaled) <= double(kMaxSampleMagnitude), [&] {
    char s[160];
    std::snprintf(s, sizeof s, "loudness normalisation to %g LUFS: the gain %g (from %.1f LUFS) ",
                  target_lufs, gain, lufs);
    return std::string(s) + "makes sample " + std::to_string(peak - audio.samples.begin()) + " " +
           unusable_sample(scaled);
  });
  for (float& s : audio.samples) s = float(double(s) * gain);
  return lufs;
}

}  // namespace casg::io
