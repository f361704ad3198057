#include "io/audio_stream.hpp"

#include <sndfile.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "io/audio.hpp"
#include "io/stream_resampler.hpp"

namespace casg::io {

namespace {

// ffmpeg and sox write a WAV to a pipe with a data size of 0xFFFFFFFF (or 0): libsndfile then
// reports 0xFFFFFFFF / block-size frames, a length nobody declared.
bool unknown_wav_length(const SF_INFO& info) {
  const int major = info.format & SF_FORMAT_TYPEMASK;
  if (major != SF_FORMAT_WAV && major != SF_FORMAT_WAVEX) return false;
  int bytes = 0;
  switch (info.format & SF_FORMAT_SUBMASK) {
    case SF_FORMAT_PCM_U8:
    case SF_FORMAT_PCM_S8:
      bytes = 1;
      break;
    case SF_FORMAT_PCM_16:
      bytes = 2;
      break;
    case SF_FORMAT_PCM_24:
      bytes = 3;
      break;
    case SF_FORMAT_PCM_32:
    case SF_FORMAT_FLOAT:
      bytes = 4;
      break;
    case SF_FORMAT_DOUBLE:
      bytes = 8;
      break;
    default:
      return false;  // compressed WAV: the frame count is the header's own
  }
  const int64_t block = int64_t(bytes) * info.channels;
  return (int64_t(info.frames) + 1) * block > int64_t(0xFFFFFFFFu);
}

}  // namespace

struct AudioStream::State {
  SNDFILE* file = nullptr;
  std::unique_ptr<StreamResampler> resampler;
  int channels = 1;
  int64_t read_in = 0;
  bool ended = false;
  ~State() {
    if (file) sf_close(file);
  }
};

AudioStream::AudioStream(const std::string& path, int rate)
    : name_(path == "-" ? "stdin" : path), rate_(rate), s_(std::make_unique<State>()) {
  SF_INFO info{};
  // stdin stays open (close_desc 0): it is the process's, not this reader's.
  s_->file = path == "-" ? sf_open_fd(STDIN_FILENO, SFM_READ, &info, 0)
                         : sf_open(path.c_str(), SFM_READ, &info);
  if (!s_->file) {
    const std::string why = sndfile_open_error();
    // libsndfile's FLAC decoder seeks while it opens: from a pipe it "loses sync".
    const bool flac = path == "-" && why.find("flac") != std::string::npos;
    if (path != "-") check_wav_header_rate(path, name_);
    fail(name_ + ": cannot decode audio: " + why +
         (flac ? " (libsndfile cannot read FLAC from a pipe: give the file's path instead of '-')"
               : ""));
  }
  check(info.channels > 0 && info.samplerate > 0, name_ + ": audio has no channels or rate");
  check_sample_rate(info.samplerate, name_);
  s_->channels = info.channels;
  source_rate_ = info.samplerate;
  if (info.frames > 0 && info.frames < SF_COUNT_MAX && !unknown_wav_length(info)) {
    declared_in_ = info.frames;
    declared_out_ = int64_t(std::ceil(double(info.frames) * rate_ / source_rate_));
  }
  s_->resampler = std::make_unique<StreamResampler>(source_rate_, rate_, name_);
}

AudioStream::~AudioStream() = default;

std::vector<float> AudioStream::next(size_t n) {
  std::vector<float> out;
  while (out.empty() && !s_->ended) {
    // Source frames for about n output samples.
    const size_t want = std::max<size_t>(1, size_t(std::ceil(double(n) * source_rate_ / rate_)));
    std::vector<float> block(want * size_t(s_->channels)), mono;
    const sf_count_t got = sf_readf_float(s_->file, block.data(), sf_count_t(want));
    check(sf_error(s_->file) == SF_ERR_NO_ERROR,
          name_ + ": error while decoding audio: " + sf_strerror(s_->file));
    mono.resize(size_t(std::max<sf_count_t>(got, 0)));
    for (size_t f = 0; f < mono.size(); ++f) {
      float sum = 0.0f;
      for (int c = 0; c < s_->channels; ++c) sum += block[f * size_t(s_->channels) + size_t(c)];
      mono[f] = s_->channels == 1 ? sum : sum / float(s_->channels);
      check(usable_sample(mono[f]), [&] {
        return name_ + ": sample " + std::to_string(s_->read_in + int64_t(f)) + " " +
               unusable_sample(mono[f]);
      });
    }
    s_->read_in += int64_t(mono.size());
    check(uint64_t(s_->read_in) <= kMaxAudioSamples,
          name_ + ": more than " + std::to_string(kMaxAudioSamples) + " samples; split the audio");
    s_->ended = got < sf_count_t(want);
    if (s_->ended && declared_in_ >= 0 && s_->read_in < declared_in_)
      fail(name_ + ": truncated: " + std::to_string(s_->read_in) +
           " samples but its header declares " + std::to_string(declared_in_));
    out = s_->resampler->push(mono.data(), mono.size());
    if (s_->ended) {
      const std::vector<float> tail = s_->resampler->finish();
      out.insert(out.end(), tail.begin(), tail.end());
    }
  }
  return out;
}

}  // namespace casg::io
