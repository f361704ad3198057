// casg eval train-extractor: FGD's motion feature extractor (BEAT's autoencoder) trained on a
// cache's motion (docs/EVAL_EXTRACTOR.md).
#include <cmath>
#include <cstdio>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "eval/extractor.hpp"

namespace casg::cli {

void add_eval_train_extractor_command(CLI::App& eval) {
  auto* cmd = eval.add_subcommand(
      "train-extractor",
      "Train FGD's motion feature extractor (BEAT's autoencoder) on a cache's motion");
  add_threads_option(*cmd);
  static std::string cache, out, features = "root+rotations";
  static eval::ExtractorTrainOptions o;
  static bool quiet = false;
  cmd->add_option("--cache", cache,
                  "Cache from `casg data prepare` (its training and validation windows)")
      ->required();
  cmd->add_option(
         "-o,--out", out,
         "Extractor directory to write (a new one; an old extractor only with --overwrite)")
      ->required();
  cmd->add_flag("--overwrite", o.overwrite,
                "Replace the extractor already at --out (never anything else)");
  cmd->add_option("--iterations", o.iterations,
                  "Stop after N iterations (default " +
                      std::to_string(eval::ExtractorTrainOptions::default_iterations) +
                      " unless --minutes)")
      ->check(in_range(1, 1e9));
  cmd->add_option("--minutes", o.minutes, "Stop after M minutes")->check(in_range(0, 1e6));
  cmd->add_option("--batch", o.batch, "Windows per batch")->check(in_range(1, 4096));
  cmd->add_option("--lr", o.lr, "Adam learning rate (BEAT: 1.2e-4; betas 0.5, 0.999)")
      ->check(above(0, 1));
  cmd->add_option("--seed", o.seed, "Weights and shuffling seed")->check(in_range(0, kMaxSeed));
  cmd->add_option("--device", o.device, "cpu | vulkan")->check(CLI::IsMember({"cpu", "vulkan"}));
  cmd->add_option("--features", features, "Input features: root+rotations | encoder")
      ->check(CLI::IsMember({"root+rotations", "encoder"}));
  cmd->add_option("--window", o.config.window,
                  "Frames per window (BEAT: 34; the convolutions need 12)")
      ->check(in_range(12, 1024));
  cmd->add_option("--stride", o.config.stride, "Frames between windows (BEAT: 10)")
      ->check(in_range(1, 1000));
  cmd->add_option("--channels", o.config.channels,
                  "Encoder width C: convs C, 2C, 2C, C (BEAT: 300)")
      ->check(in_range(1, 1024));
  cmd->add_option("--latent", o.config.latent, "Embedding width (BEAT: 300)")
      ->check(in_range(1, 1024));
  cmd->add_option("--decoder-channels", o.config.decoder_channels,
                  "The decoder's first feature map is [this, window] (BEAT: 37)")
      ->check(in_range(1, 1024));
  cmd->add_option("--val-every", o.val_every, "Validation every N iterations")
      ->check(in_range(1, 1e9));
  cmd->add_flag("--quiet", quiet, "No progress bar");
  cmd->callback([] {
    o.config.features = eval::features_from_name(features);
    o.verbose = !quiet;
    const eval::ExtractorTrainReport r = eval::train_extractor(cache, out, o);
    char val[64] = "no validation windows";
    if (std::isfinite(r.val_loss))
      std::snprintf(val, sizeof val, "validation loss %.5g", r.val_loss);
    std::printf(
        "%s: %lld iterations in %.1f s, training loss %.5g, %s; log %s/train-extractor.jsonl\n",
        out.c_str(), (long long)r.iterations, r.seconds, r.train_loss, val, out.c_str());
  });
}

}  // namespace casg::cli
