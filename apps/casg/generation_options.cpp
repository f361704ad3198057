#include "apps/casg/generation_options.hpp"

#include <cstdio>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "core/error.hpp"
#include "model/quantize.hpp"

namespace casg::cli {

model::GenerateOptions GenerationArgs::options() const {
  model::GenerateOptions o = opt;
  o.sem = !no_sem;
  return o;
}

void add_generation_options(CLI::App& cmd, GenerationArgs& g) {
  cmd.add_option("-m,--model", g.model_dir,
                 "Model directory (config.json, model.safetensors, skeleton.bvh)")
      ->required();
  cmd.add_option("--style", g.style_path,
                 "Reference motion (BVH on the model's skeleton) for the style");
  cmd.add_option("--seed", g.opt.seed, "Seed of the sampling noise (the style's, an mdn head's)")
      ->check(in_range(0, kMaxSeed));
  cmd.add_option("--temperature", g.opt.temperature,
                 "Sampling temperature, 0-10: z = mu + T sigma eps with --style, a token "
                 "head's codes and an mdn head's frames (0: the most likely)")
      ->check(in_range(0, model::kMaxTemperature));
  cmd.add_option("--top-k", g.opt.top_k,
                 "A token head draws its codes among the k most likely (0: all)")
      ->check(in_range(0, 65536));
  cmd.add_flag("--no-sem", g.no_sem, "Skip the SEM refinement");
  cmd.add_option("--sem-weight", g.opt.sem_weight,
                 "The SEM refinement's blend weight, 0-1 (default: the model's sem.weight)")
      ->check(in_range(0, 1));
  cmd.add_option("--device", g.device, "vulkan | cpu")->check(CLI::IsMember({"vulkan", "cpu"}));
  cmd.add_option("--weights", g.weights,
                 "f32 | f16 | q8: the format of the weights the frame loop streams (default: as "
                 "the model stores them; an f32 model is quantised at load, as casg quantize does)")
      ->check(CLI::IsMember({"f32", "f16", "q8"}));
  cmd.add_option("--wavlm", g.wavlm_dir,
                 "WavLM directory (overrides the model config's wavlm.path)");
}

void add_chunk_option(CLI::App& cmd, int& chunk_ms) {
  cmd.add_option("--chunk-ms", chunk_ms, "Streaming chunk length (1-60000 ms)")
      ->check(in_range(1, 60000));
}

std::vector<std::filesystem::path> generation_inputs(const GenerationArgs& g) {
  check(g.wavlm_dir.empty() || std::filesystem::is_directory(g.wavlm_dir),
        "--wavlm " + g.wavlm_dir + ": no such folder");
  return {g.model_dir, g.style_path, g.wavlm_dir};
}

model::CasgModel load_generation_model(const GenerationArgs& g) {
  model::CasgModel cm = model::load_model(g.model_dir);
  check(g.wavlm_dir.empty() || cm.config.has_wavlm(),
        "--wavlm " + g.wavlm_dir + ": " + g.model_dir +
            " has no WavLM branch (casg init --wavlm adds one): --wavlm does not apply");
  if (!g.weights.empty())
    model::convert_params(cm.params, parse_weight_format(g.weights, "--weights"), g.model_dir);
  if (!cm.config.trained)
    std::fprintf(stderr,
                 "casg: warning: %s is untrained (seeded random weights from casg init): the "
                 "motion is noise\n",
                 g.model_dir.c_str());
  return cm;
}

std::unique_ptr<motion::Motion> load_style(const GenerationArgs& g, const model::CasgModel& cm) {
  if (g.style_path.empty()) return nullptr;
  auto style = std::make_unique<motion::Motion>(motion::read_bvh(g.style_path));
  model::check_same_skeleton(cm, style->skeleton, g.style_path);
  return style;
}

}  // namespace casg::cli
