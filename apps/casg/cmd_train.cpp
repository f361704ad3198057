// casg train sem | gen: the two training stages (docs/TRAINING.md).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "apps/casg/train_options.hpp"
#include "dist/ranks.hpp"
#include "io/output_dir.hpp"
#include "io/run_files.hpp"
#include "kernels/parallel.hpp"
#include "model/casg_model.hpp"
#include "model/session.hpp"
#include "runtime/device.hpp"
#include "train/cache.hpp"
#include "train/setup.hpp"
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

// Both stages' options that are not TrainOptions fields (those are train_options.cpp's).
void add_common(CLI::App* cmd, TrainArgs& a) {
  cmd->add_option("--cache", a.cache, "Cache from `casg data prepare`")->required();
  cmd->add_option("--iterations", a.iterations,
                  "Stop after N iterations (in all, resumed ones included)")
      ->check(in_range(0, 1e9));
  cmd->add_option("--minutes", a.minutes, "Stop after M minutes of this run")
      ->check(in_range(0, 1e6));
  cmd->add_option("--device", a.device, "vulkan | cpu")->check(CLI::IsMember({"vulkan", "cpu"}));
  cmd->add_option("--val-every", a.val_every, "Validation every N iterations (0: never)")
      ->check(in_range(0, 1e9));
  cmd->add_option("--checkpoint-every", a.checkpoint_every,
                  "Checkpoint every N iterations (0: never)")
      ->check(in_range(0, 1e9));
  cmd->add_option("--checkpoint", a.checkpoint,
                  "Checkpoint file (default MODEL/train-<stage>.ckpt)");
  cmd->add_option("--log", a.log, "JSONL log (default MODEL/train-<stage>.jsonl)");
  cmd->add_flag("--resume", a.resume, "Continue from the checkpoint");
  cmd->add_flag("--quiet", a.quiet, "No progress bar");
  cmd->add_option("--rank-timeout", a.rank_timeout,
                  "Under mpirun: seconds a rank waits for the others before it ends the job")
      ->check(above(0, 86400));
}

// Under mpirun (train/data_parallel.hpp) the ranks on one machine share it: each takes its own
// device, CASG_DEVICE (set per rank) over the local rank modulo the devices, and its share of
// the CPU threads. Returns the Vulkan device index for make_context (-1: the usual choice).
int place_rank(const TrainArgs& a) {
  dist::Ranks& ranks = dist::Ranks::world();
  ranks.set_timeout(a.rank_timeout);
  if (ranks.single()) return -1;
  share_cpus(ranks.local_size());  // --threads and CASG_THREADS still decide when given
  if (a.device != "vulkan" || std::getenv("CASG_DEVICE")) return -1;
  const size_t devices = vk::list_devices().size();
  return devices > 0 ? int(size_t(ranks.local_rank()) % devices) : -1;
}

// A new model that fails before its first checkpoint (a step that diverged, a trainer that
// refuses its options) leaves no untrained model folder that later runs would take for a model:
// what this run made goes again. A folder that held something before (a model under
// --overwrite) is left as it is, since casg removes only what it wrote.
class NewModelCleanup {
 public:
  NewModelCleanup(fs::path dir, bool armed)
      : dir_(std::move(dir)),
        armed_(armed && (!fs::exists(dir_) || fs::is_empty(dir_))),
        existed_(fs::exists(dir_)) {}
  NewModelCleanup(const NewModelCleanup&) = delete;
  NewModelCleanup& operator=(const NewModelCleanup&) = delete;
  ~NewModelCleanup() {
    if (!armed_ || (!checkpoint_.empty() && fs::exists(checkpoint_))) return;
    std::error_code ec;
    if (!existed_) {
      fs::remove_all(dir_, ec);
      return;
    }
    std::vector<fs::path> made;
    for (const fs::directory_entry& e : fs::directory_iterator(dir_, ec)) made.push_back(e.path());
    for (const fs::path& p : made) fs::remove_all(p, ec);
  }
  // A checkpoint at `path`, once there, keeps the folder: the run can be resumed from it.
  void resumable_from(fs::path path) { checkpoint_ = std::move(path); }
  void done() { armed_ = false; }

