// casg bench eval: casg eval's parts on the 69 s ZEGGS take scored against itself, best of N
// runs: the onset detector (FFT STFT, beside the DFT-GEMM STFT it replaced, as the baseline in
// the same process), each BeatAlign flavour with its eight controls, FID_k, the motion
// statistics, and the whole evaluation.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "audio/mel.hpp"
#include "audio/onsets.hpp"
#include "bench/timing.hpp"
#include "core/error.hpp"
#include "eval/beat_align.hpp"
#include "eval/controls.hpp"
#include "eval/evaluate.hpp"
#include "eval/frechet.hpp"
#include "eval/joints.hpp"
#include "eval/kinetic.hpp"
#include "eval/motion_stats.hpp"
#include "io/json_report.hpp"
#include "io/run_files.hpp"
#include "kernels/parallel.hpp"

namespace casg::cli {

using bench::best_seconds;

namespace {

// The onset envelope with the STFT as the DFT GEMM (the mel path's way), for comparison.
std::vector<float> onset_strength_by_gemm(const std::vector<float>& y) {
  audio::MelParams p;
  p.sr = eval::kBeatAudioRate;
  p.fmax = p.sr / 2;
  audio::RowMatrix db = audio::mel_spectrogram_cpu(y, p);
  audio::power_to_db(db);
  return audio::onset_strength_db(db, 1, 1 + p.n_fft / (2 * p.hop), true);
}

}  // namespace

void add_bench_eval_command(CLI::App& bench) {
  auto* cmd =
      bench.add_subcommand("eval", "Time casg eval's metrics on a take scored against itself");
  static std::string json_path, audio_path = "data/zeggs/067_Speech_2_x_1_0.wav",
                                bvh = "data/zeggs/067_Speech_2_x_1_0.bvh";
  static int rounds = 5;
  cmd->add_option("-f,--audio", audio_path, "Speech")->capture_default_str();
  cmd->add_option("--bvh", bvh, "Its motion (the reference and the motion under test)")
      ->capture_default_str();
  cmd->add_option("--json", json_path, "Also write the results as JSON");
  cmd->add_option("--rounds", rounds, "Runs per case; the best is kept")
      ->check(in_range(1, 1000))
      ->capture_default_str();
  cmd->callback([] {
    io::check_run_files({audio_path, bvh}, {json_path});  // before the timing, not after it
    check(std::filesystem::exists(bvh),
          bvh + ": cannot open (run from the repository root or pass --bvh)");
    eval::ClipInput clip;
    const double t_load =
        best_seconds(1, [&] { clip = eval::load_clip(audio_path, bvh, bvh, ""); });
    const eval::Track track = eval::track_of(clip.motion);
    const std::vector<int> joints = eval::find_joints(clip.motion.skeleton, {}, bvh);
    const std::vector<double> mean = eval::mean_joint_speeds(track, joints);
    const std::vector<double> onsets =
        eval::emage_onsets(clip.audio, clip.motion.frames, clip.motion.fps());
    const eval::Beat2022Audio beat_onsets = eval::beat2022_onsets(clip.audio);
    const auto all_controls = eval::controls(clip.motion.frames, clip.motion.fps());
    const std::vector<float> slice =
        eval::emage_audio_slice(clip.audio, clip.motion.frames, clip.motion.fps());
    std::vector<float> env_fft, env_gemm;

    struct Case {
      const char* name;
      double seconds;
    };
    const std::vector<Case> cases{
        {"load (wav + 2 bvh + checks)", t_load},
        {"onset strength, FFT STFT",
         best_seconds(rounds, [&] { env_fft = eval::emage_onset_strength(slice); })},
        {"onset strength, DFT-GEMM STFT",
         best_seconds(rounds, [&] { env_gemm = onset_strength_by_gemm(slice); })},
        {"forward kinematics", best_seconds(rounds, [&] { eval::track_of(clip.motion); })},
        {"EMAGE onsets + 9 scores",
         best_seconds(rounds,
                      [&] {
                        const auto o =
                            eval::emage_onsets(clip.audio, clip.motion.frames, clip.motion.fps());
                        eval::emage_beat_align(track, joints, mean, o);
                        for (const auto& c : all_controls)
                          eval::emage_beat_align(eval::remap(track, c.map), joints, mean, o);
                      })},
        {"BEAT 2022 onsets + 9 scores",
         best_seconds(rounds,
                      [&] {
                        const auto a = eval::beat2022_onsets(clip.audio);
                        eval::beat2022_beat_align(clip.motion, a.times);
                        for (const auto& c : all_controls)
                          eval::beat2022_beat_align(eval::remap(clip.motion, c.map), a.times);
                      })},
        {"FID_k + Div_k", best_seconds(rounds,
                                       [&] {
                                         Eigen::MatrixXd g = eval::kinetic_windows(track, joints,
                                                                                   120, 15, 0.01),
                                                         r = g;
                                         eval::normalize_by_reference(r, g);
                                         eval::frechet_distance(g, r);
                                         eval::mean_pairwise_distance(g);
                                         eval::mean_pairwise_distance(r);
                                       })},
        {"motion statistics (x2)", best_seconds(rounds,
                                                [&] {
                                                  eval::motion_stats(track, joints, 1);
                                                  eval::motion_stats(track, joints, 1);
                                                })},
        {"evaluate_clip (all of it)", best_seconds(rounds, [&] { eval::evaluate_clip(clip, {}); })},
    };
    double worst = 0;
    for (size_t i = 0; i < env_fft.size(); ++i)
      worst = std::max(worst, double(std::abs(env_fft[i] - env_gemm[i])));
    std::printf("%s + %s: %.1f s, %d frames, scored against itself; cpu, %d thread(s)\n",
                audio_path.c_str(), bvh.c_str(), clip.motion.duration(), clip.motion.frames,
                cpu_threads());
    nlohmann::json results = nlohmann::json::array();
    for (const Case& c : cases) {
      std::printf("  %-32s %9.1f ms\n", c.name, c.seconds * 1e3);
      results.push_back({{"name", c.name}, {"seconds", c.seconds}, {"rounds", rounds}});
    }
    std::printf("  onset envelopes FFT vs GEMM: largest difference %.2g\n", worst);
    if (!json_path.empty()) io::write_json_report(json_path, results, 1);
  });
}

}  // namespace casg::cli
