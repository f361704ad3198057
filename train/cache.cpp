#include "train/cache.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <string_view>
#include <type_traits>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/json_value.hpp"
#include "io/npy.hpp"
#include "io/run_files.hpp"

namespace casg::train {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// index.json's version: 2 marks a window without words by a zero text row.
constexpr int kCacheVersion = 2;

// An audio setting in an error message: true/false, or the shortest decimal that reads back as
// the same number (7600, -23.5).
template <class T>
std::string setting_text(T v) {
  if constexpr (std::is_same_v<T, bool>) {
    return v ? "true" : "false";
  } else {
    char b[32];
    return std::string(b, std::to_chars(b, b + sizeof b, v).ptr);
  }
}

}  // namespace

ClipRows load_rows(const fs::path& p, int64_t rows, int64_t cols) {
  auto a = std::make_shared<const io::MappedNpy>(p);
  check(a->shape().size() == 2 && a->shape()[0] == rows && a->shape()[1] == cols,
        p.string() + ": unexpected shape (the cache is damaged: prepare it again)");
  // NaN here would train a model of NaN weights and save it as trained.
  const float* v = a->data();
  for (size_t i = 0; i < a->size(); ++i)
    check(std::isfinite(v[i]), [&] {
      return p.string() + ": row " + std::to_string(i / size_t(cols)) + ", column " +
             std::to_string(i % size_t(cols)) +
             " is not finite (the cache is damaged: prepare it again)";
    });
  a->release();
  return ClipRows(std::move(a));
}

void write_clip(const fs::path& dir, const CacheClip& c, int Dp, int Dpred, int F, int E, int Dw,
                int L) {
  const std::string base = (dir / c.name).string();
  io::write_npy(base + ".pose.npy", {c.frames, Dp}, c.pose.data());
  io::write_npy(base + ".pred.npy", {c.frames, Dpred}, c.pred.data());
  io::write_npy(base + ".audio.npy", {c.frames, F}, c.audio.data());
  if (E > 0) io::write_npy(base + ".text.npy", {int64_t(c.text.size()) / E, E}, c.text.data());
  if (Dw > 0) io::write_npy(base + ".wavlm.npy", {c.frames, Dw}, c.wavlm.data());
  if (L > 0) io::write_npy(base + ".labels.npy", {c.frames, L}, c.labels.data());
}

json cache_clip_entry(const CacheClip& c, int text_dim) {
  return {
      {"name", c.name},         {"source", c.source},
      {"speaker", c.speaker},   {"frames", c.frames},
      {"mirrored", c.mirrored}, {"time_scale", c.time_scale},
      {"val_from", c.val_from}, {"text_windows", text_dim ? int64_t(c.text.size()) / text_dim : 0}};
}

void write_cache_index(const fs::path& dir, const Cache& head, const std::string& text_model,
                       const json& clips, const std::vector<std::string>& skipped,
                       const std::string& split) {
  json idx;
  idx["format"] = kCacheDir.format;
  idx["version"] = kCacheVersion;
  idx["fps"] = head.fps;
  idx["sample_rate"] = head.sample_rate;
  idx["audio"] = json::object();
  visit_audio_settings([&](const char* key, const auto& v) { idx["audio"][key] = v; }, head);
  idx["joints"] = head.joints;
  idx["pose_dims"] = head.Dp;
  idx["prediction_dims"] = head.Dpred;
  idx["audio_features"] = head.F;
  idx["text"] = {{"dim", head.text_dim},
                 {"window", head.text_window},
                 {"stride", head.text_stride},
                 {"model", text_model}};
  const CacheWavlm& w = head.wavlm;
  if (w.dim > 0)
    idx["wavlm"] = {{"model", w.model},
                    {"dim", w.dim},
                    {"hidden_state", w.hidden_state},
                    {"layers", w.layers},
                    {"rate", w.rate}};
  else
    idx["wavlm"] = nullptr;
  idx["labels"] =
      head.labels > 0 ? json(std::vector<std::string>{"semantic", "emotion"}) : json(nullptr);
  idx["clips"] = clips;
  idx["skipped"] = skipped;
  idx["split"] = split;
  // The skipped takes' reasons may quote the bytes of a damaged file: replaced, since JSON holds
  // UTF-8 only.
  io::write_file_atomic(dir / kCacheDir.marker,
                        idx.dump(1, ' ', false, json::error_handler_t::replace));
}

motion::NormStats audio_statistics(const Cache& cache) {
  // One pass, each clip's pages released after it: sums and sums of squares in double (log-mel
  // values are small and n is at most ~1e8, so sq - sum^2/n keeps its digits).
  const size_t F = size_t(cache.F);
  std::vector<double> sum(F, 0.0), sq(F, 0.0);
  int64_t n = 0;
  for (const CacheClip& c : cache.clips) {
    for (int64_t t = 0; t < c.val_from; ++t, ++n)
      for (size_t k = 0; k < F; ++k) {
        const double v = c.audio[size_t(t) * F + k];
        sum[k] += v;
        sq[k] += v * v;
      }
    c.audio.release();
  }
  check(n > 0, cache.dir.string() + ": no training frames for the audio statistics");
  motion::NormStats s;
  s.mean.resize(F);
  double dev = 0;
  for (size_t k = 0; k < F; ++k) {
    s.mean[k] = float(sum[k] / double(n));
    dev += std::max(0.0, sq[k] - sum[k] * sum[k] / double(n));
  }
  s.std.assign(F, float(std::sqrt(dev / double(n * int64_t(F))) + 1e-10));
  return s;
}

