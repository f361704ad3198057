// casg quantize: a model directory whose GEMV weights are stored in f16 or q8 (model/quantize.hpp),
// with the error that costs: each matrix's, and with --check the generator's one step.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "core/error.hpp"
#include "io/output_dir.hpp"
#include "model/casg_model.hpp"
#include "model/one_step_error.hpp"
#include "model/pipeline.hpp"
#include "model/quantize.hpp"
#include "model/wavlm_branch.hpp"

namespace casg::cli {

void add_quantize_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "quantize", "Write a model whose streamed weights are f16 or q8 (docs/MODEL.md)");
  add_threads_option(*cmd);
  static std::string model_dir, to, out, check_audio, wavlm_dir;
  static int64_t check_frames = 0;
  static bool overwrite = false;
  cmd->add_option("-m,--model", model_dir, "The f32 model directory")->required();
  cmd->add_option("--to", to, "f16 | q8")->required()->check(CLI::IsMember({"f16", "q8"}));
  cmd->add_option("-o,--out", out,
                  "Model directory to write (new or empty; an old model only with --overwrite)")
      ->required();
  cmd->add_flag("--overwrite", overwrite,
                "Replace the model already at --out (never a folder that holds no model)");
  cmd->add_option("--check", check_audio,
                  "Speech audio: also measure the generator's one-step error against f32 along its "
                  "generation of it (CPU backend)");
  cmd->add_option("--check-frames", check_frames,
                  "Frames --check compares (default: all of the audio)")
      ->check(in_range(1, 10000000));
  cmd->add_option("--wavlm", wavlm_dir,
                  "WavLM directory for --check (overrides the model config's wavlm.path)");
  cmd->callback([] {
    const WeightFormat format = parse_weight_format(to, "--to");
    io::OutputDir dir(out, model::kModelDir, overwrite, {model_dir, check_audio});
    const model::CasgModel f32 = model::load_model(model_dir);
    const WeightFormat stored = model::params_format(f32.params);
    check(stored == WeightFormat::f32, model_dir + ": its weights are " +
                                           weight_format_name(stored) +
                                           " already; quantise the f32 model it came from");
    // --check's inputs first, so a bad one fails before anything is written.
    Context ctx = Context::cpu();
    const model::WavlmBranch wavlm =
        check_audio.empty() ? model::WavlmBranch{} : model::load_wavlm_branch(ctx, f32, wavlm_dir);
    const io::Audio audio =
        check_audio.empty() ? io::Audio{} : model::load_model_audio(check_audio, f32.config);
    model::CasgModel q = f32;
    const int matrices = model::quantize_params(q.params, format);
    double f32_bytes = 0, q_bytes = 0, sum_err = 0, max_err = 0;
    std::string worst;
    for (const auto& [name, p] : q.params) {
      f32_bytes += 4.0 * double(p.data.size());
      if (!p.quantized) {
        q_bytes += 4.0 * double(p.data.size());
        continue;
      }
      q_bytes += double(model::stored_bytes(*p.quantized));
      const double e =
          model::relative_error(p.data.data(), f32.params.at(name).data.data(), p.data.size());
      sum_err += e;
      if (e >= max_err) max_err = e, worst = name;
    }
    model::save_model(dir.temp(), q);
    dir.commit();
    std::printf("%s: %s weights in %d matrices, %.1f MB -> %.1f MB\n", out.c_str(), to.c_str(),
                matrices, f32_bytes / 1e6, q_bytes / 1e6);
    std::printf("weight error ||q - w|| / ||w||: mean %.2e, max %.2e (%s)\n",
                sum_err / std::max(matrices, 1), max_err, worst.c_str());
    if (check_audio.empty()) return;
    const model::PackedModel pf = model::pack_model(ctx, f32), pq = model::pack_model(ctx, q);
    model::GenerateOptions opt;
    opt.wavlm = wavlm.fn();
    const model::OneStepError e = model::one_step_error(
        ctx, pf, pq, audio.samples, check_frames > 0 ? check_frames : INT64_MAX, opt);
    std::printf(
        "one-step error ||pred_q - pred|| / ||pred|| over %lld frames of %s: mean %.2e, max %.2e\n",
        (long long)e.frames, check_audio.c_str(), e.mean, e.max);
  });
}

}  // namespace casg::cli
