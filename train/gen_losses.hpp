#pragma once
// Stage 2's loss terms (train/gen_trainer), each logged: L1 or MSE per feature group of the
// prediction layout (root velocity, root angular velocity, positions, rotations, velocities,
// angular velocities), in raw units by default; finite differences of the local positions and
// rotations; the integrated root against the recorded one; character-space joints after forward
// kinematics (positions, rotations, velocities, angular velocities and their differences;
// train/forward_kinematics); the MAE of accelerations; KL(style ‖ N(0, I)) with an annealed
// weight. The recipe (train/gen_recipe) weighs them; a term weighed 0 is not computed. With the
// mdn head the prediction is a mixture and its one frame term is the recording's negative
// log-likelihood under it (kernels/mdn), beside the KL.
#include <utility>
#include <vector>

#include "kernels/context.hpp"
#include "model/statistics.hpp"
#include "motion/features.hpp"
#include "train/forward_kinematics.hpp"
#include "train/gen_batch.hpp"
#include "train/gen_recipe.hpp"
#include "train/trainer.hpp"

namespace casg::train {

class GenLosses {
 public:
  // The logged terms, in the loss tensor's order (terms() adds their sum as "loss").
  enum Term {
    kRootVel,
    kRootVrt,
    kLpos,
    kLrot,
    kLvel,
    kLvrt,
    kLdvl,
    kLdvt,
    kRootPos,
    kRootRot,
    kCpos,
    kCrot,
    kCvel,
    kCvrt,
    kCdvl,
    kCdvt,
    kAccel,
    kKl,
    kNll,
    kToken,
    kTerms
  };

  // mixtures: the mdn head's K (0: a regression head).
  GenLosses(Context& ctx, const GenRecipe& r, const motion::FeatureLayout& lay,
            const model::ModelStatistics& stats, float dt, const ForwardKinematics& fk,
            int64_t mixtures);

  // What a batch must hold for these terms.
  GenBatchParts batch_parts() const;
  // Every term of pred [T, B, Dpred] (normalised; the mdn head: its mixtures [T, B, Dout]) and
  // stats [B, 2S] into loss [kTerms];
  // gradients accumulated into dpred and dstats when given.
  void compute(const GenBatch& b, const Tensor& pred, const Tensor& stats, int64_t iteration,
               Tensor& loss, Tensor* dpred, Tensor* dstats) const;
  Terms terms(const std::vector<float>& loss) const;

 private:
  using TermWeights = std::vector<std::pair<Term, Tensor>>;
  void make_weights();
  Tensor group_weights(const std::vector<std::string>& groups, float lambda, bool squared) const;
  void distance(const Tensor& p, const Tensor& t, Tensor& loss, Tensor* g,
                const LossOptions& lo) const;
  void raw_losses(const GenBatch& b, const Tensor& pred, Tensor& loss, Tensor* dpred) const;
  void root_losses(const GenBatch& b, const Tensor& raw, Tensor& loss, Tensor* draw) const;
  void fk_losses(const GenBatch& b, const Tensor& raw, Tensor& loss, Tensor* draw) const;

  Context& ctx_;
  GenRecipe r_;
  motion::FeatureLayout lay_;
  std::vector<float> out_std_;
  float dt_;
  const ForwardKinematics& fk_;
  int64_t mixtures_;
  Tensor out_std_t_, out_mean_t_;
  // Per-feature weights of each term weighed above 0: frame, difference and acceleration terms
  // over the prediction, the character-space ones over forward kinematics' rows.
  TermWeights frame_terms_, diff_terms_, accel_terms_, fk_terms_, fk_diff_terms_;
};

}  // namespace casg::train
