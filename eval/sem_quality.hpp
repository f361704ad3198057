#pragma once
// The SEM alone, on a cache's windows: how well the frozen VQ-VAE reconstructs motion it did not
// train on, against the window's own mean pose, and how it uses its codebook (issue 12's "SEM
// quality in numbers"). Windows of sem.window frames, one after another, in the cache's
// training or validation part; poses decoded to world positions from the start of each window,
// the reconstruction's root integrated from its own root velocities like the original's. With
// the cache's text rows, windows with the same words are compared by their code sequences.
#include <vector>

#include "kernels/context.hpp"
#include "model/casg_model.hpp"
#include "train/windows.hpp"

namespace casg::eval {

struct SemQuality {
  int windows = 0;
  double error_cm = 0;            // mean |world position − the original's| over frames and joints
  double mean_pose_error_cm = 0;  // the same for every frame the window's mean pose
  double perplexity = 0;          // exp(−Σ p log p) of the codes the windows chose
  int codes_used = 0, codes = 0;  // distinct codes chosen, codebook size (dead: the difference)
  int codes_per_window = 0;       // sem.window / sem.stride
  double code_changes = 0;        // fraction of neighbouring codes in a window that differ
  // Windows with words: code-position agreement of pairs with the same words (the same CLIP
  // row), and of pairs with different words (what agreement is by chance); pairs counted.
  int same_word_pairs = 0, other_pairs = 0;
  double same_word_agreement = 0, other_agreement = 0;
};

// `joints` index the model's skeleton (find_joints); `to_cm` scales its units to centimetres.
SemQuality sem_quality(Context& ctx, const model::CasgModel& m, const train::Cache& cache,
                       bool validation, const std::vector<int>& joints, double to_cm);

}  // namespace casg::eval
