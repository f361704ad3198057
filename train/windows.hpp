#pragma once
// Training windows over a cache's clips: which windows the train and validation parts hold, the
// text embedding a window starts in, and the seeded epoch shuffle that hands them out.
#include <cstdint>
#include <vector>

#include "train/cache.hpp"

namespace casg::train {

// A window: clip index and first frame.
struct Window {
  int clip = 0;
  int64_t start = 0;
};
// Windows of `length` frames every `stride` frames inside the train part [0, val_from) (train)
// or inside the validation part [val_from, frames) (validation).
std::vector<Window> make_windows(const Cache& cache, int64_t length, int64_t stride,
                                 bool validation);
// At most `most` of `windows`, evenly spaced, in order (all of them when most is 0 or more).
std::vector<Window> spread_windows(const std::vector<Window>& windows, int64_t most);

// The CLIP embedding [text_dim] of the text window a window starts in, or nullptr when the
// cache has no text or that window has no words (its zero row).
const float* window_text(const Cache& cache, const Window& w);

// Seeded epoch shuffling: batch k of epoch e is the same on every run and after a resume. The
// position (epoch, cursor) is all the state there is.
class WindowSampler {
 public:
  WindowSampler() = default;
  WindowSampler(std::vector<Window> windows, uint64_t seed);
  // The next `batch` windows (wrapping into the next epoch, reshuffled).
  std::vector<Window> next(int64_t batch);
  int64_t epoch() const { return epoch_; }
  int64_t cursor() const { return cursor_; }
  void seek(int64_t epoch, int64_t cursor);
  size_t size() const { return windows_.size(); }

 private:
  void shuffle();
  std::vector<Window> windows_, order_;
  uint64_t seed_ = 0;
  int64_t epoch_ = 0, cursor_ = 0;
};

}  // namespace casg::train
