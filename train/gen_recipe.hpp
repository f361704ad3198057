#pragma once
// Stage 2's recipe: how the generator is rolled out in training, what its losses compare and how
// they weigh, the KL schedule and the optimiser's settings. A named recipe sets every value;
// options on the command line override single ones. docs/TRAINING.md says where each value
// comes from (ZeroEGGS' ZEGGS/train.py, the paper) and what each measured.
#include <cstdint>
#include <string>
#include <vector>

namespace casg::train {

enum class Distance { l1, mse };

// One weight per logged loss term. The frame terms compare the prediction with the recording
// over the named feature groups of the prediction layout; "accel" is the MAE of second
// differences over accel_groups.
struct GenLossWeights {
  float root_vel = 0.1f;   // root_velocity (ZeroEGGS loss_root_vel)
  float root_vrt = 5.0f;   // root_angular_velocity (loss_root_vrt)
  float lpos = 15.0f;      // positions (loss_lpos)
  float lrot = 15.0f;      // rotations, 2-axis (loss_lrot)
  float lvel = 10.0f;      // velocities (loss_lvel)
  float lvrt = 7.0f;       // angular_velocities (loss_lvrt)
  float root_pos = 0.1f;   // the integrated root position against the recorded one (loss_root_pos)
  float root_rot = 10.0f;  // the integrated root rotation, 2-axis (loss_root_rot)
  float accel = 1.0f;      // MAE of accelerations (the paper's term)
  std::vector<std::string> accel_groups{"positions", "rotations"};
  // Finite differences / dt of the local positions and rotations (loss_ldvl, loss_ldvt).
  float ldvl = 7.0f, ldvt = 8.0f;
  // Character space, after forward kinematics (train/forward_kinematics.hpp): joint positions,
  // rotation matrices, velocities and angular velocities (loss_cpos, crot, cvel, cvrt), and the
  // finite differences / dt of the positions and matrices (loss_cdvl, loss_cdvt).
  float cpos = 0.1f, crot = 3.0f, cvel = 0.06f, cvrt = 1.25f;
  float cdvl = 0.06f, cdvt = 1.25f;
  float token = 1.0f;  // the token head's cross-entropy (computed by the trainer, not here)
  // The adversarial term (train/adversary: a discriminator trained beside the generator, LSGAN);
  // 0: off, nothing computed. Beyond the paper and ZeroEGGS (issue 30 (c)).
  float adversarial = 0.0f;
  bool fk_terms() const {
    return cpos > 0 || crot > 0 || cvel > 0 || cvrt > 0 || cdvl > 0 || cdvt > 0;
  }
  bool root_terms() const { return root_pos > 0 || root_rot > 0; }
};

// KL weight at an iteration: min(cap, top / (1 + exp(−rate · (iteration − center)))), ZeroEGGS'
// logistic anneal; rate 0 means `cap` from the first iteration. The KL itself sums over the
// latent dims (losses.hpp), so ZeroEGGS' weights on a mean over its 64 dims are divided by 64.
struct KlSchedule {
  float cap = 0.2f / 64.0f;
  float top = 1.0f / 64.0f;
  float center = 0.0f;
  float rate = 0.0f;
  float at(int64_t iteration) const;
};

struct GenRecipe {
  // The generator's output (model/config.hpp generator.head): empty keeps the model's;
  // "regression" predicts the pose (the frame terms below compare it with the recording);
  // "mdn" predicts a mixture of `mixtures` Gaussians over it, trained by the recording's
  // negative log-likelihood alone, teacher-forced (a sample has no gradient to feed back), and
  // sampled at generation; "tokens" adds a SEM code to the input and a Linear predicting it.
  // Switching re-initialises the tensors whose shapes change (model::reconfigure).
  std::string head;
  int mixtures = 4;
  // Frame t's input pose: the recorded pose t − 1 (teacher forcing) or the model's own
  // prediction of frame t − 1 fed back as generation does (free-running). teacher_forcing_for
  // > 0 teacher-forces only the first that many iterations (a warm-up).
  bool teacher_forcing = false;
  int64_t teacher_forcing_for = 0;
  Distance distance = Distance::l1;
  bool raw_units = true;  // losses on the denormalised prediction (false: on z-scores)
  // Frames of the style clip the gesture encoder sees, centred on the window (0: twice the
  // window; ZeroEGGS: 1-2 times its window, drawn per batch).
  int64_t style_frames = 0;
  GenLossWeights weights;
  KlSchedule kl;
  bool teacher_forced_at(int64_t iteration) const {
    return teacher_forcing || iteration < teacher_forcing_for;
  }
};

}  // namespace casg::train
