// casg bench wavlm: a WavLM-base-sized forward (random weights, the published sizes: 12 layers,
// hidden 768, 12 heads, FFN 3072, conv 512) on synthetic 16 kHz audio, on Vulkan and on the CPU
// reference, best of N after a warm-up; plus the mel spectrogram of the same audio on both.
// CASG_PROFILE=1 adds the per-kernel GPU time table at exit.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "audio/mel_gpu.hpp"
#include "bench/timing.hpp"
#include "io/json_report.hpp"
#include "io/run_files.hpp"
#include "model/session.hpp"
#include "model/wavlm.hpp"

namespace casg::cli {

using bench::best_seconds;
namespace {

std::vector<float> speechlike(double seconds) {
  // Harmonics with a syllable-rate envelope plus noise: timing does not depend on content, but
  // keep activations in an audio-like range.
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  std::vector<float> y(size_t(16000 * seconds));
  for (size_t i = 0; i < y.size(); ++i) {
    const double t = double(i) / 16000;
    const double env = 0.5 + 0.5 * std::sin(2 * std::numbers::pi * 4 * t);
    y[i] = float(env * (0.2 * std::sin(2 * std::numbers::pi * 140 * t) +
                        0.1 * std::sin(2 * std::numbers::pi * 280 * t))) +
           noise(rng);
  }
  return y;
}

}  // namespace

void add_bench_wavlm_command(CLI::App& bench) {
  auto* cmd = bench.add_subcommand(
      "wavlm", "WavLM-base-sized forward (random weights) and mel on Vulkan and the CPU reference");
  static std::string json_path;
  static double seconds = 10;
  static int rounds = 2;
  static bool no_cpu = false;
  cmd->add_option("--seconds", seconds, "Audio length (one window up to 12 s)")
      ->check(above(0, 3600))
      ->capture_default_str();
  cmd->add_option("--rounds", rounds, "Timed runs after the warm-up; the best is kept")
      ->check(in_range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--json", json_path, "Also write the results as a JSON array");
  cmd->add_flag("--no-cpu", no_cpu, "Skip the CPU reference");
  cmd->callback([] {
    io::check_run_files({}, {json_path});  // before the timing, not after it
    const std::vector<float> y = speechlike(seconds);
    const model::WavLMConfig cfg;  // the defaults are wavlm-base's sizes
    nlohmann::json results = nlohmann::json::array();
    std::printf("%-34s %-7s %8s %10s %10s %9s\n", "case", "device", "frames", "load s", "run s",
                "x rt");
    std::vector<Backend> backends = {Backend::vulkan};
    if (!no_cpu) backends.push_back(Backend::cpu);
    for (Backend b : backends) {
      Context ctx = model::make_context(b);
      const char* dev = b == Backend::cpu ? "cpu" : "vulkan";
      const auto t0 = std::chrono::steady_clock::now();
      const model::WavLMModel m = model::WavLMModel::random(ctx, cfg);
      const double t_load =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::vector<std::vector<float>> out = m.features(ctx, y, {int(cfg.layers)});  // warm-up
      const double t = best_seconds(rounds, [&] { out = m.features(ctx, y, {int(cfg.layers)}); });
      const int64_t frames = int64_t(out[0].size()) / cfg.hidden;
      bool finite = true;
      for (float v : out[0]) finite = finite && std::isfinite(v);
      std::printf("%-34s %-7s %8lld %10.2f %10.3f %9.2f%s\n", "wavlm_base_random_last_layer", dev,
                  (long long)frames, t_load, t, seconds / t,
                  finite ? "" : "  (non-finite output!)");
      results.push_back({{"name", "wavlm_base_random"},
                         {"device", dev},
                         {"audio_seconds", seconds},
                         {"frames", frames},
                         {"load_seconds", t_load},
                         {"seconds", t},
                         {"realtime_factor", seconds / t},
                         {"rounds", rounds}});

      const audio::MelParams p = audio::casg_mel_params();
      audio::RowMatrix mel = audio::mel_spectrogram_host(ctx, y, p, true);  // warm-up
      const double tm = best_seconds(std::max(rounds, 3),
                                     [&] { mel = audio::mel_spectrogram_host(ctx, y, p, true); });
      std::printf("%-34s %-7s %8lld %10s %10.4f %9.0f\n", "mel_db_casg_nfft800_hop200_80", dev,
                  (long long)mel.rows(), "-", tm, seconds / tm);
      results.push_back({{"name", "mel_db_casg"},
                         {"device", dev},
                         {"audio_seconds", seconds},
                         {"frames", mel.rows()},
                         {"seconds", tm},
                         {"realtime_factor", seconds / tm}});
    }
    if (!json_path.empty()) io::write_json_report(json_path, results, 1);
  });
}

}  // namespace casg::cli
