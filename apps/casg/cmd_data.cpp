// casg data prepare: a dataset folder (ZEGGS, BEAT or BEAT2 layout) -> a training cache.
#include <cstdio>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "core/error.hpp"
#include "model/config.hpp"
#include "train/prepare.hpp"

namespace casg::cli {

void add_data_command(CLI::App& app) {
  auto* data = app.add_subcommand("data", "Training data");
  data->require_subcommand(1);
  auto* cmd = data->add_subcommand("prepare", "Walk a dataset folder and write a training cache");
  add_threads_option(*cmd);
  static train::PrepareOptions o;
  static std::string data_dir, out, clip, tok, wavlm, smplx, config, preset = "casg-small",
                                                                     device = "vulkan";
  static bool no_mirror = false, quiet = false;
  cmd->add_option("--data", data_dir,
                  "Dataset folder: .bvh + .wav pairs (+ .TextGrid/.json/.txt), or BEAT2's")
      ->required();
  cmd->add_option("--layout", o.layout,
                  "pairs | beat | beat2 (default: beat2 with smplxflame_30/, beat with speaker "
                  "folders <id>/<id>_*.bvh)")
      ->check(CLI::IsMember({"pairs", "beat", "beat2"}));
  cmd->add_option("--smplx-model", smplx,
                  "SMPL-X body model (SMPLX_NEUTRAL_2020.npz): BEAT2's skeleton");
  cmd->add_option("--speakers", o.speakers,
                  "BEAT, BEAT2: only these speaker ids (the takes' leading number), e.g. 2,4")
      ->delimiter(',');
  cmd->add_option("-o,--out", out,
                  "Cache folder to write (a new one; an old cache only with --overwrite)")
      ->required();
  cmd->add_flag("--overwrite", o.overwrite,
                "Replace the cache already at --out (never anything that is not a cache)");
  cmd->add_flag("--resume", o.resume,
                "Continue the unfinished preparation in OUT.partial (same options)");
  cmd->add_option("--fps", o.fps, "Model frame rate (motion is resampled to it)")
      ->check(in_range(1, 1000));
  auto* preset_opt = cmd->add_option("--preset", preset, "Audio parameters of this preset")
                         ->check(CLI::IsMember({"casg-small", "casg-base"}));
  cmd->add_option("--config", config,
                  "Model config.json whose audio settings (and fps, unless --fps) the cache takes")
      ->excludes(preset_opt);
  cmd->add_option("--clip", clip,
                  "CLIP text model directory: per-window text embeddings for the SEM");
  cmd->add_option("--clip-tokenizer", tok,
                  "BPE vocabulary (default: the CLIP directory's, else the bundled data/clip)");
  cmd->add_option("--wavlm", wavlm,
                  "WavLM model directory: high-level audio features for a WavLM-branch model");
  cmd->add_option("--wavlm-layer", o.wavlm_layer,
                  "Which WavLM hidden state (negative: from the end; -1 = the output)")
      ->check(in_range(-64, 64));
  cmd->add_option("--device", device, "Backend WavLM runs on: vulkan | cpu")
      ->check(CLI::IsMember({"vulkan", "cpu"}));
  cmd->add_option("--text-window", o.text_window, "Frames per text window (the SEM window)")
      ->check(in_range(1, 4096));
  cmd->add_option("--text-stride", o.text_stride, "Frames between text windows")
      ->check(in_range(1, 4096));
  cmd->add_option("--val-seconds", o.val_seconds, "Validation = the last S seconds of every take")
      ->check(in_range(0, 3600));
  cmd->add_option("--val-every", o.val_every, "Validation = every N-th take (whole files)")
      ->check(in_range(1, 1000000));
  cmd->add_option("--val-fraction", o.val_fraction,
                  "Validation = the last F of every take (default: every 10th take, or 0.1 with "
                  "fewer than 10 takes)")
      ->check(in_range(0, 0.9));
  cmd->add_flag("--no-mirror", no_mirror, "No mirrored copies");
  cmd->add_option(
         "--time-scales", o.time_scales,
         "Speeds of the copies, 1 = as recorded (ZeroEGGS: 0.9,1); others from the training part")
      ->delimiter(',')
      ->check(above(0, 10));
  cmd->add_flag("--quiet", quiet, "Only the summary");
  cmd->callback([cmd] {
    o.data = data_dir;
    o.out = out;
    o.clip_dir = clip;
    o.clip_tokenizer = tok;
    o.wavlm_dir = wavlm;
    o.smplx_model = smplx;
    o.wavlm_on_cpu = device == "cpu";
    o.mirror = !no_mirror;
    o.verbose = !quiet;
    const model::ModelConfig mc =
        config.empty() ? model::preset_config(preset) : model::load_config(config);
    if (!config.empty() && cmd->count("--fps") == 0) o.fps = mc.fps;
    const train::PrepareReport r = train::prepare_cache(o, mc);
    for (const std::string& e : r.errors) std::fprintf(stderr, "data: %s\n", e.c_str());
    std::printf("%s: %d take(s), %d clip(s)%s, %lld frames, %d file(s) skipped; validation: %s\n",
                out.c_str(), r.takes, r.clips, o.mirror ? " with mirrors" : "", (long long)r.frames,
                r.skipped, r.split.c_str());
  });
}

}  // namespace casg::cli
