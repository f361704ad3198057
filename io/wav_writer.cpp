#include "io/wav_writer.hpp"

#include <bit>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::io {

namespace {

static_assert(std::endian::native == std::endian::little, "WAV is little-endian");

void put_u32(std::string& s, uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); }
void put_u16(std::string& s, uint16_t v) { s.append(reinterpret_cast<const char*>(&v), 2); }

// The 44-byte RIFF header of 16-bit mono PCM; data_bytes 0xFFFFFFFF: length unknown.
std::string wav_header(int sample_rate, uint32_t data_bytes) {
  std::string h = "RIFF";
  put_u32(h, data_bytes == 0xFFFFFFFFu ? 0xFFFFFFFFu : 36 + data_bytes);
  h += "WAVEfmt ";
  put_u32(h, 16);
  put_u16(h, 1);  // PCM
  put_u16(h, 1);  // mono
  put_u32(h, uint32_t(sample_rate));
  put_u32(h, uint32_t(sample_rate) * 2);  // bytes per second
  put_u16(h, 2);                          // bytes per frame
  put_u16(h, 16);
  h += "data";
  put_u32(h, data_bytes);
  return h;
}

}  // namespace

void write_wav(const std::filesystem::path& path, const std::vector<int16_t>& samples,
               int sample_rate) {
  const uint64_t bytes = uint64_t(samples.size()) * 2;
  check(bytes < 0xFFFFFFFFu - 36, path.string() + ": too long for a WAV file (4 GB)");
  std::string out = wav_header(sample_rate, uint32_t(bytes));
  out.append(reinterpret_cast<const char*>(samples.data()), bytes);
  write_file_atomic(path, out);
}

WavStreamOut::WavStreamOut(std::FILE* out, std::string name, int sample_rate)
    : out_(out), name_(std::move(name)) {
  const std::string h = wav_header(sample_rate, 0xFFFFFFFFu);
  check(std::fwrite(h.data(), 1, h.size(), out_) == h.size() && std::fflush(out_) == 0,
        name_ + ": cannot write the audio (closed pipe or full disk)");
}

void WavStreamOut::write(const int16_t* samples, size_t n) {
  check(std::fwrite(samples, 2, n, out_) == n && std::fflush(out_) == 0,
        name_ + ": cannot write the audio (closed pipe or full disk)");
}

}  // namespace casg::io
