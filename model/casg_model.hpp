#pragma once
// A CASG model directory (docs/MODEL.md):
//   config.json        ModelConfig (model/config.hpp)
//   model.safetensors  every parameter by its PyTorch-style name (model/weights_init.hpp) plus
//                      the normalisation statistics (norm.input.*, norm.output.*) and the
//                      default style (style.default), all F32 except the GEMV weights of a
//                      model `casg quantize` wrote (F16, or I8 + scales: model/quantize.hpp)
//   skeleton.bvh       the hierarchy generated motion uses (one frame: the rest pose)
// load_model checks every file and tensor (names and shapes) and fails with one line naming the
// file and what is wrong; save_model writes each file atomically.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "kernels/context.hpp"
#include "model/audio_encoder.hpp"
#include "model/config.hpp"
#include "model/generator.hpp"
#include "model/gesture_encoder.hpp"
#include "model/sem.hpp"
#include "model/weights_init.hpp"
#include "motion/bvh.hpp"

namespace casg::model {

struct CasgModel {
  std::filesystem::path dir;
  ModelConfig config;
  HostParams params;
  motion::Skeleton skeleton;
  double bvh_frame_time = 1.0 / 30.0;
  std::vector<double> rest_pose;  // one BVH frame of channel values
};

// Seeded random weights on `skeleton_bvh`'s skeleton (joints taken from it), marked untrained.
// Statistics come from the BVH's frames when it has at least 8 (the skeleton file is usually a
// real clip), else mean 0 / std 1.
CasgModel init_model(ModelConfig config, const motion::Motion& skeleton_bvh, uint64_t seed);
CasgModel load_model(const std::filesystem::path& dir);
// A new config for the model (`train gen --head`): the tensors whose shape it changes, or that
// it adds, start from `seed`'s initialisation; every other tensor keeps its trained values.
void reconfigure(CasgModel& m, const ModelConfig& config, uint64_t seed);
void save_model(const std::filesystem::path& dir, const CasgModel& m);
// A new model written over an old one (init --overwrite, train sem --overwrite) starts without
// the old one's training state: its train-*.ckpt would resume the wrong model and its *.jsonl
// logs would be read as this one's. Removes them from `dir`, naming the one that cannot go.
void remove_training_state(const std::filesystem::path& dir);

// Same joints (names, order, parents) as the model's skeleton, or an error naming `what`.
void check_same_skeleton(const CasgModel& m, const motion::Skeleton& s, const std::string& what);

// Every module's weights on one backend.
struct PackedModel {
  const CasgModel* model = nullptr;
  AudioEncoderWeights audio;
  GestureEncoderWeights gesture;
  GeneratorWeights generator;
  SemWeights sem;
  std::vector<float> stats;  // in_mean | in_std | out_mean | out_std
  std::vector<float> default_style;
};
PackedModel pack_model(Context& ctx, const CasgModel& m);

}  // namespace casg::model
