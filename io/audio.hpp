#pragma once
// Audio in: decode any file libsndfile reads (WAV, FLAC, OGG/Vorbis, Opus, and MP3 where the
// installed libsndfile was built with mpg123) to mono float, resample with libsoxr, and
// optionally normalise loudness (EBU R128 / ITU BS.1770 integrated loudness, libebur128).
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace casg::io {

struct Audio {
  int sample_rate = 0;
  std::vector<float> samples;  // mono, nominally in [-1, 1]
  double seconds() const { return sample_rate ? double(samples.size()) / sample_rate : 0.0; }
};

constexpr int kMinSampleRate = 4000, kMaxSampleRate = 768000;
// 2^29 mono samples (2 GiB of floats): 3.1 h at 48 kHz, 9.3 h at 16 kHz.
constexpr size_t kMaxAudioSamples = size_t(1) << 29;

// Float audio is nominally within +-1; a sample beyond +-kMaxSampleMagnitude is a damaged or
// hostile file, not sound: its STFT power (sample^2 times the window's sum) would overflow float
// into inf and NaN features. 1000 leaves 60 dB of headroom above full scale.
constexpr float kMaxSampleMagnitude = 1000.0f;
// Whether a sample is finite and within +-kMaxSampleMagnitude (NaN is not), and if it is not,
// why, to follow "sample N": "is not finite", "is 1e+30, beyond +-1000 (...)".
inline bool usable_sample(float v) { return std::abs(v) <= kMaxSampleMagnitude; }
std::string unusable_sample(double v);

// Integer PCM is scaled to [-1, 1) (libsndfile's normalisation, as soundfile/librosa do);
// several channels are averaged (librosa.to_mono). Fails naming the file for a rate outside
// [kMinSampleRate, kMaxSampleRate], a sample that is not usable_sample, more than
// kMaxAudioSamples, or a file shorter than its header declares (truncated).
Audio load_audio(const std::filesystem::path& path);
// load_audio's checks, for samples that come from elsewhere (the Python bindings' PCM); `name`
// in the message.
void check_sample_rate(int rate, const std::string& name);
// For a file libsndfile would not open: fails naming the rate when it is a WAV whose header
// declares a rate casg does not read (libsndfile says only "SF_INFO struct incomplete" for a
// rate that does not fit its int); returns otherwise.
void check_wav_header_rate(const std::filesystem::path& path, const std::string& name);
// libsndfile's reason for the last failed sf_open, with what it means where it is cryptic.
std::string sndfile_open_error();
void check_finite_samples(const float* samples, size_t n, int rate, const std::string& name);

// libsoxr "HQ" recipe, the same as librosa's default res_type 'soxr_hq'. The output length is
// ceil(n * rate / in_rate), as librosa.resample(fix=True) gives.
Audio resample(const Audio& in, int rate);

// Integrated loudness in LUFS; -inf for silence or clips shorter than one 400 ms block.
double loudness_lufs(const Audio& audio);

// Scales samples so the integrated loudness becomes `target_lufs` (ZeroEGGS uses -20, with
// pyloudnorm; same measure). No limiter: peaks may exceed 1, as pyloudnorm allows, but a gain
// that takes a sample past kMaxSampleMagnitude fails naming the target, the gain and the sample.
// Silence is left unchanged. Returns the loudness measured before scaling.
double normalize_loudness(Audio& audio, double target_lufs);

}  // namespace casg::io
