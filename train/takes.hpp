#pragma once
// The takes of a dataset folder, by layout (train/prepare.hpp describes the layouts): which
// motion, audio and transcript files make each take, and the dataset's own split where it has
// one. Files that cannot make a take are listed in `errors`, one line each.
#include <filesystem>
#include <string>
#include <vector>

#include "train/prepare.hpp"

namespace casg::train {

struct Take {
  std::filesystem::path motion, wav, transcript;  // motion: X.bvh, or X.npz (beat2)
  std::filesystem::path semantic, emotion;        // beat: X.txt, X.csv where the take has them
  std::string name;                               // unique in the dataset
  std::string speaker;                            // beat, beat2: the speaker id; else empty
  std::string split;  // "train" or "val" by the layout's own split; empty without one
};

struct TakeList {
  std::string layout;  // "pairs", "beat" or "beat2"
  std::vector<Take> takes;
  std::string split;  // the layout's own split in words (the takes' `split`); empty: none
  int left_out = 0;   // takes its split file names test or additional
};

// "beat2" when `root` holds smplxflame_30/; "beat" when it holds a speaker folder (a number)
// of takes named after it (<id>_<speaker>_...bvh); else "pairs".
std::string detect_layout(const std::filesystem::path& root);

// Fails (one line naming the folder) when `opt.data` is not a folder, the layout is unknown, or
// beat2's folder or body model is missing.
TakeList find_takes(const PrepareOptions& opt, std::vector<std::string>& errors);

}  // namespace casg::train
