#pragma once
// Preparation (docs/TRAINING.md "Data"): `casg data prepare` turns a dataset folder into a
// cache (train/cache.hpp) that training reads without decoding anything again.
//
// Layouts (PrepareOptions::layout; left empty: beat2 when the folder has smplxflame_30/, beat
// when it has speaker folders, else pairs; train/takes.hpp), takes sorted by path:
//   pairs  every X.bvh with a sibling X.wav, recursively (ZEGGS: .bvh + .wav pairs); a
//          transcript X.TextGrid / X.json / X.txt beside it is optional.
//   beat   BEAT v0.2.1: speaker folders <id>/<id>_<speaker>_<type>_<a>_<b>.bvh (any rate,
//          resampled) + .wav, the TextGrid its transcript (BEAT's .json is the face, its .txt
//          the semantic labels), X.txt and X.csv its semantic score and emotion per frame
//          (train/beat_labels.hpp, into clips/<i>.labels.npy); train_test_split.csv as beat2's,
//          else every 10th take of each speaker validates; `speakers` keeps those folders.
//   beat2  BEAT2 as published: smplxflame_30/X.npz (SMPL-X motion, motion/smplx.hpp, on the
//          skeleton of the body model `smplx_model`) + wave16k/X.wav, textgrid/X.TextGrid
//          optional; train_test_split.csv (id,type), when present, gives the split: train takes
//          train, val takes validate, test and additional takes stay out of the cache (counted).
//          Takes are named <speaker id>_<speaker>_...: `speakers` keeps those ids only.
//
// Split: val_from is the first validation frame of a clip: by file (every n-th take, whole) or,
// with val_seconds, the last seconds of every take. Mirrored copies inherit their source's split.
// Time-scaled copies (clips/<i>[_mirror]_x<speed>.*) resample the training part of a take: the
// motion with slerp, the mel and WavLM rows linearly (a pitch-keeping stretch; WavLM is not run
// again on stretched audio); the text windows hold the words of their source time.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "model/config.hpp"

namespace casg::train {

// The fewest frames a take must have to enter the cache, and a take's training part to make
// time-scaled copies or to add to the statistics: a quarter second at 30 fps, under every window
// models train on by default (the SEM's 32 frames, the generator's 64; the tests' tiny SEM's 8),
// so a shorter part would train nothing and only sway the statistics with a few frames'
// velocities. A floor, not a tuned value.
constexpr int64_t kMinTakeFrames = 8;

struct PrepareOptions {
  std::filesystem::path data, out;
  std::string layout;                 // "pairs", "beat", "beat2"; empty: detected
  std::filesystem::path smplx_model;  // SMPLX_*.npz, for beat2
  std::vector<std::string> speakers;  // beat, beat2: the speaker ids to keep; empty: all
  double fps = 30.0;
  bool mirror = true;
  // Speed factors of the copies (ZeroEGGS: 0.9 and 1); 1 is the take as recorded. Other speeds
  // are made of each take's training part and hold no validation frames.
  std::vector<double> time_scales{1.0};
  // The validation split, the first one set: the last val_seconds of every take, every
  // val_every-th take whole, the last val_fraction of every take. None set: the dataset's own
  // split file (beat2), else every 10th take when there are at least 10, else the last 10 % of
  // every take.
  double val_seconds = 0;
  int val_every = 0;
  double val_fraction = 0;
  std::filesystem::path clip_dir;        // CLIP text model; empty: no text embeddings
  std::filesystem::path clip_tokenizer;  // default: the model's own, else the bundled data/clip
  int text_window = 32, text_stride = 16;
  std::filesystem::path wavlm_dir;  // WavLM model; empty: no high-level audio features
  int wavlm_layer = -1;             // hidden state (negative: from the end)
  bool wavlm_on_cpu = false;        // the CPU backend instead of Vulkan
  bool overwrite =
      false;  // replace a cache already at `out` (never anything else: io/output_dir.hpp)
  // Continue the preparation an earlier run (same options, same takes) left unfinished in
  // `out`.partial: its finished takes are kept, the rest done (train/prepare_journal.hpp).
  bool resume = false;
  bool verbose = true;
};

constexpr int kDefaultValEvery = 10;
constexpr double kDefaultValFraction = 0.1;

struct PrepareReport {
  int takes = 0, clips = 0, skipped = 0;  // clips: every copy written (mirrors, speeds)
  std::string split;                      // the validation split used, in words
  int64_t frames = 0;
  std::vector<std::string> errors;  // one line per skipped file
};

// Fails unless every speed lies in [0.5, 2] and none repeats.
void check_time_scales(const std::vector<double>& scales);

// The audio/motion parameters come from `model` (fps overridden by opt.fps). opt.out follows
// io/output_dir.hpp: refused before any work unless it is new or (with opt.overwrite) a cache.
PrepareReport prepare_cache(const PrepareOptions& opt, const model::ModelConfig& model);

}  // namespace casg::train