Cache load_cache(const fs::path& dir) {
  io::declare_input(dir);  // every file of the folder is an input of the run (io/run_files.hpp)
  const fs::path ip = dir / "index.json";
  check(fs::exists(ip), ip.string() + ": missing (not a cache made by `casg data prepare`)");
  json j;
  try {
    j = json::parse(io::read_file(ip));
  } catch (const json::exception& e) {
    fail(ip.string() + ": " + e.what());
  }
  check(j.is_object() && j.value("format", "") == kCacheDir.format,
        ip.string() + ": not a casg cache index");
  Cache c;
  c.dir = dir;
  // A cache prepared before casg recorded an audio setting cannot be checked against a model's:
  // refused naming it, not read with a guessed default.
  visit_audio_settings(
      [&](const char* key, const auto&) {
        check(j.contains("audio") && j["audio"].is_object() && j["audio"].contains(key),
              ip.string() + ": audio." + key +
                  " is missing (a cache prepared before casg recorded it): run `casg data "
                  "prepare` again");
      },
      c);
  const std::string damaged = " (the cache is damaged: prepare it again)";
  // Every field of the index, of the right type and range, before any clip is read.
  json clip_list;
  try {
    clip_list = j.at("clips");
    const auto num = [&](const json& v, const char* key) {
      return io::json_as<double>(v, ip.string() + ": " + key);
    };
    const auto count = [&](const json& v, const char* key) {
      return io::json_as<int>(v, ip.string() + ": " + key);
    };
    c.fps = num(j.at("fps"), "fps");
    c.sample_rate = count(j.at("sample_rate"), "sample_rate");
    visit_audio_settings(
        [&](const char* key, auto& v) {
          v = io::json_as<std::decay_t<decltype(v)>>(j["audio"][key],
                                                     ip.string() + ": audio." + key);
        },
        c);
    c.joints = count(j.at("joints"), "joints");
    c.Dp = count(j.at("pose_dims"), "pose_dims");
    c.Dpred = count(j.at("prediction_dims"), "prediction_dims");
    c.F = count(j.at("audio_features"), "audio_features");
    c.text_dim = count(j.at("text").at("dim"), "text.dim");
    c.text_window = count(j.at("text").at("window"), "text.window");
    c.text_stride = count(j.at("text").at("stride"), "text.stride");
    const int version = count(j.at("version"), "version");
    check(version >= 1 && version <= kCacheVersion,
          ip.string() + ": cache version " + std::to_string(version) +
              " is not one this casg reads: run casg data prepare again");
    // Version 1 embedded the empty string for a window without words, which reads as words.
    check(version > 1 || c.text_dim == 0,
          ip.string() +
              ": a version-1 cache with text embeddings (its word-less "
              "windows are not marked): run casg data prepare again");
    c.skipped = int(j.at("skipped").size());
    if (j.contains("wavlm") && !j["wavlm"].is_null()) {
      const json& w = j["wavlm"];
      c.wavlm.model = io::json_as<std::string>(w.at("model"), ip.string() + ": wavlm.model");
      c.wavlm.dim = count(w.at("dim"), "wavlm.dim");
      c.wavlm.hidden_state = count(w.at("hidden_state"), "wavlm.hidden_state");
      c.wavlm.layers = count(w.at("layers"), "wavlm.layers");
      c.wavlm.rate = num(w.at("rate"), "wavlm.rate");
    }
    if (j.contains("labels") && !j["labels"].is_null()) {
      check(j["labels"].is_array() && j["labels"].size() == size_t(kLabelColumns),
            ip.string() + ": labels: expected the " + std::to_string(kLabelColumns) +
                " label columns");
      c.labels = kLabelColumns;
    }
  } catch (const json::exception& e) {
    fail(ip.string() + ": " + e.what() + damaged);
  } catch (const Error& e) {  // a field of the wrong type (io::json_as)
    fail(e.what() + damaged);
  }
  check(clip_list.is_array(), ip.string() + ": \"clips\" is not a list" + damaged);
  check(c.fps > 0 && c.joints > 0 && c.Dp > 0 && c.Dpred > 0 && c.F > 0 && c.text_dim >= 0 &&
            c.wavlm.dim >= 0,
        ip.string() + ": a size or rate is not positive" + damaged);
  c.in_stats = motion::load_stats(dir / "stats_input.json");
  c.out_stats = motion::load_stats(dir / "stats_output.json");
  for (const json& jc : clip_list) {
    CacheClip k;
    int64_t text_windows = 0;
    try {
      const std::string at = ip.string() + ": clip " + std::to_string(c.clips.size()) + ": ";
      k.name = io::json_as<std::string>(jc.at("name"), at + "name");
      k.source = io::json_as<std::string>(jc.at("source"), at + "source");
      k.mirrored = io::json_as<bool>(jc.at("mirrored"), at + "mirrored");
      k.time_scale = jc.contains("time_scale")
                         ? io::json_as<double>(jc["time_scale"], at + "time_scale")
                         : 1.0;
      k.frames = io::json_as<int64_t>(jc.at("frames"), at + "frames");
      k.val_from = io::json_as<int64_t>(jc.at("val_from"), at + "val_from");
      if (c.text_dim > 0)
        text_windows = io::json_as<int64_t>(jc.at("text_windows"), at + "text_windows");
      if (jc.contains("speaker"))
        k.speaker = io::json_as<std::string>(jc["speaker"], at + "speaker");
    } catch (const json::exception& e) {
      fail(ip.string() + ": clip " + std::to_string(c.clips.size()) + ": " + e.what() + damaged);
    } catch (const Error& e) {
      fail(e.what() + damaged);
    }
    check(!k.name.empty() && k.name.find('/') == std::string::npos &&
              k.name.find("..") == std::string::npos,
          ip.string() + ": clip name '" + k.name + "' is not a file name" + damaged);
    check(k.frames >= 0 && k.val_from >= 0 && k.val_from <= k.frames && text_windows >= 0,
          ip.string() + ": clip '" + k.name + "': val_from " + std::to_string(k.val_from) +
              " outside its " + std::to_string(k.frames) + " frames" + damaged);
    const std::string base = (dir / "clips" / k.name).string();
    k.pose = load_rows(base + ".pose.npy", k.frames, c.Dp);
    k.pred = load_rows(base + ".pred.npy", k.frames, c.Dpred);
    k.audio = load_rows(base + ".audio.npy", k.frames, c.F);
    if (c.text_dim > 0) k.text = load_rows(base + ".text.npy", text_windows, c.text_dim);
    if (c.wavlm.dim > 0) k.wavlm = load_rows(base + ".wavlm.npy", k.frames, c.wavlm.dim);
    if (c.labels > 0) k.labels = load_rows(base + ".labels.npy", k.frames, c.labels);
    c.clips.push_back(std::move(k));
  }
  return c;
}

