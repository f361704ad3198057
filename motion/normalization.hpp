#pragma once
// Feature normalisation statistics: x_norm = (x - mean) / std, per dimension.
//   PerDimension: std of each dimension on its own (ZeroEGGS' output statistics).
//   Grouped:      one std for every dimension of a feature group (positions, rotations, ...),
//                 the std of all the group's values taken together, as numpy's group.std()
//                 (ZeroEGGS' input statistics). The mean stays per dimension in both modes.
// epsilon is added to every std so constant dimensions (bone offsets) do not divide by zero.
// Statistics accumulate over many clips; each clip's first and last `skip` frames are left
// out (their velocities are extrapolated).
#include <filesystem>
#include <string>
#include <vector>

#include "motion/features.hpp"

namespace casg::motion {

enum class StdMode { PerDimension, Grouped };

struct NormStats {
  std::vector<float> mean, std;
  StdMode mode = StdMode::PerDimension;
  double epsilon = 1e-10;
  std::string layout;  // "encoder" | "prediction" | "" when not a motion layout
  int dims() const { return static_cast<int>(mean.size()); }
};

class StatsAccumulator {
 public:
  explicit StatsAccumulator(FeatureLayout layout, int skip = 2);
  void add(const float* data, int frames);  // one clip, frames * layout.dims
  void add(const FeatureClip& clip) { add(clip.data.data(), clip.frames); }
  int64_t count() const { return count_; }
  NormStats finish(StdMode mode, double epsilon = 1e-10) const;

 private:
  FeatureLayout layout_;
  int skip_;
  int64_t count_ = 0;
  std::vector<double> sum_, sum_sq_;
};

void normalize(float* data, int frames, const NormStats& stats);
void denormalize(float* data, int frames, const NormStats& stats);

// JSON file {"format": "casg-norm-stats", "version": 1, "mode", "epsilon", "layout", "dims",
// "mean": [...], "std": [...]}; floats are written exactly. Saved atomically.
void save_stats(const std::filesystem::path& path, const NormStats& stats);
NormStats load_stats(const std::filesystem::path& path);

}  // namespace casg::motion
