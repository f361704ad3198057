#include "apps/casg/train_options.hpp"

#include <functional>
#include <map>
#include <vector>

#include "apps/casg/option_range.hpp"

namespace casg::cli {
namespace {

using train::TrainOptions;

enum class Stages { both, sem, gen };

struct TrainOption {
  const char* flag;
  Stages stages;
  // Declares the option on a command, bound to its field of the options given.
  std::function<void(CLI::App&, TrainOptions&)> declare;
  // The field's value from `given` into `to`.
  std::function<void(TrainOptions& to, const TrainOptions& given)> copy;
};

// `field` returns the option's member of a TrainOptions, const or not; `refine` adds a check or
// a name-to-value transform.
template <class Field>
TrainOption option(Stages stages, const char* flag, Field field, const char* help,
                   std::function<void(CLI::Option*)> refine = {}) {
  return {flag, stages,
          [=](CLI::App& cmd, TrainOptions& t) {
            CLI::Option* o = cmd.add_option(flag, field(t), help);
            if (refine) refine(o);
          },
          [=](TrainOptions& to, const TrainOptions& given) { field(to) = field(given); }};
}

// A bool set by its presence.
template <class Field>
TrainOption flag(Stages stages, const char* name, Field field, const char* help) {
  return {name, stages, [=](CLI::App& cmd, TrainOptions& t) { cmd.add_flag(name, field(t), help); },
          [=](TrainOptions& to, const TrainOptions& given) { field(to) = field(given); }};
}

template <class T>
std::function<void(CLI::Option*)> one_of(const std::map<std::string, T>& names) {
  return [&names](CLI::Option* o) { o->transform(CLI::CheckedTransformer(names)); };
}

// The option's declared range (apps/casg/option_range.hpp): [lo, hi], or (lo, hi] for over().
std::function<void(CLI::Option*)> range(double lo, double hi) {
  return [=](CLI::Option* o) { o->check(in_range(lo, hi)); };
}
std::function<void(CLI::Option*)> over(double lo, double hi) {
  return [=](CLI::Option* o) { o->check(above(lo, hi)); };
}
// A loss term's weight: 0 turns the term off.
const std::function<void(CLI::Option*)> kWeight = range(0, 1e6);

const std::map<std::string, bool> kOptimizers{{"adam", false}, {"radam", true}};
const std::map<std::string, train::Distance> kDistances{{"l1", train::Distance::l1},
                                                        {"mse", train::Distance::mse}};
const std::map<std::string, bool> kLossUnits{{"raw", true}, {"normalised", false}};

// The member at `path` of a TrainOptions, const or not: what option() and flag() take as a field.
#define CASG_FIELD(path) \
  [](auto& t) -> auto& { return t.path; }

const std::vector<TrainOption>& table() {
  using S = Stages;
  static const std::vector<TrainOption> rows = {
      option(S::both, "--batch", CASG_FIELD(batch), "Windows per batch (under mpirun: per rank)",
             range(1, 4096)),
      option(S::sem, "--window", CASG_FIELD(window),
             "Frames per window (default: the model's sem.window)", range(1, 4096)),
      // Three frames at least: the acceleration terms take second differences.
      option(S::gen, "--window", CASG_FIELD(window), "Frames per window", range(3, 4096)),
      option(S::both, "--stride", CASG_FIELD(stride),
             "Frames between window starts (default window / 4)", range(1, 4096)),
      option(S::both, "--seed", CASG_FIELD(seed), "Shuffling / noise seed", range(0, kMaxSeed)),
      option(S::both, "--optimizer", CASG_FIELD(adam.rectified),
             "adam | radam (rectified Adam, as ZeroEGGS)", one_of(kOptimizers)),
      option(S::both, "--lr", CASG_FIELD(adam.lr), "Learning rate", over(0, 1)),
      option(S::both, "--lr-decay", CASG_FIELD(adam.lr_gamma), "LR decay factor (paper 0.995)",
             over(0, 1)),
      option(S::both, "--lr-decay-every", CASG_FIELD(adam.decay_every),
             "Iterations per LR decay (0: one epoch)", range(0, 1e9)),
      option(S::both, "--clip-norm", CASG_FIELD(adam.clip_norm),
             "Global gradient-norm clip (0: none)", range(0, 1e6)),
      option(S::both, "--val-windows", CASG_FIELD(val_windows),
             "Validation on at most N windows, evenly spaced (0: all)", range(0, 1e9)),
      option(S::sem, "--beta", CASG_FIELD(beta), "Commitment weight", range(0, 100)),
      option(S::sem, "--dead-after", CASG_FIELD(dead_after),
             "Re-seed a code unused this many steps in a row (0: never)", range(0, 1e9)),
      option(S::sem, "--text-weight", CASG_FIELD(text_weight),
             "Weight of the cosine loss to the CLIP embedding, over the windows with words "
             "(default 1)",
             range(0, 1e6)),
      option(S::gen, "--head", CASG_FIELD(gen.head),
             "The generator's output: regression | mdn (a sampled mixture) | tokens (a "
             "sampled SEM code every sem.stride frames; default: the model's)",
             [](CLI::Option* o) {
               o->check(CLI::IsMember({"regression", "mdn", "tokens"}));
             }),
      option(S::gen, "--w-token", CASG_FIELD(gen.weights.token),
             "Weight: the token head's cross-entropy", kWeight),
      option(S::gen, "--mixtures", CASG_FIELD(gen.mixtures), "Components of the mdn head (1-64)",
             range(1, 64)),
      flag(S::gen, "--teacher-forcing", CASG_FIELD(gen.teacher_forcing),
           "Feed the recorded previous pose instead of the model's own (free-running)"),
      option(S::gen, "--teacher-forcing-for", CASG_FIELD(gen.teacher_forcing_for),
             "Teacher-force only the first N iterations (a warm-up), then free-running",
             range(0, 1e9)),
      option(S::gen, "--loss", CASG_FIELD(gen.distance), "l1 | mse for every frame term",
             one_of(kDistances)),
      option(S::gen, "--loss-units", CASG_FIELD(gen.raw_units),
             "raw (denormalised) | normalised (z-scores)", one_of(kLossUnits)),
      option(S::gen, "--style-frames", CASG_FIELD(gen.style_frames),
             "Frames of the style clip centred on each window (0: twice the window)",
             range(0, 100000)),
      option(S::gen, "--w-root-vel", CASG_FIELD(gen.weights.root_vel), "Weight: root velocity",
             kWeight),
      option(S::gen, "--w-root-vrt", CASG_FIELD(gen.weights.root_vrt),
             "Weight: root angular velocity", kWeight),
      option(S::gen, "--w-lpos", CASG_FIELD(gen.weights.lpos), "Weight: joint positions", kWeight),
      option(S::gen, "--w-lrot", CASG_FIELD(gen.weights.lrot), "Weight: joint rotations (2-axis)",
             kWeight),
      option(S::gen, "--w-lvel", CASG_FIELD(gen.weights.lvel), "Weight: joint velocities", kWeight),
      option(S::gen, "--w-lvrt", CASG_FIELD(gen.weights.lvrt), "Weight: joint angular velocities",
             kWeight),
      option(S::gen, "--w-root-pos", CASG_FIELD(gen.weights.root_pos),
             "Weight: integrated root position", kWeight),
      option(S::gen, "--w-root-rot", CASG_FIELD(gen.weights.root_rot),
             "Weight: integrated root rotation", kWeight),
      option(S::gen, "--w-accel", CASG_FIELD(gen.weights.accel),
             "Weight: MAE of position and rotation accelerations", kWeight),
      option(S::gen, "--w-ldvl", CASG_FIELD(gen.weights.ldvl),
             "Weight: local position differences / dt", kWeight),
      option(S::gen, "--w-ldvt", CASG_FIELD(gen.weights.ldvt),
             "Weight: local rotation (2-axis) differences / dt", kWeight),
      option(S::gen, "--w-cpos", CASG_FIELD(gen.weights.cpos),
             "Weight: character-space joint positions (forward kinematics)", kWeight),
      option(S::gen, "--w-crot", CASG_FIELD(gen.weights.crot),
             "Weight: character-space joint rotation matrices", kWeight),
      option(S::gen, "--w-cvel", CASG_FIELD(gen.weights.cvel),
             "Weight: character-space joint velocities", kWeight),
      option(S::gen, "--w-cvrt", CASG_FIELD(gen.weights.cvrt),
             "Weight: character-space joint angular velocities", kWeight),
      option(S::gen, "--w-cdvl", CASG_FIELD(gen.weights.cdvl),
             "Weight: character-space position differences / dt", kWeight),
      option(S::gen, "--w-cdvt", CASG_FIELD(gen.weights.cdvt),
             "Weight: character-space rotation differences / dt", kWeight),
      option(S::gen, "--adversarial", CASG_FIELD(gen.weights.adversarial),
             "Weight of the adversarial term: a conv1d discriminator of motion and audio, trained "
             "beside the generator with a least-squares GAN loss (0: off)",
             kWeight),
      option(S::gen, "--kl-weight", CASG_FIELD(gen.kl.cap), "KL weight (the cap of its anneal)",
             kWeight),
      option(S::gen, "--kl-center", CASG_FIELD(gen.kl.center),
             "KL anneal: iteration of the logistic's midpoint", range(0, 1e9)),
      option(S::gen, "--kl-rate", CASG_FIELD(gen.kl.rate),
             "KL anneal: the logistic's rate (0: the weight from the start)", range(0, 100)),
  };
  return rows;
}

#undef CASG_FIELD

bool takes(TrainStage stage, Stages stages) {
  return stages == Stages::both || (stages == Stages::sem) == (stage == TrainStage::sem);
}

}  // namespace

void add_train_options(CLI::App& cmd, TrainOptions& t, TrainStage stage) {
  for (const TrainOption& o : table())
    if (takes(stage, o.stages)) o.declare(cmd, t);
}

void overlay_recipe(const CLI::App& cmd, const std::string& recipe, TrainOptions& t) {
  const TrainOptions given = t;
  t = train::gen_options(recipe);
  for (const TrainOption& o : table())
    if (takes(TrainStage::gen, o.stages) && cmd.count(o.flag) > 0) o.copy(t, given);
}

}  // namespace casg::cli