void check_cache_matches(const Cache& cache, const model::ModelConfig& m) {
  auto same = [&](bool ok, const std::string& field) {
    check(ok, cache.dir.string() + ": the cache's " + field + " does not match the model's config");
  };
  same(std::abs(cache.fps - m.fps) < 1e-9, "fps");
  // Every audio setting that differs, in one line: the features were computed with the cache's,
  // and generation computes them with the model's.
  std::string differ;
  const auto compare = [&](const char* key, const auto& in_cache, const auto& in_model) {
    if (in_cache == in_model) return;
    // The target loudness changes no feature while neither normalises loudness.
    if (std::string_view(key) == "loudness_lufs" && !cache.loudness_normalize &&
        !m.loudness_normalize)
      return;
    const bool first = differ.empty();
    differ += std::string(first ? "" : ", ") + key + " " + setting_text(in_cache) +
              (first ? " (cache) vs " : " vs ") + setting_text(in_model) +
              (first ? " (model)" : "");
  };
  compare("sample_rate", cache.sample_rate, m.sample_rate);
  visit_audio_settings(compare, cache, m);
  check(differ.empty(),
        cache.dir.string() +
            ": the cache's audio settings differ from the model's config: " + differ +
            "; prepare a cache with the model's config (casg data prepare "
            "--config MODEL/config.json)");
  same(cache.joints == m.joints, "joint count");
  same(cache.Dp == m.pose_dims() && cache.Dpred == m.prediction_dims(), "feature widths");
  if (!m.has_wavlm()) return;
  const CacheWavlm& w = cache.wavlm;
  check(w.dim > 0, cache.dir.string() + ": the model has a WavLM branch (" + m.wavlm_path +
                       ") but the cache has no WavLM features (prepare it with --wavlm DIR)");
  same(w.dim == m.wavlm_dim, "WavLM width");
  same((m.wavlm_layer < 0 ? w.layers + 1 + m.wavlm_layer : m.wavlm_layer) == w.hidden_state,
       "WavLM layer");
  same(std::abs(w.rate - m.wavlm_rate) < 1e-6, "WavLM frame rate");
}

void attach_cache_wavlm(const Cache& cache, model::ModelConfig& c) {
  if (cache.wavlm.dim == 0 || c.has_wavlm()) return;
  c.wavlm_path = cache.wavlm.model;
  c.wavlm_dim = cache.wavlm.dim;
  c.wavlm_layer = cache.wavlm.hidden_state;
  c.wavlm_rate = cache.wavlm.rate;
}

}  // namespace casg::train