 private:
  fs::path dir_, checkpoint_;
  bool armed_, existed_;
};

void run(TrainArgs& a, bool sem) {
  const int device_index = place_rank(a);
  dist::Ranks& ranks = dist::Ranks::world();
  const fs::path dir = sem ? a.out : a.model;
  const bool new_model = sem && !(a.resume && fs::exists(dir / "config.json"));
  // The root alone writes the model; the others make the same one in memory (same seed), and
  // wait until every rank has looked at the folder before the root writes into it.
  if (new_model && ranks.root())
    io::check_output_dir(dir, model::kModelDir, a.overwrite, {a.cache});
  // The model folder is this run's to update; the cache and --config are inputs, and no two of
  // the run's outputs (the model's files, the checkpoint, the log) may be the same file.
  const std::string stage = sem ? "sem" : "gen";
  const fs::path checkpoint =
      a.checkpoint.empty() ? dir / ("train-" + stage + ".ckpt") : fs::path(a.checkpoint);
  const fs::path log = a.log.empty() ? dir / ("train-" + stage + ".jsonl") : fs::path(a.log);
  io::declare_output_folder(dir);
  if (ranks.root())
    io::check_run_files({a.cache, a.config},
                        {dir / model::kModelDir.marker, dir / "model.safetensors",
                         dir / "skeleton.bvh", checkpoint, log});
  NewModelCleanup cleanup(dir, new_model && ranks.root());
  ranks.barrier("the start");
  const train::Cache cache = train::load_cache(a.cache);
  model::CasgModel m;
  if (new_model) {
    m = train::init_model_for_cache(
        cache, a.config.empty() ? model::preset_config(a.preset) : model::load_config(a.config),
        !a.no_wavlm, a.t.seed);
    if (ranks.root()) {
      if (fs::is_directory(dir)) model::remove_training_state(dir);  // --overwrite's old model's
      model::save_model(dir, m);
    }
    m.dir = dir;
  } else {
    m = train::load_model_to_train(dir);
  }
  train::check_cache_matches(cache, m.config);
  Context ctx = model::make_context(model::backend_named(a.device), device_index);
  auto t = sem ? train::make_sem_trainer(ctx, m, cache, a.t)
               : train::make_gen_trainer(ctx, m, cache, a.t);
  train::LoopOptions lo;
  lo.iterations = a.iterations;
  lo.minutes = a.minutes;
  if (lo.iterations <= 0 && lo.minutes <= 0) lo.iterations = 1000;
  lo.val_every = a.val_every;
  lo.checkpoint_every = a.checkpoint_every;
  lo.checkpoint = checkpoint;
  lo.log = log;
  lo.resume = a.resume;
  cleanup.resumable_from(lo.checkpoint);
  lo.progress = !a.quiet;
  const train::LoopResult r = train::run_training(*t, lo);
  if (!ranks.root()) return;
  t->write_back(m);
  if (!sem) m.config.trained = true;
  model::save_model(dir, m);
  cleanup.done();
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
  add_train_options(*sem, s.t, TrainStage::sem);
  sem->callback([] { run(s, true); });
  auto* gen =
      train->add_subcommand("gen", "Stage 2: the generator (SEM frozen); marks the model trained");
  add_common(gen, g);
  add_threads_option(*gen);
  gen->add_option("-m,--model", g.model, "Model directory from `casg train sem`")->required();
  gen->add_option("--recipe", g.recipe,
                  "casg | zeggs | paper: every value below at once (docs/TRAINING.md)")
      ->check(CLI::IsMember({"casg", "zeggs", "paper"}));
  add_train_options(*gen, g.t, TrainStage::gen);
  gen->callback([gen] {
    overlay_recipe(*gen, g.recipe, g.t);
    run(g, false);
  });
}

}  // namespace casg::cli
