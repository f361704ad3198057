// casg bench generate: the whole generation (audio encoders, gesture encoder, autoregressive
// loop, SEM) on random inputs of a preset's sizes, on Vulkan and on the CPU backend in one run.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "bench/synthetic_skeleton.hpp"
#include "core/error.hpp"
#include "io/json_report.hpp"
#include "io/run_files.hpp"
#include "model/generator.hpp"
#include "model/pipeline.hpp"
#include "model/quantize.hpp"
#include "model/session.hpp"
#include "runtime/device.hpp"

namespace casg::cli {

using bench::synthetic_skeleton;

namespace {}  // namespace

void add_bench_generate_command(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("generate",
                                   "Time the whole generation on Vulkan and on the CPU backend");
  static std::string preset = "casg-base", json_path, weights = "f32", head = "regression";
  static std::vector<int> batches{1, 8, 64};
  static std::vector<std::string> backends{"vulkan", "cpu"};
  static int frames = 300;
  static bool no_sem = false;
  cmd->add_option("--preset", preset, "casg-base | casg-small")
      ->check(CLI::IsMember({"casg-small", "casg-base"}));
  cmd->add_option("--batch", batches, "Comma-separated batch sizes")
      ->delimiter(',')
      ->check(in_range(1, 4096));
  cmd->add_option("--frames", frames, "Frames generated per item")->check(in_range(1, 100000));
  cmd->add_option("--backends", backends, "vulkan,cpu | vulkan | cpu")
      ->delimiter(',')
      ->check(CLI::IsMember({"vulkan", "cpu"}));
  cmd->add_flag("--no-sem", no_sem, "Leave out the SEM refinement");
  cmd->add_option("--json", json_path, "Also write the results as a JSON array");
  cmd->add_option("--weights", weights,
                  "f32 | f16 | q8: the weights the GEMV path streams, quantised at load "
                  "(model/quantize.hpp)")
      ->check(CLI::IsMember({"f32", "f16", "q8"}));
  cmd->add_option("--head", head,
                  "regression | mdn | tokens: the generator's output (mdn: 4 components; both "
                  "sampled at temperature 1)")
      ->check(CLI::IsMember({"regression", "mdn", "tokens"}));
  cmd->callback([] {
    io::check_run_files({}, {json_path});  // before the timing, not after it
    model::ModelConfig c = model::preset_config(preset);
    c.head = head;
    c.mixtures = c.mdn_head() ? 4 : 0;
    const motion::Motion sk = synthetic_skeleton(c.joints, 64, 1);
    model::CasgModel cm = model::init_model(c, sk, 1);
    const int quantized =
        model::quantize_params(cm.params, parse_weight_format(weights, "--weights"));
    if (quantized) std::printf("weights: %s (%d matrices)\n", weights.c_str(), quantized);
    // The frame loop reads the generator's weights (its cell-state encoder runs once) in their
    // stored format: packed words and scales, or floats.
    double bytes_per_frame = 0;
    for (const std::string& name : model::frame_step_parameter_names(cm.config)) {
      const model::HostParam& p = cm.params.at(name);
      bytes_per_frame += p.quantized
                             ? 4.0 * double(p.quantized->words.size() + p.quantized->scales.size())
                             : 4.0 * double(p.data.size());
    }
    std::mt19937 rng(7);
    std::normal_distribution<float> noise(0.0f, 0.1f);
    const size_t samples = size_t(std::llround(frames * c.sample_rate / c.fps));
    nlohmann::json results = nlohmann::json::array();
    std::printf("%-10s %6s %-7s %8s %12s %10s %10s %12s\n", "preset", "batch", "backend", "frames",
                "ms", "frames/s", "realtime", "weights GB/s");
    for (const std::string backend : {"vulkan", "cpu"}) {
      if (std::find(backends.begin(), backends.end(), backend) == backends.end()) continue;
      Context ctx = model::make_context(backend);
      const model::PackedModel pm = model::pack_model(ctx, cm);
      model::GenerateOptions opt;
      opt.sem = !no_sem;
      opt.sem_weight = 1.0f;  // new models leave the SEM off (weight 0): time it when it runs
      opt.temperature = c.head == "regression" ? 0.0f : 1.0f;  // the heads that sample
      for (int B : batches) {
        std::vector<model::GenerateInput> in(static_cast<size_t>(B)), warm(static_cast<size_t>(B));
        for (int b = 0; b < B; ++b) {
          in[b].samples.resize(samples);
          for (auto& v : in[b].samples) v = noise(rng);
          in[b].style = &sk;
          in[b].name = "random";
          warm[b] = in[b];
          warm[b].samples.resize(
              std::min<size_t>(samples, size_t(c.sample_rate)));  // 1 s: pipelines, allocations
        }
        model::generate(ctx, pm, warm, opt);
        const auto t0 = std::chrono::steady_clock::now();
        const auto out = model::generate(ctx, pm, in, opt);
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double fps = double(B) * out[0].frames / s;
        const double rt = fps / c.fps;
        const double gbs = bytes_per_frame * out[0].frames / s / 1e9;
        std::printf("%-10s %6d %-7s %8lld %12.1f %10.1f %10.2f %12.2f\n", preset.c_str(), B,
                    backend.c_str(), (long long)out[0].frames, s * 1000, fps, rt, gbs);
        std::fflush(stdout);
        nlohmann::json r;
        r["preset"] = preset;
        r["batch"] = B;
        r["backend"] = backend;
        r["device"] =
            backend == "cpu" ? std::string("cpu (Eigen reference)") : ctx.device().info().name;
        r["frames"] = out[0].frames;
        r["seconds"] = s;
        r["frames_per_s"] = fps;
        r["realtime_factor"] = rt;
        r["sem"] = !no_sem;
        r["weights"] = weights;
        r["head"] = head;
        r["generator_weight_bytes_per_frame"] = bytes_per_frame;
        r["generator_weight_gb_per_s"] = gbs;
        results.push_back(r);
      }
    }
    if (!json_path.empty()) io::write_json_report(json_path, results, 2);
  });
}

}  // namespace casg::cli
