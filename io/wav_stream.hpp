#pragma once
// A WAV read incrementally from a file or stdin ("-"), for `casg generate --stream`: PCM
// 8/16/24/32-bit or float32, channels averaged. No resampler state is carried, so the stream
// must be at the model's rate. Hostile headers allocate nothing: the fmt chunk is 16-64 bytes,
// other chunks are skipped in blocks, a data size of 0 or 0xFFFFFFFF means "until the end"
// (a pipe).
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace casg::io {

class WavStream {
 public:
  explicit WavStream(const std::string& path);  // "-": stdin

  int rate() const { return int(rate_); }
  const std::string& name() const { return name_; }
  // Up to n mono samples; empty at the end. A NaN or infinite sample is an error.
  std::vector<float> next(size_t n);

 private:
  bool read(void* p, size_t n);
  void skip(uint64_t n);
  double sample(const unsigned char* p) const;

  struct Closer {  // a member, so a header the constructor refuses still closes the file
    void operator()(FILE* f) const {
      if (f != stdin) std::fclose(f);
    }
  };
  std::string name_;
  std::unique_ptr<FILE, Closer> f_;
  uint32_t rate_ = 0;
  int channels_ = 1, bytes_ = 2;
  bool float_ = false;
  uint64_t samples_ = 0;  // read so far, for messages
  uint64_t remaining_ = 0;
};

}  // namespace casg::io
