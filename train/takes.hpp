#pragma once
// The takes of a dataset folder, by layout (train/dataset.hpp describes the layouts): which
// motion, audio and transcript files make each take, and the dataset's own split where it has
// one. Files that cannot make a take are listed in `errors`, one line each.
#include <filesystem>
#include <string>
#include <vector>

#include "train/dataset.hpp"

namespace casg::train {

struct Take {
  std::filesystem::path motion, wav, transcript;  // motion: X.bvh, or X.npz (beat2)
  std::string name;                               // unique in the dataset
  std::string split;  // "train" or "val" from the dataset's split file; empty without one
};

struct TakeList {
  std::string layout;  // "pairs" or "beat2"
  std::vector<Take> takes;
  bool split_file = false;  // the takes' split came from the dataset's own file
  int left_out = 0;         // takes its split file names test or additional
};

// "beat2" when `root` holds smplxflame_30/, else "pairs".
std::string detect_layout(const std::filesystem::path& root);

// Fails (one line naming the folder) when `opt.data` is not a folder, the layout is unknown, or
// beat2's folder or body model is missing.
TakeList find_takes(const PrepareOptions& opt, std::vector<std::string>& errors);

}  // namespace casg::train
