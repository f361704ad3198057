#pragma once
// Stage 2's adversarial term (issue 30 (c); docs/TRAINING.md "The adversarial term"): a
// discriminator D (model/discriminator) learns to tell the recorded windows from the
// generated ones, each with its audio beside it, and the generator is pushed towards what D
// takes for recorded. Least-squares GAN (kernels/lsgan), as Ginosar et al. 2019 and Yoon et al.
// 2020 train theirs:
//   D:  (D(real) − 1)² + D(fake)²   (means over the patch scores; fake detached)
//   G:  w · (D(fake) − 1)²          (its gradient through D into the prediction)
// D sees the normalised prediction layout, every group: z-scores put the groups on one scale,
// and the velocities, whose size is what an L1 loss shrinks first (issue 30's speed ratio), are
// groups of it. The audio is the window's normalised front-end rows (data: stable while the audio
// encoder trains, and no gradient flows into it).
//
// This owns D's weights and gradients (a Trainable of its own, outside the generator's: D's
// step clips and decays apart from it) and its own Adam. Its tensors are training state only:
// the checkpoint holds them ("discriminator.*", Adam's as "adversary.adam.*"), and the model
// folder's MODEL/train_state/discriminator.safetensors (a checkpoint file), which a later `train
// gen` of that model starts from; model.safetensors never holds them, and `casg generate`
// neither reads nor needs that file.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "kernels/context.hpp"
#include "model/discriminator.hpp"
#include "train/checkpoint.hpp"
#include "train/data_parallel.hpp"
#include "train/optimizer.hpp"
#include "train/trainable.hpp"
#include "train/trainer.hpp"

namespace casg::train {

class Adversary {
 public:
  // The logged terms, in loss()'s order: D's loss and the generator's weighted term.
  enum Term { kAdvD, kAdvG, kTerms };

  // motion: the prediction layout's width; audio: the front-end rows' (F); window: the training
  // windows' frames (at least D's patch, or an error naming --window). D starts from
  // model_dir's training-state file when there is one of this shape, else from `seed` (the
  // training seed). adam: its settings (the generator's); train_windows, batch: its decay epoch.
  Adversary(Context& ctx, const DataParallel& dp, int64_t motion, int64_t audio, int64_t window,
            float weight, uint64_t seed, const AdamConfig& adam, int64_t train_windows,
            int64_t batch, const std::filesystem::path& model_dir);

  // One training step's part, recorded into the context's sequence. real, fake [T, B, Dpred]
  // (normalised prediction layout: the recorded window and the generated one); feats [B, F, T +
  // 2p]: the window's front-end rows with p frames of context each side (train/gen_batch's),
  // whose centre T frames D reads. With train_d, first one Adam step of D. Then D scores fake
  // again, and when dfake is not null, dfake += w · d/dfake (D(fake) − 1)². loss() holds both
  // terms afterwards.
  void step(const Tensor& real, const Tensor& fake, const Tensor& feats, bool train_d,
            Tensor* dfake);
  const Tensor& loss() const { return loss_; }
  // "adv_d" and "adv_g" appended to `t`, and the generator's term added into its total ("loss",
  // first), read from loss().
  void add_terms(Terms& t, const std::vector<float>& loss) const;

  void save(Checkpoint& c);
  void load(const Checkpoint& c);  // a checkpoint without D's tensors is an error naming them
  // D and its Adam into MODEL/train_state/discriminator.safetensors.
  void write(const std::filesystem::path& model_dir);

 private:
  // [T, B, D] <-> [B, D, T].
  Tensor channels_first(const Tensor& x) const;

  Context& ctx_;
  const DataParallel& dp_;
  float weight_;
  model::DiscriminatorShape shape_;
  model::DiscriminatorWeights d_;
  Trainable tr_;
  Adam adam_;
  Tensor loss_;
};

// Where `train gen` keeps D in a model folder.
std::filesystem::path discriminator_state_path(const std::filesystem::path& model_dir);

}  // namespace casg::train
