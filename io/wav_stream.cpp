#include "io/wav_stream.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.hpp"
#include "io/audio.hpp"

namespace casg::io {

WavStream::WavStream(const std::string& path) : name_(path == "-" ? "stdin" : path) {
  f_.reset(path == "-" ? stdin : std::fopen(path.c_str(), "rb"));
  check(f_ != nullptr, name_ + ": cannot open");
  char riff[12];
  check(read(riff, 12) && std::memcmp(riff, "RIFF", 4) == 0 && std::memcmp(riff + 8, "WAVE", 4) == 0,
        name_ + ": not a RIFF/WAVE file (--stream reads WAV)");
  bool fmt = false;
  for (;;) {
    char hdr[8];
    check(read(hdr, 8), name_ + ": no data chunk");
    uint32_t size;
    std::memcpy(&size, hdr + 4, 4);
    if (std::memcmp(hdr, "fmt ", 4) == 0) {
      // 16, 18 or 40 bytes in every WAV; a size from a hostile header is never allocated.
      check(size >= 16 && size <= 64, name_ + ": fmt chunk of " + std::to_string(size) + " bytes (16-64 expected)");
      std::vector<char> b(size + (size & 1));
      check(read(b.data(), b.size()), name_ + ": truncated fmt chunk");
      uint16_t format, channels, bits;
      std::memcpy(&format, b.data(), 2);
      std::memcpy(&channels, b.data() + 2, 2);
      std::memcpy(&rate_, b.data() + 4, 4);
      std::memcpy(&bits, b.data() + 14, 2);
      if (format == 0xFFFE && size >= 26) std::memcpy(&format, b.data() + 24, 2);
      check(format == 1 || (format == 3 && bits == 32), name_ + ": unsupported WAV encoding (PCM or float32)");
      check(channels >= 1 && (bits == 8 || bits == 16 || bits == 24 || bits == 32), name_ + ": unsupported WAV format");
      check(rate_ >= uint32_t(kMinSampleRate) && rate_ <= uint32_t(kMaxSampleRate),
            name_ + ": sample rate " + std::to_string(rate_) + " Hz is outside " + std::to_string(kMinSampleRate) +
                "-" + std::to_string(kMaxSampleRate) + " Hz");
      float_ = format == 3;
      channels_ = channels;
      bytes_ = bits / 8;
      fmt = true;
    } else if (std::memcmp(hdr, "data", 4) == 0) {
      check(fmt, name_ + ": data before fmt");
      remaining_ = size == 0xFFFFFFFFu || size == 0 ? UINT64_MAX : size;  // 0 / -1: unknown (a pipe)
      return;
    } else {
      skip(uint64_t(size) + (size & 1));  // in blocks: a 4 GiB JUNK size allocates nothing
    }
  }
}

std::vector<float> WavStream::next(size_t n) {
  const size_t frame = size_t(bytes_) * channels_;
  const size_t want = std::min<uint64_t>(n * frame, remaining_ / frame * frame);
  std::vector<unsigned char> raw(want);
  const size_t got = want ? std::fread(raw.data(), 1, want, f_.get()) / frame : 0;
  remaining_ -= got * frame;
  std::vector<float> out(got);
  for (size_t i = 0; i < got; ++i) {
    double s = 0;
    for (int c = 0; c < channels_; ++c) s += sample(raw.data() + i * frame + c * bytes_);
    check(std::isfinite(s), name_ + ": sample " + std::to_string(samples_ + i) + " is not finite");
    out[i] = float(s / channels_);
  }
  samples_ += got;
  return out;
}

bool WavStream::read(void* p, size_t n) { return std::fread(p, 1, n, f_.get()) == n; }

void WavStream::skip(uint64_t n) {
  char block[1 << 16];
  for (; n > 0; n -= std::min<uint64_t>(n, sizeof block))
    check(read(block, size_t(std::min<uint64_t>(n, sizeof block))), name_ + ": truncated chunk");
}

double WavStream::sample(const unsigned char* p) const {
  if (float_) {
    float v;
    std::memcpy(&v, p, 4);
    return v;
  }
  switch (bytes_) {
    case 1: return (p[0] - 128) / 128.0;
    case 2: return int16_t(p[0] | p[1] << 8) / 32768.0;
    case 3: return (int32_t(uint32_t(p[0]) << 8 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 24) >> 8) / 8388608.0;
    default: return int32_t(uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24) / 2147483648.0;
  }
}

}  // namespace casg::io
