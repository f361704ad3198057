#pragma once
// FGD's motion feature extractor (docs/EVAL_EXTRACTOR.md): BEAT (2022)'s convolutional motion
// autoencoder (HalfEmbeddingNet = PoseEncoderConv + PoseDecoderConv), trained on a training
// cache's motion with casg's own kernels, and its encoder as the embedding of a BVH motion.
//
// Input: windows of `window` frames of per-frame features taken from motion/features.hpp's
// encoder layout (the cache's CacheClip::pose for training, motion::encode_features of the BVH
// when embedding: one function, so both see the same numbers), normalised with the cache's
// input statistics, time along the last axis ([windows, dims, window], pose dims as channels).
//
// An extractor directory (written to DIR.tmp.<pid>, renamed to DIR when whole):
//   config.json          format "casg-extractor": sizes, feature choice, frame rate, the
//                        skeleton's joint names, the normalisation (mean, std per input feature)
//                        and how it was trained (cache, iterations, final losses)
//   model.safetensors    every weight, F32, PyTorch layouts (Conv1d [out, in, k], Linear
//                        [out, in]); docs/EVAL_EXTRACTOR.md lists the names
//   train-extractor.jsonl  the training log (train_extractor only)
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "io/output_dir.hpp"
#include "kernels/context.hpp"
#include "model/weights_init.hpp"
#include "motion/bvh.hpp"

namespace casg::eval {

// What makes a directory an extractor (config.json's format): what train-extractor --overwrite
// may replace.
inline const io::OutputDirRule kExtractorDir{"extractor", "config.json", "casg-extractor"};

// Which encoder-layout columns feed the network.
enum class ExtractorFeatures {
  root_rotations,  // root_velocity, root_angular_velocity, rotations (6 + 6J): BEAT's choice
                   // (joint rotations) plus the root's travel and turn
  encoder,         // the whole encoder layout (6 + 15J)
};
std::string features_name(ExtractorFeatures f);  // "root+rotations" | "encoder"
// Fails naming the accepted names.
ExtractorFeatures features_from_name(const std::string& name);

struct ExtractorConfig {
  int window = 34, stride = 10;  // frames per window, frames between windows (BEAT)
  int channels = 128;            // C: encoder convs C, 2C, 2C, C; Linear 4C, 2C (BEAT 300)
  int latent = 64;               // the embedding's width (BEAT 300)
  int decoder_channels = 32;  // the decoder's Linear output is viewed as [this, window] (BEAT 37)
  ExtractorFeatures features = ExtractorFeatures::root_rotations;
  // Of the training data (set by train_extractor from the cache).
  double fps = 30;
  int joints = 0;

  int input_dims() const;                  // the features' width for `joints` joints
  std::vector<int> input_columns() const;  // their columns in the encoder layout
  // Every length the window runs through is >= 1 and the sizes are positive; fails naming the
  // first that is not.
  void validate() const;
};

struct Extractor {
  std::filesystem::path dir;  // where it was loaded from (empty: built in memory)
  ExtractorConfig config;
  std::vector<std::string> joints;  // the training skeleton's joint names, in file order
  std::vector<float> mean, std;     // per input feature: x_norm = (x - mean) / std
  model::HostParams params;         // the weights by name, PyTorch layouts
  nlohmann::json training;          // how it was trained (config.json's "training"), or null
};

struct ExtractorTrainOptions {
  ExtractorConfig config;  // window, stride, sizes, features (fps and joints come from the cache)
  int64_t iterations = 0;  // stop after this many; both 0: default_iterations
  double minutes = 0;      // stop after this wall time
  int64_t batch = 32;
  float lr = 1.2e-4f;                  // BEAT
  float beta1 = 0.5f, beta2 = 0.999f;  // BEAT
  float delta_weight = 0.1f;           // weight of the frame-difference MSE (BEAT 0.1)
  uint64_t seed = 1;
  std::string device = "cpu";  // "cpu" | "vulkan"
  int64_t val_every = 50;
  bool verbose = true;     // progress bar on stderr
  bool overwrite = false;  // replace an extractor already at the output directory
  static constexpr int64_t default_iterations = 600;
};

struct ExtractorTrainReport {
  double train_loss = 0, val_loss = 0;  // over every training / validation window at the end
  int64_t iterations = 0;
  double seconds = 0;  // the training loop's wall time
};

// Trains on the cache's training windows (train::make_windows, window/stride of the config),
// validates on its validation windows, and writes DIR as io/output_dir.hpp says (refused before
// training unless DIR is new or, with options.overwrite, an extractor; whole or not at all). Logs
// every iteration's loss terms and the validation every val_every to DIR/train-extractor.jsonl
// (train/loop.cpp's format).
ExtractorTrainReport train_extractor(const std::filesystem::path& cache_dir,
                                     const std::filesystem::path& out_dir,
                                     const ExtractorTrainOptions& options);

// Writes config.json and model.safetensors into `dir` (created; each file atomically).
void save_extractor(const Extractor& e, const std::filesystem::path& dir);
// Errors name the file (and the tensor).
Extractor load_extractor(const std::filesystem::path& dir);

// [windows, latent] features of frames [first, end) of `motion`: windows of config.window frames
// starting every config.stride frames from `first`, (end - first - window) / stride + 1 of them
// (BEAT's test), on the context's backend. The motion must be on the training skeleton (joint
// names and count), at the training frame rate, and [first, end) must hold at least one window;
// otherwise a one-line casg::Error names `source` (the motion's file) and the extractor.
Eigen::MatrixXd embed_motion(const Extractor& extractor, const motion::Motion& motion, int first,
                             int end, Context& ctx, const std::string& source = "motion");

}  // namespace casg::eval
