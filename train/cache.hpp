#pragma once
// The training cache `casg data prepare` writes (train/prepare.hpp) and training reads without
// decoding anything again: its format, its reader and writer, and the check that a model may
// train on it.
//
// Cache folder (written to CACHE.partial, with a journal of the takes done so far that
// `resume` continues from, renamed to CACHE when complete):
//   index.json           format "casg-cache", fps, sample_rate, the audio front end's settings
//                        ("audio": visit_audio_settings), joints, window/stride of the text
//                        windows, the clips (name, source, frames, mirrored, val_from) and the
//                        skipped files with their errors
//   skeleton.bvh         the first take's skeleton (+ its frames: init_model takes stats from it)
//   stats_input.json     encoder-layout statistics (grouped std), motion/normalization format
//   stats_output.json    prediction-layout statistics (per-dimension std)
//   clips/<i>.pose.npy   [T, 6 + 15 J] encoder layout, raw units
//   clips/<i>.pred.npy   [T, 15 + 15 J] prediction layout, raw units
//   clips/<i>.audio.npy  [T, n_mels + 1] log-mel + energy at the motion rate
//                        (model::audio_features)
//   clips/<i>.text.npy   [windows, E] CLIP embedding of the words in window k (frames
//                        [k stride, k stride + window)), a zero row when it has none; only
//                        with --clip
//   clips/<i>.wavlm.npy  [T, Dw] WavLM hidden state (windowed, WavLMModel::hidden_state)
//                        resampled to the motion rate as generation resamples it
//                        (kernels/resample); only with --wavlm
//   clips/<i>.labels.npy [T, 2] BEAT's semantic score and emotion per frame (zero where the
//                        take has no such file); only in the beat layout
#include <cstdint>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "io/output_dir.hpp"
#include "model/config.hpp"
#include "motion/normalization.hpp"
#include "train/clip_rows.hpp"

namespace casg::train {

// What makes a directory a cache (index.json's format): the one thing `--overwrite` may replace.
inline const io::OutputDirRule kCacheDir{"cache", "index.json", "casg-cache"};

// BEAT's per-frame annotations a BEAT cache's clips carry: the semantic score and the emotion
// (train/beat_labels.hpp).
constexpr int kLabelColumns = 2;

// The settings of the audio front end besides the sample rate, each of which changes the
// cached features: loudness (model::prepare_model_audio) and the mel (model::audio_features).
// A model trains only on a cache made with every one of them equal to its own. index.json's
// "audio" and the model's config.json's "audio" name them alike, and Cache and
// model::ModelConfig hold them under those names, so this one list serves the index's writer
// and reader and the check: fn(name, s.field...) for each field, of one object or of several.
template <class Fn, class... Settings>
void visit_audio_settings(Fn&& fn, Settings&... s) {
  fn("n_fft", s.n_fft...);
  fn("hop", s.hop...);
  fn("n_mels", s.n_mels...);
  fn("fmin", s.fmin...);
  fn("fmax", s.fmax...);
  fn("loudness_normalize", s.loudness_normalize...);
  fn("loudness_lufs", s.loudness_lufs...);
}

struct CacheClip {
  std::string name, source, speaker;  // speaker: BEAT and BEAT2's id, else empty
  bool mirrored = false;
  double time_scale = 1;  // the copy plays this many times as fast as the take
  int64_t frames = 0, val_from = 0;
  ClipRows pose, pred, audio, text, wavlm, labels;  // row-major, see above; mapped once loaded
  // What the clip's mapped files have paged in leaves the process's memory (the trainers call
  // it for a batch's clips once its windows are copied out).
  void release() const {
    for (const ClipRows* r : {&pose, &pred, &audio, &text, &wavlm, &labels}) r->release();
  }
};

// The WavLM features of a cache: hidden state `hidden_state` of `layers` + 1, `dim` wide,
// computed at `rate` frames/s by the model in `model`; dim 0 = none.
struct CacheWavlm {
  std::string model;
  int dim = 0, hidden_state = 0, layers = 0;
  double rate = 0;
};

struct Cache {
  std::filesystem::path dir;
  double fps = 30;
  int sample_rate = 16000, n_fft = 800, hop = 200, n_mels = 80, joints = 0;
  double fmin = 20, fmax = 7600;
  bool loudness_normalize = false;
  double loudness_lufs = -20;
  int Dp = 0, Dpred = 0, F = 0, text_dim = 0, text_window = 0, text_stride = 0;
  motion::NormStats in_stats, out_stats;
  CacheWavlm wavlm;
  int labels = 0;  // columns of the clips' labels: kLabelColumns in a BEAT cache, else 0
  std::vector<CacheClip> clips;
  int skipped = 0;
};
// Maps every clip's files and checks their shapes and values (every one finite), one clip at a
// time, releasing each clip's pages once checked: memory stays at a clip's size, whatever the
// cache's. An index without one of the audio settings (a cache prepared before casg recorded
// it) is refused naming it.
Cache load_cache(const std::filesystem::path& dir);
// The front end's statistics over the training frames of every clip, for the model's
// norm.audio.*: the mean per feature and one std for all features (the deviations from each
// feature's own mean, pooled; + 1e-10), so the bands keep their relative energies as ZeroEGGS'
// single audio std keeps them.
motion::NormStats audio_statistics(const Cache& cache);
// Fails unless the model's config matches the cache: the frame rate, then the sample rate and
// audio settings (every one that differs named in one line, with both values), then the joints,
// feature widths and (a model with a WavLM branch) the cache's WavLM features of the same model
// layer.
void check_cache_matches(const Cache& cache, const model::ModelConfig& c);
// Gives a config without a WavLM branch the one the cache's features were computed for.
void attach_cache_wavlm(const Cache& cache, model::ModelConfig& c);

// Writing a cache (train/prepare.cpp).
// The file's rows, mapped, checked and released again (load_cache's promise).
ClipRows load_rows(const std::filesystem::path& p, int64_t rows, int64_t cols);
// The clip's files in `clips_dir`: Dp, Dpred, F, E, Dw, L are the widths of its pose, pred, audio,
// text, wavlm and labels rows (0: the cache has none of that kind).
void write_clip(const std::filesystem::path& clips_dir, const CacheClip& c, int Dp, int Dpred,
                int F, int E, int Dw, int L);
// The clip's entry in index.json (`text_dim` the width of its text rows, 0: none).
nlohmann::json cache_clip_entry(const CacheClip& c, int text_dim);
// index.json in `dir`: `head` gives the rates, audio settings, joints, widths, text and WavLM
// records (its clips are not read), `text_model` the CLIP model of the text rows, `clips` the
// clips' entries (cache_clip_entry), `skipped` the files left out and why, `split` the
// validation split in words.
void write_cache_index(const std::filesystem::path& dir, const Cache& head,
                       const std::string& text_model, const nlohmann::json& clips,
                       const std::vector<std::string>& skipped, const std::string& split);

}  // namespace casg::train
