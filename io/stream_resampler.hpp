#pragma once
// Audio resampled chunk by chunk with libsoxr's HQ recipe, carried across chunks: the samples,
// all chunks together, equal io::resample's for the whole clip, with its length, ceil(n * out /
// in). io::AudioStream (a file or pipe) and `casg say --stream` (espeak-ng's blocks) use it.
#include <cstdint>
#include <string>
#include <vector>

typedef struct soxr* soxr_t;

namespace casg::io {

class StreamResampler {
 public:
  StreamResampler(int in_rate, int out_rate, std::string name);  // name: for errors
  ~StreamResampler();
  StreamResampler(const StreamResampler&) = delete;
  StreamResampler& operator=(const StreamResampler&) = delete;

  // What n more input samples release (soxr holds back its filter's delay until finish()).
  std::vector<float> push(const float* in, size_t n);
  // The held-back tail, and io::resample's length made exact (soxr may give a sample less).
  std::vector<float> finish();

 private:
  std::string name_;
  int in_rate_, out_rate_;
  soxr_t soxr_ = nullptr;  // null when the rates agree
  int64_t in_ = 0, out_ = 0;
};

}  // namespace casg::io
