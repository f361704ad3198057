#pragma once
// The rows of one array of a cache clip (train/cache.hpp): owned while `data prepare` builds
// them, read in place from the cache file's memory map once loaded, so a training process holds
// in memory only the windows it is reading (release() after each batch), not the dataset.
#include <algorithm>
#include <memory>
#include <vector>

#include "io/npy.hpp"

namespace casg::train {

class ClipRows {
 public:
  ClipRows() = default;
  ClipRows(std::vector<float> values)  // NOLINT: implicit, so a clip's arrays assign from vectors
      : owned_(std::make_shared<const std::vector<float>>(std::move(values))) {}
  explicit ClipRows(std::shared_ptr<const io::MappedNpy> mapped) : mapped_(std::move(mapped)) {}

  const float* data() const {
    return mapped_ ? mapped_->data() : owned_ ? owned_->data() : nullptr;
  }
  size_t size() const { return mapped_ ? mapped_->size() : owned_ ? owned_->size() : 0; }
  bool empty() const { return size() == 0; }
  const float* begin() const { return data(); }
  const float* end() const { return data() + size(); }
  float operator[](size_t i) const { return data()[i]; }
  bool operator==(const ClipRows& o) const {
    return size() == o.size() && std::equal(begin(), end(), o.begin());
  }
  // The mapped pages read so far leave the resident set (io::MappedFile::release); owned rows stay.
  void release() const {
    if (mapped_) mapped_->release();
  }

 private:
  std::shared_ptr<const std::vector<float>> owned_;
  std::shared_ptr<const io::MappedNpy> mapped_;
};

}  // namespace casg::train
