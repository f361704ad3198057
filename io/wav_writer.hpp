#pragma once
// 16-bit PCM mono WAV out: a whole file (atomically, io/atomic_file.hpp), or a stream whose
// header declares no length (0xFFFFFFFF, as ffmpeg and sox write to a pipe), which
// io::AudioStream reads as "length unknown".
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace casg::io {

void write_wav(const std::filesystem::path& path, const std::vector<int16_t>& samples,
               int sample_rate);

// Samples appended to an open stream (stdout) as they come, after a header of unknown length.
class WavStreamOut {
 public:
  WavStreamOut(std::FILE* out, std::string name, int sample_rate);
  void write(const int16_t* samples, size_t n);  // flushed; fails naming the stream

 private:
  std::FILE* out_;
  std::string name_;
};

}  // namespace casg::io
