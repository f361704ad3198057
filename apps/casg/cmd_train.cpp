// casg train sem | gen: the two training stages (docs/TRAINING.md).
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

#include "apps/casg/commands.hpp"
#include "core/error.hpp"
#include "dist/ranks.hpp"
#include "io/output_dir.hpp"
#include "kernels/parallel.hpp"
#include "model/casg_model.hpp"
#include "model/quantize.hpp"
#include "motion/bvh.hpp"
#include "runtime/device.hpp"
#include "train/cache.hpp"
#include "train/trainer.hpp"

namespace casg::cli {

namespace fs = std::filesystem;

namespace {

struct TrainArgs {
  std::string cache, model, out, config, device = "vulkan", log, checkpoint, preset = "casg-small",
                                         recipe = "casg";
  int64_t iterations = 0, val_every = 50, checkpoint_every = 100;
  double minutes = 0, rank_timeout = 300;
  bool resume = false, quiet = false, no_wavlm = false, overwrite = false;
  train::TrainOptions t;
};

void add_common(CLI::App* cmd, TrainArgs& a) {
  cmd->add_option("--cache", a.cache, "Cache from `casg data prepare`")->required();
  cmd->add_option("--iterations", a.iterations,
                  "Stop after N iterations (in all, resumed ones included)");
  cmd->add_option("--minutes", a.minutes, "Stop after M minutes of this run");
  cmd->add_option("--device", a.device, "vulkan | cpu")->check(CLI::IsMember({"vulkan", "cpu"}));
  cmd->add_option("--batch", a.t.batch, "Windows per batch (under mpirun: per rank)");
  cmd->add_option("--window", a.t.window, "Frames per window (sem: the model's sem.window)");
  cmd->add_option("--stride", a.t.stride, "Frames between window starts (default window / 4)");
  cmd->add_option("--seed", a.t.seed, "Shuffling / noise seed");
  static const std::map<std::string, bool> optimizers{{"adam", false}, {"radam", true}};
  cmd->add_option("--optimizer", a.t.adam.rectified, "adam | radam (rectified Adam, as ZeroEGGS)")
      ->transform(CLI::CheckedTransformer(optimizers));
  cmd->add_option("--lr", a.t.adam.lr, "Learning rate");
  cmd->add_option("--lr-decay", a.t.adam.lr_gamma, "LR decay factor (paper 0.995)");
  cmd->add_option("--lr-decay-every", a.t.adam.decay_every,
                  "Iterations per LR decay (0: one epoch)");
  cmd->add_option("--clip-norm", a.t.adam.clip_norm, "Global gradient-norm clip (0: none)");
  cmd->add_option("--val-every", a.val_every, "Validation every N iterations");
  cmd->add_option("--val-windows", a.t.val_windows,
                  "Validation on at most N windows, evenly spaced (0: all)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--checkpoint-every", a.checkpoint_every, "Checkpoint every N iterations");
  cmd->add_option("--checkpoint", a.checkpoint,
                  "Checkpoint file (default MODEL/train-<stage>.ckpt)");
  cmd->add_option("--log", a.log, "JSONL log (default MODEL/train-<stage>.jsonl)");
  cmd->add_flag("--resume", a.resume, "Continue from the checkpoint");
  cmd->add_flag("--quiet", a.quiet, "No progress bar");
  cmd->add_option("--rank-timeout", a.rank_timeout,
                  "Under mpirun: seconds a rank waits for the others before it ends the job");
}

// Under mpirun (train/data_parallel.hpp) the ranks on one machine share it: each takes its own
// device, CASG_DEVICE (set per rank) over the local rank modulo the devices, and its share of
// the CPU threads.
void place_rank(const TrainArgs& a) {
  dist::Ranks& ranks = dist::Ranks::world();
  ranks.set_timeout(a.rank_timeout);
  if (ranks.single()) return;
  share_cpus(ranks.local_size());  // --threads and CASG_THREADS still decide when given
  if (a.device == "vulkan" && !std::getenv("CASG_DEVICE")) {
    const size_t devices = vk::list_devices().size();
    if (devices > 0) vk::Device::use(uint32_t(size_t(ranks.local_rank()) % devices));
  }
}

// Stage 2: the recipe's values, then every option given on the command line on top.
void apply_recipe(const CLI::App& cmd, TrainArgs& a) {
  const train::TrainOptions given = a.t;
  a.t = train::gen_options(a.recipe);
  using O = train::TrainOptions;
  const std::pair<const char*, void (*)(O&, const O&)> fields[] = {
      {"--batch", [](O& t, const O& g) { t.batch = g.batch; }},
      {"--window", [](O& t, const O& g) { t.window = g.window; }},
      {"--stride", [](O& t, const O& g) { t.stride = g.stride; }},
      {"--seed", [](O& t, const O& g) { t.seed = g.seed; }},
      {"--val-windows", [](O& t, const O& g) { t.val_windows = g.val_windows; }},
      {"--optimizer", [](O& t, const O& g) { t.adam.rectified = g.adam.rectified; }},
      {"--lr", [](O& t, const O& g) { t.adam.lr = g.adam.lr; }},
      {"--lr-decay", [](O& t, const O& g) { t.adam.lr_gamma = g.adam.lr_gamma; }},
      {"--lr-decay-every", [](O& t, const O& g) { t.adam.decay_every = g.adam.decay_every; }},
      {"--clip-norm", [](O& t, const O& g) { t.adam.clip_norm = g.adam.clip_norm; }},
      {"--teacher-forcing",
       [](O& t, const O& g) { t.gen.teacher_forcing = g.gen.teacher_forcing; }},
      {"--teacher-forcing-for",
       [](O& t, const O& g) { t.gen.teacher_forcing_for = g.gen.teacher_forcing_for; }},
      {"--loss", [](O& t, const O& g) { t.gen.distance = g.gen.distance; }},
      {"--style-frames", [](O& t, const O& g) { t.gen.style_frames = g.gen.style_frames; }},
      {"--loss-units", [](O& t, const O& g) { t.gen.raw_units = g.gen.raw_units; }},
      {"--w-root-vel", [](O& t, const O& g) { t.gen.weights.root_vel = g.gen.weights.root_vel; }},
      {"--w-root-vrt", [](O& t, const O& g) { t.gen.weights.root_vrt = g.gen.weights.root_vrt; }},
      {"--w-lpos", [](O& t, const O& g) { t.gen.weights.lpos = g.gen.weights.lpos; }},
      {"--w-lrot", [](O& t, const O& g) { t.gen.weights.lrot = g.gen.weights.lrot; }},
      {"--w-lvel", [](O& t, const O& g) { t.gen.weights.lvel = g.gen.weights.lvel; }},
      {"--w-lvrt", [](O& t, const O& g) { t.gen.weights.lvrt = g.gen.weights.lvrt; }},
      {"--w-root-pos", [](O& t, const O& g) { t.gen.weights.root_pos = g.gen.weights.root_pos; }},
      {"--w-root-rot", [](O& t, const O& g) { t.gen.weights.root_rot = g.gen.weights.root_rot; }},
      {"--w-accel", [](O& t, const O& g) { t.gen.weights.accel = g.gen.weights.accel; }},
      {"--w-ldvl", [](O& t, const O& g) { t.gen.weights.ldvl = g.gen.weights.ldvl; }},
      {"--w-ldvt", [](O& t, const O& g) { t.gen.weights.ldvt = g.gen.weights.ldvt; }},
      {"--w-cpos", [](O& t, const O& g) { t.gen.weights.cpos = g.gen.weights.cpos; }},
      {"--w-crot", [](O& t, const O& g) { t.gen.weights.crot = g.gen.weights.crot; }},
      {"--w-cvel", [](O& t, const O& g) { t.gen.weights.cvel = g.gen.weights.cvel; }},
      {"--w-cvrt", [](O& t, const O& g) { t.gen.weights.cvrt = g.gen.weights.cvrt; }},
      {"--w-cdvl", [](O& t, const O& g) { t.gen.weights.cdvl = g.gen.weights.cdvl; }},
      {"--w-cdvt", [](O& t, const O& g) { t.gen.weights.cdvt = g.gen.weights.cdvt; }},
      {"--kl-weight", [](O& t, const O& g) { t.gen.kl.cap = g.gen.kl.cap; }},
      {"--kl-center", [](O& t, const O& g) { t.gen.kl.center = g.gen.kl.center; }},
      {"--kl-rate", [](O& t, const O& g) { t.gen.kl.rate = g.gen.kl.rate; }},
  };
  for (const auto& [name, copy] : fields)
    if (cmd.count(name) > 0) copy(a.t, given);
}

void run(TrainArgs& a, bool sem) {
  place_rank(a);
  dist::Ranks& ranks = dist::Ranks::world();
  const fs::path dir = sem ? a.out : a.model;
  const bool new_model = sem && !(a.resume && fs::exists(dir / "config.json"));
  // The root alone writes the model; the others make the same one in memory (same seed), and
  // wait until every rank has looked at the folder before the root writes into it.
  if (new_model && ranks.root())
    io::check_output_dir(dir, model::kModelDir, a.overwrite, {a.cache});
  ranks.barrier("the start");
  const train::Cache cache = train::load_cache(a.cache);
  model::CasgModel m;
  if (new_model) {
    model::ModelConfig c =
        a.config.empty() ? model::preset_config(a.preset) : model::load_config(a.config);
    c.fps = cache.fps;
    if (!a.no_wavlm) train::attach_cache_wavlm(cache, c);
    const motion::Motion sk = motion::read_bvh(cache.dir / "skeleton.bvh");
    m = model::init_model(c, sk, a.t.seed);
    // Statistics from the whole training split.
    m.params["norm.input.mean"].data = cache.in_stats.mean;
    m.params["norm.input.std"].data = cache.in_stats.std;
    m.params["norm.output.mean"].data = cache.out_stats.mean;
    m.params["norm.output.std"].data = cache.out_stats.std;
    if (c.normalize_audio) {
      const motion::NormStats audio = train::audio_statistics(cache);
      m.params["norm.audio.mean"].data = audio.mean;
      m.params["norm.audio.std"].data = audio.std;
    }
    if (ranks.root()) model::save_model(dir, m);
    m.dir = dir;
  } else {
    m = model::load_model(dir);
    const WeightFormat format = model::params_format(m.params);
    check(format == WeightFormat::f32, dir.string() + ": its weights are " +
                                           weight_format_name(format) +
                                           " (casg quantize); train the f32 model it came from");
  }
  train::check_cache_matches(cache, m.config);
  Context ctx = a.device == "cpu" ? Context::cpu() : Context::vulkan();
  auto t = sem ? train::make_sem_trainer(ctx, m, cache, a.t)
               : train::make_gen_trainer(ctx, m, cache, a.t);
  train::LoopOptions lo;
  lo.iterations = a.iterations;
  lo.minutes = a.minutes;
  if (lo.iterations <= 0 && lo.minutes <= 0) lo.iterations = 1000;
  lo.val_every = a.val_every;
  lo.checkpoint_every = a.checkpoint_every;
  lo.checkpoint = a.checkpoint.empty() ? dir / (std::string("train-") + t->stage() + ".ckpt")
                                       : fs::path(a.checkpoint);
  lo.log = a.log.empty() ? dir / (std::string("train-") + t->stage() + ".jsonl") : fs::path(a.log);
  lo.resume = a.resume;
  lo.progress = !a.quiet;
  const train::LoopResult r = train::run_training(*t, lo);
  if (!ranks.root()) return;
  t->write_back(m);
  if (!sem) m.config.trained = true;
  model::save_model(dir, m);
  char val[96] = "no validation windows (every validation part is shorter than a window)";
  if (!r.first_val.empty() && !r.last_val.empty())
    std::snprintf(val, sizeof val, "validation loss %.5g -> %.5g", r.first_val.front().second,
                  r.last_val.front().second);
  else if (!r.last_val.empty())  // resumed: the first validation was another run's
    std::snprintf(val, sizeof val, "validation loss %.5g", r.last_val.front().second);
  // What each rank handed to allreduce a step (gradients, loss values, validation sums), to size
  // a cluster's network by.
  char ranks_note[96] = "";
  if (!ranks.single() && !r.train_terms.empty())
    std::snprintf(ranks_note, sizeof ranks_note, "; %d ranks, %.3g MB a step through allreduce",
                  ranks.size(), double(ranks.bytes_reduced()) / 1e6 / double(r.train_terms.size()));
  std::printf("%s: stage %s, %lld iterations, %s; log %s, checkpoint %s%s\n", dir.string().c_str(),
              t->stage(), (long long)r.iterations, val, lo.log.string().c_str(),
              lo.checkpoint.string().c_str(), ranks_note);
}

}  // namespace

void add_train_command(CLI::App& app) {
  auto* train = app.add_subcommand("train", "Train a CASG model (stage 1: sem, stage 2: gen)");
  train->require_subcommand(1);
  static TrainArgs s, g;
  s.t.adam.lr = 1e-3f;
  s.t.adam.clip_norm = 1.0f;
  s.t.adam.lr_gamma = 0.995f;
  g.t = train::gen_options(g.recipe);  // the defaults --help shows
  auto* sem = train->add_subcommand("sem", "Stage 1: the SEM VQ-VAE; writes a new model directory");
  add_common(sem, s);
  add_threads_option(*sem);
  sem->add_option("-o,--out", s.out,
                  "Model directory to write (new or empty; an old model only with --overwrite)")
      ->required();
  sem->add_flag("--overwrite", s.overwrite,
                "Start a new model over the one at --out (never a folder that holds no model)");
  sem->add_option("--config", s.config, "config.json to train (default: the preset)");
  sem->add_option("--preset", s.preset, "casg-small | casg-base")
      ->check(CLI::IsMember({"casg-small", "casg-base"}));
  sem->add_flag("--no-wavlm", s.no_wavlm, "No WavLM branch even when the cache has WavLM features");
  sem->add_option("--beta", s.t.beta, "Commitment weight");
  sem->add_option("--dead-after", s.t.dead_after,
                  "Re-seed a code unused this many steps in a row (0: never)")
      ->check(CLI::NonNegativeNumber);
  sem->add_option(
      "--text-weight", s.t.text_weight,
      "Weight of the cosine loss to the CLIP embedding, over the windows with words (default 1)");
  sem->callback([] { run(s, true); });
  auto* gen =
      train->add_subcommand("gen", "Stage 2: the generator (SEM frozen); marks the model trained");
  add_common(gen, g);
  add_threads_option(*gen);
  gen->add_option("-m,--model", g.model, "Model directory from `casg train sem`")->required();
  gen->add_option("--recipe", g.recipe,
                  "casg | zeggs | paper: every value below at once (docs/TRAINING.md)")
      ->check(CLI::IsMember({"casg", "zeggs", "paper"}));
  gen->add_flag("--teacher-forcing", g.t.gen.teacher_forcing,
                "Feed the recorded previous pose instead of the model's own (free-running)");
  gen->add_option("--teacher-forcing-for", g.t.gen.teacher_forcing_for,
                  "Teacher-force only the first N iterations (a warm-up), then free-running");
  static const std::map<std::string, train::Distance> distances{{"l1", train::Distance::l1},
                                                                {"mse", train::Distance::mse}};
  gen->add_option("--loss", g.t.gen.distance, "l1 | mse for every frame term")
      ->transform(CLI::CheckedTransformer(distances));
  static const std::map<std::string, bool> units{{"raw", true}, {"normalised", false}};
  gen->add_option("--loss-units", g.t.gen.raw_units, "raw (denormalised) | normalised (z-scores)")
      ->transform(CLI::CheckedTransformer(units));
  gen->add_option("--style-frames", g.t.gen.style_frames,
                  "Frames of the style clip centred on each window (0: twice the window)");
  gen->add_option("--w-root-vel", g.t.gen.weights.root_vel, "Weight: root velocity");
  gen->add_option("--w-root-vrt", g.t.gen.weights.root_vrt, "Weight: root angular velocity");
  gen->add_option("--w-lpos", g.t.gen.weights.lpos, "Weight: joint positions");
  gen->add_option("--w-lrot", g.t.gen.weights.lrot, "Weight: joint rotations (2-axis)");
  gen->add_option("--w-lvel", g.t.gen.weights.lvel, "Weight: joint velocities");
  gen->add_option("--w-lvrt", g.t.gen.weights.lvrt, "Weight: joint angular velocities");
  gen->add_option("--w-root-pos", g.t.gen.weights.root_pos, "Weight: integrated root position");
  gen->add_option("--w-root-rot", g.t.gen.weights.root_rot, "Weight: integrated root rotation");
  gen->add_option("--w-accel", g.t.gen.weights.accel,
                  "Weight: MAE of position and rotation accelerations");
  gen->add_option("--w-ldvl", g.t.gen.weights.ldvl, "Weight: local position differences / dt");
  gen->add_option("--w-ldvt", g.t.gen.weights.ldvt,
                  "Weight: local rotation (2-axis) differences / dt");
  gen->add_option("--w-cpos", g.t.gen.weights.cpos,
                  "Weight: character-space joint positions (forward kinematics)");
  gen->add_option("--w-crot", g.t.gen.weights.crot,
                  "Weight: character-space joint rotation matrices");
  gen->add_option("--w-cvel", g.t.gen.weights.cvel, "Weight: character-space joint velocities");
  gen->add_option("--w-cvrt", g.t.gen.weights.cvrt,
                  "Weight: character-space joint angular velocities");
  gen->add_option("--w-cdvl", g.t.gen.weights.cdvl,
                  "Weight: character-space position differences / dt");
  gen->add_option("--w-cdvt", g.t.gen.weights.cdvt,
                  "Weight: character-space rotation differences / dt");
  gen->add_option("--kl-weight", g.t.gen.kl.cap, "KL weight (the cap of its anneal)");
  gen->add_option("--kl-center", g.t.gen.kl.center,
                  "KL anneal: iteration of the logistic's midpoint");
  gen->add_option("--kl-rate", g.t.gen.kl.rate,
                  "KL anneal: the logistic's rate (0: the weight from the start)");
  gen->callback([gen] {
    apply_recipe(*gen, g);
    run(g, false);
  });
}

}  // namespace casg::cli
