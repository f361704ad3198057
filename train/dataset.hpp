#pragma once
// Training data (docs/TRAINING.md "Data"): `casg data prepare` turns a dataset folder into a
// cache that training reads without decoding anything again.
//
// Layouts (PrepareOptions::layout; left empty: beat2 when the folder has smplxflame_30/, beat
// when it has speaker folders, else pairs; train/takes.hpp), takes sorted by path:
//   pairs  every X.bvh with a sibling X.wav, recursively (ZEGGS: .bvh + .wav pairs); a
//          transcript X.TextGrid / X.json / X.txt beside it is optional.
//   beat   BEAT v0.2.1: speaker folders <id>/<id>_<speaker>_<type>_<a>_<b>.bvh (any rate,
//          resampled) + .wav, the TextGrid its transcript (BEAT's .json is the face, its .txt
//          the semantic labels), X.txt and X.csv its semantic score and emotion per frame
//          (train/beat_labels.hpp, into clips/<i>.labels.npy); train_test_split.csv as beat2's,
//          else every 10th take of each speaker validates; `speakers` keeps those folders.
//   beat2  BEAT2 as published: smplxflame_30/X.npz (SMPL-X motion, motion/smplx.hpp, on the
//          skeleton of the body model `smplx_model`) + wave16k/X.wav, textgrid/X.TextGrid
//          optional; train_test_split.csv (id,type), when present, gives the split: train takes
//          train, val takes validate, test and additional takes stay out of the cache (counted).
//          Takes are named <speaker id>_<speaker>_...: `speakers` keeps those ids only.
//
// Cache folder (written to CACHE.partial, with a journal of the takes done so far that
// `resume` continues from, renamed to CACHE when complete):
//   index.json           format "casg-cache", fps, audio parameters, joints, window/stride of
//                        the text windows, the clips (name, source, frames, mirrored, val_from)
//                        and the skipped files with their errors
//   skeleton.bvh         the first take's skeleton (+ its frames: init_model takes stats from it)
//   stats_input.json     encoder-layout statistics (grouped std), motion/normalization format
//   stats_output.json    prediction-layout statistics (per-dimension std)
//   clips/<i>.pose.npy   [T, 6 + 15 J] encoder layout, raw units
//   clips/<i>.pred.npy   [T, 15 + 15 J] prediction layout, raw units
//   clips/<i>.audio.npy  [T, n_mels + 1] log-mel + energy at the motion rate
//   (model::audio_features) clips/<i>.text.npy   [windows, E] CLIP embedding of the words in window
//   k (frames
//                        [k stride, k stride + window)), a zero row when it has none; only
//                        with --clip
//   clips/<i>.wavlm.npy  [T, Dw] WavLM hidden state (windowed, WavLMModel::hidden_state)
//                        resampled to the motion rate as generation resamples it
//                        (kernels/resample); only with --wavlm
//   clips/<i>.labels.npy [T, 2] BEAT's semantic score and emotion per frame (zero where the
//                        take has no such file); only in the beat layout
// Split: val_from is the first validation frame of a clip: by file (every n-th take, whole) or,
// with val_seconds, the last seconds of every take. Mirrored copies inherit their source's split.
// Time-scaled copies (clips/<i>[_mirror]_x<speed>.*) resample the training part of a take: the
// motion with slerp, the mel and WavLM rows linearly (a pitch-keeping stretch; WavLM is not run
// again on stretched audio); the text windows hold the words of their source time.
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "model/config.hpp"
#include "motion/normalization.hpp"
#include "train/clip_rows.hpp"

