#include "io/stream_resampler.hpp"

#include <soxr.h>

#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace casg::io {

StreamResampler::StreamResampler(int in_rate, int out_rate, std::string name)
    : name_(std::move(name)), in_rate_(in_rate), out_rate_(out_rate) {
  if (in_rate_ == out_rate_) return;
  const soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
  const soxr_quality_spec_t quality = soxr_quality_spec(SOXR_HQ, 0);
  soxr_error_t err = nullptr;
  soxr_ = soxr_create(in_rate_, out_rate_, 1, &err, &io, &quality, nullptr);
  check(err == nullptr && soxr_ != nullptr, name_ + ": libsoxr cannot start: " + (err ? err : ""));
}

StreamResampler::~StreamResampler() {
  if (soxr_) soxr_delete(soxr_);
}

std::vector<float> StreamResampler::push(const float* in, size_t n) {
  in_ += int64_t(n);
  std::vector<float> out;
  if (!soxr_) {
    out.assign(in, in + n);
  } else {
    out.resize(size_t(std::ceil(double(n) * out_rate_ / in_rate_)) + 4096);
    size_t used = 0, made = 0;
    const soxr_error_t err = soxr_process(soxr_, in, n, &used, out.data(), out.size(), &made);
    check(err == nullptr, name_ + ": libsoxr failed: " + (err ? err : ""));
    out.resize(made);
  }
  out_ += int64_t(out.size());
  return out;
}

std::vector<float> StreamResampler::finish() {
  std::vector<float> out;
  while (soxr_) {  // a null input flushes the filter
    std::vector<float> tail(4096);
    size_t made = 0;
    const soxr_error_t err =
        soxr_process(soxr_, nullptr, 0, nullptr, tail.data(), tail.size(), &made);
    check(err == nullptr, name_ + ": libsoxr failed: " + (err ? err : ""));
    if (made == 0) break;
    out.insert(out.end(), tail.begin(), tail.begin() + long(made));
  }
  const int64_t total = int64_t(std::ceil(double(in_) * out_rate_ / in_rate_));
  out.resize(size_t(std::max<int64_t>(0, total - out_)), 0.0f);
  out_ += int64_t(out.size());
  return out;
}

}  // namespace casg::io
