#include "model/config.hpp"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <type_traits>
#include <utility>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/audio.hpp"
#include "io/json_value.hpp"

namespace casg::model {

using nlohmann::json;

void ModelConfig::validate() const {
  auto pos = [](int v, const char* name) {
    check(v > 0,
          std::string("model config: ") + name + " must be positive, got " + std::to_string(v));
  };
  // Upper bounds too: sizes far past any model's would only allocate without end.
  auto at_most = [](int64_t v, int64_t max, const char* name) {
    check(v <= max, std::string("model config: ") + name + " = " + std::to_string(v) +
                        " is more than " + std::to_string(max));
  };
  check(fps > 0 && fps <= 1000, "model config: fps must be in (0, 1000]");
  check(sample_rate >= io::kMinSampleRate && sample_rate <= io::kMaxSampleRate,
        "model config: sample_rate must be " + std::to_string(io::kMinSampleRate) + "-" +
            std::to_string(io::kMaxSampleRate) + " Hz");
  for (const auto& [v, name] : {std::pair<int64_t, const char*>{n_fft, "n_fft"},
                                {hop, "hop"},
                                {n_mels, "n_mels"},
                                {audio_channels, "audio_channels"},
                                {audio_dim, "audio_dim"},
                                {joints, "joints"},
                                {style_dim, "style_dim"},
                                {style_hidden, "style_hidden"},
                                {hidden, "hidden"},
                                {sem_hidden, "sem.hidden"},
                                {sem_latent, "sem.latent"},
                                {sem_codes, "sem.codes"},
                                {sem_window, "sem.window"},
                                {sem_stride, "sem.stride"},
                                {wavlm_dim, "wavlm.dim"},
                                {wavlm_embed, "wavlm.embed"}})
    at_most(v, 1 << 16, name);
  for (const auto& [v, name] : {std::pair<int64_t, const char*>{layers, "layers"},
                                {sem_layers, "sem.layers"},
                                {style_blocks, "style_blocks"},
                                {style_heads, "style_heads"}})
    at_most(v, 64, name);
  pos(sample_rate, "sample_rate");
  pos(n_fft, "n_fft");
  pos(hop, "hop");
  pos(n_mels, "n_mels");
  pos(audio_channels, "audio_channels");
  pos(audio_dim, "audio_dim");
  check(audio_kernel > 0 && audio_kernel % 2 == 1, "model config: audio_kernel must be odd");
  pos(joints, "joints");
  pos(style_dim, "style_dim");
  pos(style_hidden, "style_hidden");
  check(style_kernel > 0 && style_kernel % 2 == 1, "model config: style_kernel must be odd");
  check(style_heads > 0 && style_dim % style_heads == 0,
        "model config: style_heads must divide style_dim");
  check(style_blocks >= 0, "model config: style_blocks must be >= 0");
  check(hidden > 0 && hidden % 4 == 0, "model config: hidden must be a positive multiple of 4");
  pos(layers, "layers");
  check(head == "regression" || head == "mdn" || head == "tokens",
        "model config: generator.head must be \"regression\", \"mdn\" or \"tokens\", got \"" +
            head + "\"");
  check(!token_head() || (sem_enabled && !sem_single_code),
        "model config: generator.head \"tokens\" needs the temporal SEM (sem.enabled, not "
        "single_code)");
  if (mdn_head()) {
    pos(mixtures, "generator.mixtures");
    at_most(mixtures, 64, "generator.mixtures");
  }
  if (has_wavlm()) {
    pos(wavlm_dim, "wavlm.dim");
    pos(wavlm_embed, "wavlm.embed");
    check(wavlm_rate > 0, "model config: wavlm.rate must be positive");
  }
  pos(sem_hidden, "sem.hidden");
  pos(sem_layers, "sem.layers");
  pos(sem_latent, "sem.latent");
  pos(sem_codes, "sem.codes");
  pos(sem_window, "sem.window");
  check(sem_stride > 0 && sem_window % sem_stride == 0,
        "model config: sem.stride must be positive and divide sem.window (" +
            std::to_string(sem_window) + "), got " + std::to_string(sem_stride));
  check(!sem_single_code || sem_stride == sem_window,
        "model config: a single-code SEM has sem.stride = sem.window");
  check(sem_upsample == "hold" || sem_upsample == "linear",
        "model config: sem.upsample must be \"hold\" or \"linear\", got \"" + sem_upsample + "\"");
  check(sem_weight >= 0 && sem_weight <= 1, "model config: sem.weight must be in [0, 1]");
}

ModelConfig preset_config(const std::string& name) {
  ModelConfig c;
  c.preset = name;
  if (name == "casg-base") {
    // defaults above are casg-base
  } else if (name == "casg-small") {
    c.audio_channels = 32;
    c.audio_dim = 32;
    c.wavlm_embed = 32;
    c.style_dim = 32;
    c.style_hidden = 64;
    c.style_heads = 2;
    c.hidden = 256;
    c.sem_hidden = 64;
    c.sem_latent = 32;
    c.sem_codes = 64;
  } else {
    fail("unknown preset '" + name + "' (expected casg-base or casg-small)");
  }
  return c;
}

std::string config_json(const ModelConfig& c) {
  json j;
  j["format"] = kModelDir.format;
  j["version"] = kConfigVersion;
  j["preset"] = c.preset;
  j["trained"] = c.trained;
  j["fps"] = c.fps;
  j["sample_rate"] = c.sample_rate;
  j["audio"] = {{"n_fft", c.n_fft},
                {"hop", c.hop},
                {"n_mels", c.n_mels},
                {"fmin", c.fmin},
                {"fmax", c.fmax},
                {"loudness_normalize", c.loudness_normalize},
                {"loudness_lufs", c.loudness_lufs},
                {"channels", c.audio_channels},
                {"kernel", c.audio_kernel},
                {"dim", c.audio_dim},
                {"normalize", c.normalize_audio}};
  if (c.has_wavlm())
    j["wavlm"] = {{"path", c.wavlm_path},
                  {"dim", c.wavlm_dim},
                  {"layer", c.wavlm_layer},
                  {"rate", c.wavlm_rate},
                  {"embed", c.wavlm_embed}};
  else
    j["wavlm"] = nullptr;
  j["features"] = {{"joints", c.joints},
                   {"pose_layout", "encoder"},
                   {"pose_dims", c.pose_dims()},
                   {"prediction_layout", "prediction"},
                   {"prediction_dims", c.prediction_dims()},
                   {"root_joint", c.root_joint},
                   {"direction_joint", c.direction_joint}};
  j["gesture_encoder"] = {{"dim", c.style_dim},
                          {"hidden", c.style_hidden},
                          {"kernel", c.style_kernel},
                          {"heads", c.style_heads},
                          {"blocks", c.style_blocks}};
  j["generator"] = {{"hidden", c.hidden}, {"layers", c.layers}, {"head", c.head}};
  if (c.mdn_head()) j["generator"]["mixtures"] = c.mixtures;
  j["sem"] = {{"enabled", c.sem_enabled},   {"hidden", c.sem_hidden},
              {"layers", c.sem_layers},     {"latent", c.sem_latent},
              {"codes", c.sem_codes},       {"window", c.sem_window},
              {"stride", c.sem_stride},     {"single_code", c.sem_single_code},
              {"upsample", c.sem_upsample}, {"weight", c.sem_weight}};
  return j.dump(2) + "\n";
}

void save_config(const std::filesystem::path& path, const ModelConfig& c) {
  c.validate();
  io::write_file_atomic(path, config_json(c));
}

namespace {

// A field of exactly its type (io/json_value.hpp), when present.
template <class T>
void get(const json& obj, const char* key, T& out) {
  if (obj.contains(key) && !obj[key].is_null()) out = io::json_as<T>(obj[key], key);
}

}  // namespace

ModelConfig load_config(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::string text;
  try {
    text = io::read_file(path);
  } catch (const std::exception& e) {
    fail(file + ": cannot read the model config (" + e.what() + ")");
  }
  ModelConfig c;
  try {
    const json j = json::parse(text);
    check(j.is_object(), file + ": not a JSON object");
    check(j.value("format", std::string()) == kModelDir.format,
          file + ": not a CASG model config (\"format\" is not \"" + kModelDir.format + "\")");
    const int version = j.value("version", 0);
    check(version >= 1 && version <= kConfigVersion,
          file + ": config version " + std::to_string(version) + " is not one this casg reads (1-" +
              std::to_string(kConfigVersion) + ")");
    get(j, "preset", c.preset);
    get(j, "trained", c.trained);
    get(j, "fps", c.fps);
    get(j, "sample_rate", c.sample_rate);
    // Absent in the configs of models trained before audio normalisation: raw rows.
    c.normalize_audio = false;
    if (j.contains("audio")) {
      const json& a = j["audio"];
      get(a, "n_fft", c.n_fft);
      get(a, "hop", c.hop);
      get(a, "n_mels", c.n_mels);
      get(a, "fmin", c.fmin);
      get(a, "fmax", c.fmax);
      get(a, "loudness_normalize", c.loudness_normalize);
      get(a, "loudness_lufs", c.loudness_lufs);
      get(a, "channels", c.audio_channels);
      get(a, "kernel", c.audio_kernel);
      get(a, "dim", c.audio_dim);
      get(a, "normalize", c.normalize_audio);
    }
    if (j.contains("wavlm") && !j["wavlm"].is_null()) {
      const json& w = j["wavlm"];
      get(w, "path", c.wavlm_path);
      check(!c.wavlm_path.empty(), file + ": wavlm.path is empty (use null for no WavLM branch)");
      get(w, "dim", c.wavlm_dim);
      get(w, "layer", c.wavlm_layer);
      get(w, "rate", c.wavlm_rate);
      get(w, "embed", c.wavlm_embed);
    }
    if (j.contains("features")) {
      const json& f = j["features"];
      get(f, "joints", c.joints);
      get(f, "root_joint", c.root_joint);
      get(f, "direction_joint", c.direction_joint);
      if (f.contains("pose_dims"))
        check(f["pose_dims"].get<int>() == c.pose_dims(),
              file + ": features.pose_dims does not match 6 + 15 * joints");
      if (f.contains("prediction_dims"))
        check(f["prediction_dims"].get<int>() == c.prediction_dims(),
              file + ": features.prediction_dims does not match 15 + 15 * joints");
    }
    if (j.contains("gesture_encoder")) {
      const json& g = j["gesture_encoder"];
      get(g, "dim", c.style_dim);
      get(g, "hidden", c.style_hidden);
      get(g, "kernel", c.style_kernel);
      get(g, "heads", c.style_heads);
      get(g, "blocks", c.style_blocks);
    }
    if (j.contains("generator")) {
      get(j["generator"], "hidden", c.hidden);
      get(j["generator"], "layers", c.layers);
      get(j["generator"], "head", c.head);
      get(j["generator"], "mixtures", c.mixtures);
    }
    if (j.contains("sem")) {
      const json& s = j["sem"];
      get(s, "enabled", c.sem_enabled);
      get(s, "hidden", c.sem_hidden);
      get(s, "layers", c.sem_layers);
      get(s, "latent", c.sem_latent);
      get(s, "codes", c.sem_codes);
      get(s, "window", c.sem_window);
      get(s, "weight", c.sem_weight);
      get(s, "stride", c.sem_stride);
      get(s, "single_code", c.sem_single_code);
      get(s, "upsample", c.sem_upsample);
    }
    // Version 1 had a single-code SEM: one code per window, the decoder from a zero state. Its
    // weights are read as exactly that design (docs/MODEL.md "Config versions").
    if (version == 1) {
      c.sem_single_code = true;
    }
    if (c.sem_single_code) c.sem_stride = c.sem_window;
  } catch (const json::exception& e) {
    fail(file + ": invalid model config: " + e.what());
  } catch (const Error& e) {
    fail(file + ": " + e.what());
  }
  try {
    c.validate();
  } catch (const Error& e) {
    fail(file + ": " + e.what());
  }
  return c;
}

}  // namespace casg::model
