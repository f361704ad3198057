#pragma once
// Feature clips on disk: F.npy holds float32 [frames, dims] (C order) and F.json beside it
// describes the layout, so another tool (numpy, the trainer) can read F.npy alone:
//   {"format": "casg-motion-features", "version": 1, "layout": "encoder", "joints": 75,
//    "dims": 1131, "frames": 2065, "fps": 30, "frame_time": 0.0333.., "root_joint": "Spine2",
//    "direction_joint": "Hips", "root_start": {"position": [x,y,z], "rotation": [w,x,y,z]},
//    "joint_names": [...], "groups": [{"name", "offset", "size", "per_joint"}...], "source"}
// root_start is the root at frame 0, so an encoder-layout clip decodes in its original place.
#include <filesystem>
#include <string>
#include <vector>

#include "motion/features.hpp"

namespace casg::motion {

std::filesystem::path sidecar_path(const std::filesystem::path& npy);  // F.npy -> F.json

void save_features(const std::filesystem::path& npy, const FeatureClip& clip,
                   const Skeleton& skeleton, const std::string& source = "");

struct LoadedFeatures {
  FeatureClip clip;
  bool has_sidecar = false;
  std::vector<std::string> joint_names;  // from the sidecar, empty without one
};

// The array must be float32 or float64 and finite (fails naming the frame and feature).
// Without a sidecar the layout is inferred from the width for `joints` joints, the frame time
// is `fallback_frame_time` and the root starts at the origin facing +Z.
LoadedFeatures load_features(const std::filesystem::path& npy, int joints,
                             double fallback_frame_time);

}  // namespace casg::motion
