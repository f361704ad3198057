// casg features mel|onsets|wavlm|clip: librosa-compatible audio features, WavLM hidden states
// and CLIP text embeddings. mel, wavlm and clip run on Vulkan by default (--device cpu: the
// CPU reference, same results within float rounding).
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "audio/mel.hpp"
#include "audio/mel_gpu.hpp"
#include "audio/onsets.hpp"
#include "core/error.hpp"
#include "io/audio.hpp"
#include "io/json_report.hpp"
#include "io/npy.hpp"
#include "io/run_files.hpp"
#include "model/clip_text.hpp"
#include "model/session.hpp"
#include "model/wavlm.hpp"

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

// "49406 320 49407" (spaces and/or commas) -> ids.
std::vector<int32_t> parse_ids(const std::string& s) {
  std::vector<int32_t> ids;
  std::string tok;
  for (size_t i = 0; i <= s.size(); ++i) {
    const char c = i < s.size() ? s[i] : ' ';
    if (c == ' ' || c == ',' || c == '\t') {
      if (tok.empty()) continue;
      try {
        size_t used = 0;
        const long v = std::stol(tok, &used);
        check(used == tok.size() && v >= 0 && v <= INT32_MAX, "");
        ids.push_back(int32_t(v));
      } catch (...) {
        fail("--ids: '" + tok + "' is not a token id");
      }
      tok.clear();
    } else {
      tok += c;
    }
  }
  check(!ids.empty(), "--ids: no token ids given");
  return ids;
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
  mel->add_option("-f,--audio", audio_path, "Input audio (WAV, FLAC, OGG, MP3 if supported)")
      ->required();
  mel->add_option("-o,--out", out_path, "Output .npy")->required();
  mel->add_option("--sr", sr, "Resample to this rate first (default: the file's rate)")
      ->check(in_range(1000, 192000));
  mel->add_option("--n-fft", p.n_fft, "FFT size, any integer >= 2")
      ->check(in_range(2, 65536))
      ->capture_default_str();
  mel->add_option("--hop", p.hop, "Hop length in samples")
      ->check(in_range(1, 65536))
      ->capture_default_str();
  mel->add_option("--win", p.win, "Window length, at most n_fft (default n_fft)")
      ->check(in_range(1, 65536));
  mel->add_option("--n-mels", p.n_mels, "Mel bands")
      ->check(in_range(1, 1024))
      ->capture_default_str();
  mel->add_option("--fmin", p.fmin, "Lowest band edge, Hz")
      ->check(in_range(0, 96000))
      ->capture_default_str();
  mel->add_option("--fmax", p.fmax,
                  "Highest band edge, Hz, above --fmin and at most sr/2 (default sr/2)")
      ->check(in_range(1, 96000));
  mel->add_flag("--htk", htk, "HTK mel scale instead of Slaney's");
  mel->add_option("--norm", norm, "Filter normalisation")
      ->check(CLI::IsMember({"slaney", "none"}))
      ->capture_default_str();
  mel->add_option("--power", p.power, "Exponent of the magnitude (1 or 2)")
      ->check(in_range(1, 2))
      ->capture_default_str();
  mel->add_flag("--no-center", no_center, "Frames start at sample 0 instead of being centred");
  mel->add_option("--pad-mode", pad_mode, "Padding for centred frames")
      ->check(CLI::IsMember({"constant", "reflect", "edge"}))
      ->capture_default_str();
  mel->add_flag("--db", db, "Convert with power_to_db (ref 1, amin 1e-10)");
  mel->add_option("--top-db", top_db, "With --db: floor at max - top_db (negative: none)")
      ->check(in_range(-1000, 1000))
      ->capture_default_str();
  mel->add_option("--lufs", lufs, "Normalise loudness to this many LUFS first (ZeroEGGS: -20)")
      ->check(in_range(-70, 0));
  static std::string mel_device = "vulkan";
  mel->add_option("--device", mel_device, "Where the STFT runs")
      ->check(CLI::IsMember({"vulkan", "cpu"}))
      ->capture_default_str();
  mel->callback([] {
    io::check_run_files({audio_path}, {out_path});
    io::check_output_extension(out_path, {".npy"}, "features mel");
    const io::Audio a = prepare_audio(audio_path, sr, lufs);
    audio::MelParams q = p;
    q.sr = a.sample_rate;
    // Band edges inside (0, sr/2], in order: the filters above Nyquist or upside down are empty.
    const double nyquist = q.sr / 2.0, top = q.fmax < 0 ? nyquist : double(q.fmax);
    auto hz = [](double v) {
      char b[32];
      std::snprintf(b, sizeof b, "%g Hz", v);
      return std::string(b);
    };
    check(top <= nyquist,
          "--fmax: " + hz(top) + " is above half the sample rate (" + hz(nyquist) + ")");
    check(q.fmin < top,
          "--fmin: " + hz(q.fmin) + " is not below the top band edge (" + hz(top) + ")");
    q.scale = htk ? audio::MelScale::Htk : audio::MelScale::Slaney;
    q.norm = norm == "slaney" ? audio::MelNorm::Slaney : audio::MelNorm::None;
    q.center = !no_center;
    q.pad_mode = pad_mode == "reflect" ? audio::PadMode::Reflect
                 : pad_mode == "edge"  ? audio::PadMode::Edge
                                       : audio::PadMode::Constant;
    Context ctx = model::make_context(mel_device);
    const audio::RowMatrix m = audio::mel_spectrogram_host(ctx, a.samples, q, db, top_db);
    io::write_npy(out_path, {m.rows(), m.cols()}, m.data());
    std::printf("%s: %lld frames x %lld mels (%.2f s at %d Hz)\n", out_path.c_str(),
                (long long)m.rows(), (long long)m.cols(), a.seconds(), a.sample_rate);
  });

  // ---- onsets ----
  auto* onsets =
      features->add_subcommand("onsets", "Onset envelope and onsets (librosa.onset) -> JSON");
  static std::string o_audio, o_out;
  static audio::OnsetParams op = [] {
    audio::OnsetParams d;
    d.sr = 16000;
    return d;
  }();
  onsets->add_option("-f,--audio", o_audio, "Input audio")->required();
  onsets->add_option("-o,--out", o_out, "Output .json")->required();
  onsets->add_option("--sr", op.sr, "Resample to this rate first")
      ->check(in_range(1000, 192000))
      ->capture_default_str();
  onsets->add_option("--hop", op.hop, "Hop length in samples")
      ->check(in_range(1, 65536))
      ->capture_default_str();
  onsets->callback([] {
    io::check_run_files({o_audio}, {o_out});
    io::check_output_extension(o_out, {".json"}, "features onsets");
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
    io::write_json_report(o_out, j, -1);
    std::printf("%s: %zu onsets in %zu frames\n", o_out.c_str(), frames.size(), env.size());
  });

  // ---- wavlm ----
  auto* wavlm = features->add_subcommand(
      "wavlm", "WavLM hidden states (HF model directory) -> float32 .npy [frames, hidden]");
  static std::string w_model, w_audio, w_out, w_device = "vulkan";
  static int w_layer = -1;
  static model::WavLMWindowing w_win;
  wavlm
      ->add_option("-m,--model", w_model,
                   "Directory with config.json and model.safetensors or pytorch_model.bin")
      ->required();
  wavlm->add_option("-f,--audio", w_audio, "Input audio (resampled to the model's 16 kHz)")
      ->required();
  wavlm->add_option("-o,--out", w_out, "Output .npy")->required();
  wavlm
      ->add_option("--layer", w_layer,
                   "Hidden state 0..layers (0: encoder input; default: the last)")
      ->check(in_range(0, 64));
  wavlm->add_option("--device", w_device, "Where it runs")
      ->check(CLI::IsMember({"vulkan", "cpu"}))
      ->capture_default_str();
  wavlm->add_option("--window", w_win.window_seconds, "Seconds of audio per window (long audio)")
      ->check(in_range(0.1, 30))
      ->capture_default_str();
  wavlm
      ->add_option("--overlap", w_win.overlap_seconds,
                   "Seconds of extra context on each side of a window")
      ->check(in_range(0, 30))
      ->capture_default_str();
  wavlm->callback([] {
    io::check_run_files({w_audio, w_model}, {w_out});
    io::check_output_extension(w_out, {".npy"}, "features wavlm");
    Context ctx = model::make_context(w_device);
    const model::WavLMModel m = model::WavLMModel::load(ctx, w_model);
    const int layer = w_layer < 0 ? int(m.config().layers) : w_layer;
    const io::Audio a = prepare_audio(w_audio, m.config().sample_rate, NAN);
    const auto h = m.features(ctx, a.samples, {layer}, w_win);
    const int64_t E = m.config().hidden, frames = int64_t(h[0].size()) / E;
    io::write_npy(w_out, {frames, E}, h[0].data());
    std::printf("%s: %lld frames x %lld (hidden state %d of %lld, %.2f s)\n", w_out.c_str(),
                (long long)frames, (long long)E, layer, (long long)m.config().layers, a.seconds());
  });

  // ---- clip ----
  auto* clip = features->add_subcommand(
      "clip", "CLIP text embedding (HF model directory) -> float32 .npy [dim]");
  static std::string c_model, c_text, c_ids, c_out, c_device = "vulkan";
  static bool c_normalize = false;
  clip->add_option("-m,--model", c_model,
                   "Directory with config.json, weights, vocab.json + merges.txt")
      ->required();
  auto* text_opt = clip->add_option("--text", c_text, "Text to embed");
  auto* ids_opt =
      clip->add_option("--ids", c_ids, "Token ids instead of text, e.g. \"49406 320 49407\"");
  text_opt->excludes(ids_opt);
  clip->add_option("-o,--out", c_out, "Output .npy")->required();
  clip->add_flag("--normalize", c_normalize, "Scale to unit L2 norm");
  clip->add_option("--device", c_device, "Where it runs")
      ->check(CLI::IsMember({"vulkan", "cpu"}))
      ->capture_default_str();
  clip->callback([text_opt, ids_opt] {
    check(text_opt->count() + ids_opt->count() == 1, "features clip: give --text or --ids");
    io::check_run_files({c_model}, {c_out});
    io::check_output_extension(c_out, {".npy"}, "features clip");
    Context ctx = model::make_context(c_device);
    const model::ClipTextModel m = model::ClipTextModel::load(ctx, c_model);
    std::vector<int32_t> ids;
    if (ids_opt->count()) {
      ids = parse_ids(c_ids);
    } else {
      check(m.tokenizer() != nullptr,
            c_model + ": no vocab.json + merges.txt for --text (use --ids)");
      ids = m.tokenizer()->tokenize(c_text, size_t(m.config().positions));
    }
    const std::vector<float> e = m.embed(ctx, ids, c_normalize);
    io::write_npy(c_out, {int64_t(e.size())}, e.data());
    std::printf("%s: %zu floats from %zu tokens (pooled at %lld)\n", c_out.c_str(), e.size(),
                ids.size(), (long long)m.pool_index(ids));
  });
  for (CLI::App* sub : features->get_subcommands({})) add_threads_option(*sub);
}

}  // namespace casg::cli
