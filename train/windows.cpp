#include "train/windows.hpp"

#include <algorithm>
#include <random>

#include "core/error.hpp"

namespace casg::train {

const float* window_text(const Cache& cache, const Window& w) {
  const int64_t E = cache.text_dim;
  if (E == 0) return nullptr;
  const ClipRows& text = cache.clips[size_t(w.clip)].text;
  const int64_t rows = int64_t(text.size()) / E;
  if (rows == 0) return nullptr;
  const float* row = text.data() + std::min(w.start / cache.text_stride, rows - 1) * E;
  return std::any_of(row, row + E, [](float v) { return v != 0.0f; }) ? row : nullptr;
}

std::vector<Window> spread_windows(const std::vector<Window>& windows, int64_t most) {
  const int64_t n = int64_t(windows.size());
  if (most <= 0 || most >= n) return windows;
  std::vector<Window> out;
  for (int64_t k = 0; k < most; ++k) out.push_back(windows[size_t(k * n / most)]);
  return out;
}

std::vector<Window> make_windows(const Cache& cache, int64_t length, int64_t stride,
                                 bool validation) {
  std::vector<Window> w;
  stride = std::max<int64_t>(stride, 1);
  for (size_t i = 0; i < cache.clips.size(); ++i) {
    const CacheClip& c = cache.clips[i];
    const int64_t lo = validation ? c.val_from : 0, hi = validation ? c.frames : c.val_from;
    for (int64_t s = lo; s + length <= hi; s += stride) w.push_back({int(i), s});
  }
  return w;
}

WindowSampler::WindowSampler(std::vector<Window> windows, uint64_t seed)
    : windows_(std::move(windows)), seed_(seed) {
  check(!windows_.empty(), "data: no training windows (clips shorter than the window?)");
  shuffle();
}

void WindowSampler::shuffle() {
  order_ = windows_;
  std::mt19937_64 rng(seed_ * 0x9E3779B97F4A7C15ull + uint64_t(epoch_));
  std::shuffle(order_.begin(), order_.end(), rng);
}

std::vector<Window> WindowSampler::next(int64_t batch) {
  std::vector<Window> out;
  while (int64_t(out.size()) < batch) {
    if (cursor_ >= int64_t(order_.size())) {
      ++epoch_;
      cursor_ = 0;
      shuffle();
    }
    out.push_back(order_[size_t(cursor_++)]);
  }
  return out;
}

void WindowSampler::seek(int64_t epoch, int64_t cursor) {
  check(epoch >= 0 && cursor >= 0 && cursor <= int64_t(order_.size()),
        "data position (epoch " + std::to_string(epoch) + ", cursor " + std::to_string(cursor) +
            ") is outside the " + std::to_string(order_.size()) +
            " training windows (a damaged checkpoint, or another cache's)");
  epoch_ = epoch;
  cursor_ = cursor;
  shuffle();
}

}  // namespace casg::train