namespace casg::train {

struct PrepareOptions {
  std::filesystem::path data, out;
  std::string layout;                 // "pairs", "beat", "beat2"; empty: detected
  std::filesystem::path smplx_model;  // SMPLX_*.npz, for beat2
  std::vector<std::string> speakers;  // beat, beat2: the speaker ids to keep; empty: all
  double fps = 30.0;
  bool mirror = true;
  // Speed factors of the copies (ZeroEGGS: 0.9 and 1); 1 is the take as recorded. Other speeds
  // are made of each take's training part and hold no validation frames.
  std::vector<double> time_scales{1.0};
  // The validation split, the first one set: the last val_seconds of every take, every
  // val_every-th take whole, the last val_fraction of every take. None set: the dataset's own
  // split file (beat2), else every 10th take when there are at least 10, else the last 10 % of
  // every take.
  double val_seconds = 0;
  int val_every = 0;
  double val_fraction = 0;
  std::filesystem::path clip_dir;        // CLIP text model; empty: no text embeddings
  std::filesystem::path clip_tokenizer;  // default: the model's own, else the bundled data/clip
  int text_window = 32, text_stride = 16;
  std::filesystem::path wavlm_dir;  // WavLM model; empty: no high-level audio features
  int wavlm_layer = -1;             // hidden state (negative: from the end)
  bool wavlm_on_cpu = false;        // the CPU backend instead of Vulkan
  bool overwrite =
      false;  // replace a cache already at `out` (never anything else: io/output_dir.hpp)
  // Continue the preparation an earlier run (same options, same takes) left unfinished in
  // `out`.partial: its finished takes are kept, the rest done (train/prepare_journal.hpp).
  bool resume = false;
  bool verbose = true;
};

constexpr int kDefaultValEvery = 10;
constexpr double kDefaultValFraction = 0.1;

struct PrepareReport {
  int takes = 0, clips = 0, skipped = 0;  // clips: every copy written (mirrors, speeds)
  std::string split;                      // the validation split used, in words
  int64_t frames = 0;
  std::vector<std::string> errors;  // one line per skipped file
};

// Fails unless every speed lies in [0.5, 2] and none repeats.
void check_time_scales(const std::vector<double>& scales);

// The audio/motion parameters come from `model` (fps overridden by opt.fps). opt.out follows
// io/output_dir.hpp: refused before any work unless it is new or (with opt.overwrite) a cache.
PrepareReport prepare_cache(const PrepareOptions& opt, const model::ModelConfig& model);

// BEAT's per-frame annotations a BEAT cache's clips carry: the semantic score and the emotion
// (train/beat_labels.hpp).
constexpr int kLabelColumns = 2;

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
  int Dp = 0, Dpred = 0, F = 0, text_dim = 0, text_window = 0, text_stride = 0;
  motion::NormStats in_stats, out_stats;
  CacheWavlm wavlm;
  int labels = 0;  // columns of the clips' labels: kLabelColumns in a BEAT cache, else 0
  std::vector<CacheClip> clips;
  int skipped = 0;
};
// Maps every clip's files and checks their shapes and values (every one finite), one clip at a
// time, releasing each clip's pages once checked: memory stays at a clip's size, whatever the
// cache's.
Cache load_cache(const std::filesystem::path& dir);
// The front end's statistics over the training frames of every clip, for the model's
// norm.audio.*: the mean per feature and one std for all features (the deviations from each
// feature's own mean, pooled; + 1e-10), so the bands keep their relative energies as ZeroEGGS'
// single audio std keeps them.
motion::NormStats audio_statistics(const Cache& cache);
// Fails naming the first field of the model's config that does not match the cache (a model with
// a WavLM branch needs the cache's WavLM features of the same model layer).
void check_cache_matches(const Cache& cache, const model::ModelConfig& c);
// Gives a config without a WavLM branch the one the cache's features were computed for.
void attach_cache_wavlm(const Cache& cache, model::ModelConfig& c);

// A window: clip index and first frame.
struct Window {
  int clip = 0;
  int64_t start = 0;
};
// Windows of `length` frames every `stride` frames inside the train part [0, val_from) (train)
// or inside the validation part [val_from, frames) (validation).
std::vector<Window> make_windows(const Cache& cache, int64_t length, int64_t stride,
                                 bool validation);
// At most `most` of `windows`, evenly spaced, in order (all of them when most is 0 or more).
std::vector<Window> spread_windows(const std::vector<Window>& windows, int64_t most);

// The CLIP embedding [text_dim] of the text window a window starts in, or nullptr when the
// cache has no text or that window has no words (its zero row).
const float* window_text(const Cache& cache, const Window& w);

// Seeded epoch shuffling: batch k of epoch e is the same on every run and after a resume. The
// position (epoch, cursor) is all the state there is.
class WindowSampler {
 public:
  WindowSampler() = default;
  WindowSampler(std::vector<Window> windows, uint64_t seed);
  // The next `batch` windows (wrapping into the next epoch, reshuffled).
  std::vector<Window> next(int64_t batch);
  int64_t epoch() const { return epoch_; }
  int64_t cursor() const { return cursor_; }
  void seek(int64_t epoch, int64_t cursor);
  size_t size() const { return windows_.size(); }

 private:
  void shuffle();
  std::vector<Window> windows_, order_;
  uint64_t seed_ = 0;
  int64_t epoch_ = 0, cursor_ = 0;
};

}  // namespace casg::train
