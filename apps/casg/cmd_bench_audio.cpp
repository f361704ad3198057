// casg bench audio: CPU reference timing of the mel front end on 60 s of audio, best of N, step
// by step (framing, STFT GEMM + power, mel GEMM), the baseline for the Vulkan STFT.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "audio/mel.hpp"
#include "bench/timing.hpp"
#include "io/json_report.hpp"
#include "io/run_files.hpp"

namespace casg::cli {

using bench::best_seconds;
namespace {

std::vector<float> test_signal(double sr, double seconds) {
  // Tones plus noise: content does not change the timing of a dense GEMM, but keep it audio-like.
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  std::vector<float> y(size_t(sr * seconds));
  for (size_t i = 0; i < y.size(); ++i)
    y[i] = 0.3f * float(std::sin(2 * std::numbers::pi * 220.0 * double(i) / sr)) + noise(rng);
  return y;
}

}  // namespace

void add_bench_audio_command(CLI::App& bench) {
  auto* cmd =
      bench.add_subcommand("audio", "Mel spectrogram of 60 s of audio on the CPU reference");
  static std::string json_path;
  static int rounds = 5;
  static double seconds = 60;
  cmd->add_option("--json", json_path, "Also write the results as a JSON array");
  cmd->add_option("--rounds", rounds, "Runs per case; the best is kept")
      ->check(in_range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--seconds", seconds, "Audio length")
      ->check(above(0, 3600))
      ->capture_default_str();
  cmd->callback([] {
    io::check_run_files({}, {json_path});  // before the timing, not after it
    struct Setting {
      const char* name;
      audio::MelParams p;
    };
    audio::MelParams librosa_default;
    std::vector<Setting> settings{{"casg_16k_nfft800_hop200_80mel", audio::casg_mel_params()},
                                  {"librosa_default_22k_nfft2048_hop512_128mel", librosa_default}};
    nlohmann::json results = nlohmann::json::array();
    std::printf("%-44s %8s %10s %10s %10s %10s %9s\n", "case (cpu, 1 thread)", "frames", "frame ms",
                "stft ms", "mel ms", "total ms", "x rt");
    for (const auto& s : settings) {
      const std::vector<float> y = test_signal(s.p.sr, seconds);
      const audio::MelPlan plan(s.p);
      audio::RowMatrix frames, power, mel;
      const double t_frame =
          best_seconds(rounds, [&] { frames = audio::frame_signal(y.data(), y.size(), s.p); });
      const double t_stft = best_seconds(
          rounds, [&] { power = audio::stft_power_cpu(frames, plan.basis, s.p.power); });
      const double t_mel = best_seconds(rounds, [&] { mel = power * plan.filterbank.transpose(); });
      const double t_total =
          best_seconds(rounds, [&] { mel = audio::mel_spectrogram_cpu(y, plan); });
      std::printf("%-44s %8lld %10.2f %10.2f %10.2f %10.2f %9.0f\n", s.name, (long long)mel.rows(),
                  t_frame * 1e3, t_stft * 1e3, t_mel * 1e3, t_total * 1e3, seconds / t_total);
      results.push_back({{"name", std::string("mel_cpu_") + s.name},
                         {"device", "cpu"},
                         {"audio_seconds", seconds},
                         {"frames", mel.rows()},
                         {"frame_seconds", t_frame},
                         {"stft_seconds", t_stft},
                         {"mel_gemm_seconds", t_mel},
                         {"seconds", t_total},
                         {"realtime_factor", seconds / t_total},
                         {"rounds", rounds}});
    }
    if (!json_path.empty()) io::write_json_report(json_path, results, 1);
  });
}

}  // namespace casg::cli
