#pragma once
// Audio read incrementally from a file or stdin ("-"), for `casg generate --stream`: any file
// libsndfile decodes, and from a pipe what it decodes without seeking (WAV, OGG/Vorbis; not
// FLAC, whose decoder seeks while it opens), channels averaged, resampled chunk by chunk
// (io/stream_resampler.hpp) to the rate asked for. The samples equal io::load_audio +
// io::resample's for the same file: the same decoder, the same resampler carried across chunks, and
// the same length, ceil(n * rate / in_rate).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace casg::io {

class AudioStream {
 public:
  AudioStream(const std::string& path, int rate);  // path "-": stdin
  ~AudioStream();
  AudioStream(const AudioStream&) = delete;
  AudioStream& operator=(const AudioStream&) = delete;

  const std::string& name() const { return name_; }
  int source_rate() const { return source_rate_; }
  // Output samples the header declares (at `rate`), or -1 when it does not say (a WAV from a
  // pipe written with an unknown size, OGG).
  int64_t declared_samples() const { return declared_out_; }
  // Up to about n output samples; empty at the end. Fails naming the stream for a sample that
  // is NaN or infinite, a decoding error, or a stream shorter than its header declares.
  std::vector<float> next(size_t n);

 private:
  struct State;
  std::string name_;
  int source_rate_ = 0, rate_ = 0;
  int64_t declared_in_ = -1, declared_out_ = -1;
  std::unique_ptr<State> s_;
};

}  // namespace casg::io
