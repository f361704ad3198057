#pragma once
// The two training stages behind one interface, and the loop that drives them (progress bar,
// JSONL log, validation, atomic checkpoints, exact resume). docs/TRAINING.md describes both.
//   stage 1 (SemTrainer, train/sem_trainer.hpp): the SEM VQ-VAE on pose windows
//   stage 2 (GenTrainer, train/gen_trainer.cpp): audio encoder, gesture encoder, cell-state
//           encoder and generator, free-running (or teacher-forced); the SEM is frozen (not in
//           the graph)
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "kernels/context.hpp"
#include "model/casg_model.hpp"
#include "train/checkpoint.hpp"
#include "train/data_parallel.hpp"
#include "train/gen_recipe.hpp"
#include "train/losses.hpp"
#include "train/optimizer.hpp"
#include "train/windows.hpp"

namespace casg::train {

struct TrainOptions {
  int64_t batch = 16;  // windows per step on each rank (the global batch: batch × ranks)
  int64_t window = 0;  // frames per training window (0: the SEM window / 64 for the generator)
  int64_t stride = 0;  // between window starts (0: window / 4)
  uint64_t seed = 1;
  // Validation reads at most this many windows, evenly spaced over the validation part (0: all),
  // so that its cost stays a few batches whatever the dataset's size.
  int64_t val_windows = 1024;
  AdamConfig adam;  // lr, clipping, decay (decay_every 0: one epoch of windows)
  // Stage 1.
  float beta = 0.25f;  // commitment
  float text_weight =
      1.0f;  // cosine to the CLIP embedding (windows with words, when the cache has them)
  int64_t dead_after = 50;  // re-seed codes unused this many steps (0: never)
  // Stage 2 (gen_options sets these and the fields above from a named recipe).
  GenRecipe gen;
};

// Stage 2's options under a named recipe: "casg" (the default), "zeggs" or "paper"
// (docs/TRAINING.md lists every value and its source). Unknown names fail.
TrainOptions gen_options(const std::string& recipe);

// Loss terms by name, in a fixed order ("loss" = the total first).
using Terms = std::vector<std::pair<std::string, double>>;

class Trainer {
 public:
  virtual ~Trainer() = default;
  virtual const char* stage() const = 0;  // "sem" | "gen"
  virtual Terms step() = 0;               // one iteration: forward, backward, clip, Adam
  virtual Terms validate() = 0;           // mean over the validation windows (forward only)
  virtual Terms extra() { return {}; }    // e.g. codebook usage after the last step
  int64_t iteration() const { return iteration_; }
  // Everything needed to continue exactly.
  virtual Checkpoint save_state() = 0;
  virtual void load_state(const Checkpoint& c) = 0;
  // The trained weights into the model (and, for stage 2, the default style), marked trained
  // by the caller.
  virtual void write_back(model::CasgModel& m) = 0;
  // Tests (gradient check): loss terms of a fixed batch (the first `batch` training windows,
  // this iteration's noise) with the current parameters, no optimizer step; with_grads zeroes
  // and fills the ParamSet's gradients. trainable() gives the parameters (refresh() after
  // changing one).
  virtual Terms probe(bool with_grads) = 0;
  virtual class Trainable& trainable() = 0;
  // Tests: stage 2's free-running rollout of the first training window with z = μ, and the
  // inputs it saw, so a test can run generation's modules on the same inputs. feats [F, T + K − 1]
  // (normalised front-end rows with the audio conv's context), style [Dp, Ts], seed [Dp]
  // (normalised), and what the trainer computed from them: audio [A, T], z [S], pred [T, Dpred]
  // denormalised. Stage 1 has none (empty).
  struct Rollout {
    std::vector<float> feats, style, seed, audio, z, pred;
  };
  virtual Rollout probe_rollout() { return {}; }
  // The ranks this trainer's steps and validations span (the loop logs and checkpoints on the
  // root only).
  const DataParallel& data_parallel() const { return dp_; }

 protected:
  int64_t iteration_ = 0;
  DataParallel dp_;
};

std::unique_ptr<Trainer> make_sem_trainer(Context& ctx, model::CasgModel& m, const Cache& cache,
                                          const TrainOptions& o);
std::unique_ptr<Trainer> make_gen_trainer(Context& ctx, model::CasgModel& m, const Cache& cache,
                                          const TrainOptions& o);

struct LoopOptions {
  int64_t iterations = 0;  // stop after this many (total, counting resumed ones); 0: by time
  double minutes = 0;      // stop after this wall time (this run)
  int64_t val_every = 50;  // validation every N iterations (and at 0 and the end)
  int64_t checkpoint_every = 100;
  int64_t log_every = 1;
  std::filesystem::path checkpoint;  // "" = none
  std::filesystem::path log;         // JSONL; appended on resume
  bool resume = false;
  bool progress = true;
};

struct LoopResult {
  Terms first_val, last_val;
  int64_t iterations = 0;
  std::vector<Terms> train_terms;  // per iteration run here (for tests)
};

LoopResult run_training(Trainer& t, const LoopOptions& o);

}  // namespace casg::train
