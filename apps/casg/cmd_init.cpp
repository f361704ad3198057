// casg init: a model directory with seeded random weights (untrained).
#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "core/error.hpp"
#include "io/output_dir.hpp"
#include "io/run_files.hpp"
#include "model/casg_model.hpp"
#include "model/wavlm.hpp"
#include "motion/bvh.hpp"

namespace casg::cli {

void add_init_command(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("init", "Write a model directory with seeded random (untrained) weights");
  static std::string preset = "casg-small", skeleton, wavlm, out;
  static int wavlm_layer = -1;
  static uint64_t seed = 0;
  static bool overwrite = false;
  cmd->add_option("--preset", preset, "casg-small | casg-base")
      ->check(CLI::IsMember({"casg-small", "casg-base"}));
  cmd->add_option("--skeleton", skeleton,
                  "BVH whose hierarchy the model uses (its frames give the statistics)")
      ->required();
  cmd->add_option("--seed", seed, "Random seed")->check(in_range(0, kMaxSeed));
  cmd->add_option("--wavlm", wavlm, "WavLM model directory: adds the high-level audio branch");
  cmd->add_option("--wavlm-layer", wavlm_layer,
                  "Which WavLM hidden state (negative: from the end; -1 = the output)")
      ->check(in_range(-64, 64));
  cmd->add_option("-o,--out", out,
                  "Model directory to write (new or empty; an old model only with --overwrite)")
      ->required();
  cmd->add_flag("--overwrite", overwrite,
                "Replace the model already at --out (never a folder that holds no model)");
  cmd->callback([] {
    io::check_output_dir(out, model::kModelDir, overwrite, {skeleton, wavlm});
    io::declare_output_folder(out);  // --overwrite replaces the old model's files
    model::ModelConfig c = model::preset_config(preset);
    if (!wavlm.empty()) model::attach_wavlm(c, wavlm, wavlm_layer);
    const motion::Motion bvh = motion::read_bvh(skeleton);
    const model::CasgModel m = model::init_model(c, bvh, seed);
    if (std::filesystem::is_directory(out)) model::remove_training_state(out);
    model::save_model(out, m);
    const int64_t params = model::parameter_count(m.config);
    std::printf("%s: %s, %d joints, %lld parameters (%.1f MB fp32), seed %llu, untrained%s\n",
                out.c_str(), preset.c_str(), m.config.joints, (long long)params, params * 4.0 / 1e6,
                (unsigned long long)seed, m.config.has_wavlm() ? ", with WavLM branch" : "");
  });
}

}  // namespace casg::cli
