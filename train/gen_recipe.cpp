#include "train/gen_recipe.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "train/trainer.hpp"

namespace casg::train {

float KlSchedule::at(int64_t iteration) const {
  if (rate == 0.0f) return cap;
  const double x = -double(rate) * (double(iteration) - double(center));
  return std::min(cap, float(double(top) / (1.0 + std::exp(std::min(x, 700.0)))));
}

TrainOptions gen_options(const std::string& recipe) {
  TrainOptions o;
  GenRecipe& r = o.gen;
  o.adam.clip_norm = 1.0f;
  o.adam.lr_gamma = 0.995f;
  if (recipe == "casg") {
    // ZeroEGGS' rollout and frame terms at the budget of a few minutes on a CPU (its learning
    // rate and KL anneal are for 160k iterations), after a teacher-forced warm-up; without the
    // integrated-root and acceleration terms, which measured slower, smoother motion here, and
    // without the difference and kinematic terms and RAdam, which measured smoother motion and
    // cost a quarter of the iterations (docs/TRAINING.md "Recipes, measured").
    o.batch = 16;
    o.window = 64;
    o.adam.lr = 1e-3f;
    r.teacher_forcing_for = 300;
    GenLossWeights& w = r.weights;
    w.root_pos = w.root_rot = w.accel = 0.0f;
    w.ldvl = w.ldvt = w.cpos = w.crot = w.cvel = w.cvrt = w.cdvl = w.cdvt = 0.0f;
    r.kl.center = 150.0f;
    r.kl.rate = 0.03f;
  } else if (recipe == "zeggs") {
    // ZEGGS/train.py and its modules.py at 4992d9a; 256 frames at 60 fps = 128 at our 30 fps.
    // Every loss term at its weight there (GenLossWeights' defaults), RAdam.
    o.batch = 32;
    o.adam.rectified = true;
    o.window = 128;
    o.adam.lr = 1e-4f;
    o.adam.eps = 1e-5f;
    o.adam.decay_every = 1000;
    o.adam.clip_norm = 0.0f;
    r.weights.accel = 0.0f;
    r.kl.center = 7500.0f;
    r.kl.rate = 0.005f;
  } else if (recipe == "paper") {
    // CASG §4: weighted MSE of positions, rotations and their velocities + MAE of accelerations
    // + KL; Adam, lr 1e-5 decaying 0.995 per epoch, batch 256. It names no λ values: 1 each,
    // and no integrated-root terms.
    o.batch = 256;
    o.window = 64;
    o.adam.lr = 1e-5f;
    r.distance = Distance::mse;
    GenLossWeights& w = r.weights;
    w.root_vel = w.root_vrt = w.lpos = w.lrot = w.lvel = w.lvrt = w.accel = 1.0f;
    w.root_pos = w.root_rot = w.ldvl = w.ldvt = 0.0f;
    w.cpos = w.crot = w.cvel = w.cvrt = w.cdvl = w.cdvt = 0.0f;
    r.kl.cap = r.kl.top = 1.0f;
  } else {
    fail("train gen: unknown --recipe '" + recipe + "' (casg, zeggs or paper)");
  }
  return o;
}

}  // namespace casg::train
