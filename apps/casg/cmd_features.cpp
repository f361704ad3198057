// casg features mel|onsets: librosa-compatible audio features from an audio file.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/casg/commands.hpp"
#include "audio/mel.hpp"
#include "audio/onsets.hpp"
#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/audio.hpp"
#include "io/npy.hpp"

namespace casg::cli {
namespace {

// Decode, resample to `sr` when given (> 0) and different, optionally normalise loudness.
io::Audio prepare_audio(const std::string& path, double sr, double lufs) {
  io::Audio a = io::load_audio(path);
  if (sr > 0 && int(sr) != a.sample_rate) {
    check(sr == std::floor(sr), "--sr must be a whole number of Hz");
    a = io::resample(a, int(sr));
  }
  if (!std::isnan(lufs)) io::normalize_loudness(a, lufs);
  return a;
}

}  // namespace

void add_features_commands(CLI::App& app) {
  auto* features = app.add_subcommand("features", "Audio features (librosa-compatible)");
  features->require_subcommand(1);

  // ---- mel ----
  auto* mel = features->add_subcommand("mel", "Mel spectrogram -> float32 .npy [frames, n_mels]");
  static std::string audio_path, out_path, norm = "slaney", pad_mode = "constant";
  static audio::MelParams p;
  static double sr = 0, lufs = NAN, top_db = 80;
  static bool htk = false, db = false, no_center = false;
  mel->add_option("--audio", audio_path, "Input audio (WAV, FLAC, OGG, MP3 if supported)")->required();
  mel->add_option("--out", out_path, "Output .npy")->required();
  mel->add_option("--sr", sr, "Resample to this rate first (default: the file's rate)");
  mel->add_option("--n-fft", p.n_fft, "FFT size, any integer >= 2")->capture_default_str();
  mel->add_option("--hop", p.hop, "Hop length in samples")->capture_default_str();
  mel->add_option("--win", p.win, "Window length (default n_fft)");
  mel->add_option("--n-mels", p.n_mels, "Mel bands")->capture_default_str();
  mel->add_option("--fmin", p.fmin, "Lowest band edge, Hz")->capture_default_str();
  mel->add_option("--fmax", p.fmax, "Highest band edge, Hz (default sr/2)");
  mel->add_flag("--htk", htk, "HTK mel scale instead of Slaney's");
  mel->add_option("--norm", norm, "Filter normalisation")->check(CLI::IsMember({"slaney", "none"}))->capture_default_str();
  mel->add_option("--power", p.power, "Exponent of the magnitude (1 or 2)")->capture_default_str();
  mel->add_flag("--no-center", no_center, "Frames start at sample 0 instead of being centred");
  mel->add_option("--pad-mode", pad_mode, "Padding for centred frames")
      ->check(CLI::IsMember({"constant", "reflect", "edge"}))->capture_default_str();
  mel->add_flag("--db", db, "Convert with power_to_db (ref 1, amin 1e-10)");
  mel->add_option("--top-db", top_db, "With --db: floor at max - top_db (negative: none)")->capture_default_str();
  mel->add_option("--lufs", lufs, "Normalise loudness to this many LUFS first (ZeroEGGS: -20)");
  mel->callback([] {
    const io::Audio a = prepare_audio(audio_path, sr, lufs);
    audio::MelParams q = p;
    q.sr = a.sample_rate;
    q.scale = htk ? audio::MelScale::Htk : audio::MelScale::Slaney;
    q.norm = norm == "slaney" ? audio::MelNorm::Slaney : audio::MelNorm::None;
    q.center = !no_center;
    q.pad_mode = pad_mode == "reflect" ? audio::PadMode::Reflect
                 : pad_mode == "edge"  ? audio::PadMode::Edge : audio::PadMode::Constant;
    audio::RowMatrix m = audio::mel_spectrogram_cpu(a.samples, q);
    if (db) audio::power_to_db(m, 1.0, 1e-10, top_db);
    io::write_npy(out_path, {m.rows(), m.cols()}, m.data());
    std::printf("%s: %lld frames x %lld mels (%.2f s at %d Hz)\n", out_path.c_str(),
                (long long)m.rows(), (long long)m.cols(), a.seconds(), a.sample_rate);
  });

  // ---- onsets ----
  auto* onsets = features->add_subcommand("onsets", "Onset envelope and onsets (librosa.onset) -> JSON");
  static std::string o_audio, o_out;
  static audio::OnsetParams op = [] { audio::OnsetParams d; d.sr = 16000; return d; }();
  onsets->add_option("--audio", o_audio, "Input audio")->required();
  onsets->add_option("--out", o_out, "Output .json")->required();
  onsets->add_option("--sr", op.sr, "Resample to this rate first")->capture_default_str();
  onsets->add_option("--hop", op.hop, "Hop length in samples")->capture_default_str();
  onsets->callback([] {
    const io::Audio a = prepare_audio(o_audio, op.sr, NAN);
    const std::vector<float> env = audio::onset_strength(a.samples, op);
    const std::vector<int> frames = audio::onset_detect(env, op.sr, op.hop);
    nlohmann::json j;
    j["sr"] = op.sr;
    j["hop"] = op.hop;
    j["envelope"] = env;
    j["frames"] = frames;
    std::vector<double> times;
    for (int f : frames) times.push_back(double(f) * op.hop / op.sr);
    j["times"] = times;
    io::write_file_atomic(o_out, j.dump() + "\n");
    std::printf("%s: %zu onsets in %zu frames\n", o_out.c_str(), frames.size(), env.size());
  });
}

}  // namespace casg::cli
