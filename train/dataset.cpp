#include "train/dataset.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/json_value.hpp"
#include "io/npy.hpp"
#include "io/output_dir.hpp"
#include "io/progress.hpp"
#include "io/transcript.hpp"
#include "kernels/parallel.hpp"
#include "kernels/resample.hpp"
#include "model/audio_encoder.hpp"
#include "model/clip_text.hpp"
#include "model/pipeline.hpp"
#include "model/wavlm.hpp"
#include "motion/bvh.hpp"
#include "motion/features.hpp"
#include "motion/mirror.hpp"
#include "motion/resample.hpp"
#include "motion/smplx.hpp"
#include "text/bundled_vocab.hpp"
#include "text/clip_tokenizer.hpp"
#include "train/beat_labels.hpp"
#include "train/prepare_journal.hpp"
#include "train/takes.hpp"

namespace casg::train {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// What makes a directory a cache (index.json's format): the one thing `--overwrite` may replace.
const io::OutputDirRule kCacheDir{"cache", "index.json", "casg-cache"};
// index.json's version: 2 marks a window without words by a zero text row.
constexpr int kCacheVersion = 2;

// The file's rows, mapped, checked and released again (load_cache's promise).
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

motion::RootOptions root_options(const model::ModelConfig& c) {
  motion::RootOptions o;
  o.root_joint = c.root_joint;
  o.direction_joint = c.direction_joint;
  return o;
}

// The words overlapping [t0, t1) seconds; untimed words (plain text) are spread evenly over the
// clip's duration.
std::string words_in(const std::vector<io::Word>& words, double t0, double t1, double duration) {
  std::string s;
  const size_t n = words.size();
  for (size_t i = 0; i < n; ++i) {
    double a = words[i].start, b = words[i].end;
    if (a == io::kUntimed) {
      a = duration * double(i) / double(n);
      b = duration * double(i + 1) / double(n);
    }
    if (b > t0 && a < t1) {
      if (!s.empty()) s += ' ';
      s += words[i].text;
    }
  }
  return s;
}

struct TextEncoder {
  Context ctx = Context::cpu();
  std::unique_ptr<model::ClipTextModel> model;
  std::optional<text::ClipTokenizer> own_tok;
  const text::ClipTokenizer* tok = nullptr;
  int64_t dim = 0;

  TextEncoder(const fs::path& dir, const fs::path& tok_path) {
    model = std::make_unique<model::ClipTextModel>(model::ClipTextModel::load(ctx, dir));
    tok = model->tokenizer();
    if (!tok || !tok_path.empty()) {
      fs::path p = tok_path;
      if (p.empty()) p = text::bundled_clip_vocab();
      own_tok = text::ClipTokenizer::load(p);
      tok = &*own_tok;
    }
    dim = int64_t(model->embed(ctx, fold({tok->bos(), tok->eos()}), true).size());
  }
  // A stand-in model with a smaller vocabulary than the tokenizer's: ids fold into
  // [0, vocab - 1) and EOS becomes vocab - 1 so it stays the argmax (HF's pool position).
  std::vector<int32_t> fold(std::vector<int32_t> ids) const {
    const auto& c = model->config();
    if (int64_t(ids.size()) > c.positions) {
      ids.resize(size_t(c.positions));
      ids.back() = tok->eos();
    }
    if (int64_t(tok->vocab_size()) > c.vocab)
      for (int32_t& id : ids)
        id = id == tok->eos() ? int32_t(c.vocab - 1) : int32_t(id % (c.vocab - 1));
    return ids;
  }
  std::vector<float> embed(const std::string& text) {
    return model->embed(ctx, fold(tok->tokenize(text, size_t(model->config().positions))), true);
  }
};

// The high-level audio features generation computes (model/pipeline: WavLMModel::hidden_state,
// then audio_high_forward's resample to the motion rate), once per take.
struct WavlmEncoder {
  Context ctx;
  std::unique_ptr<model::WavLMModel> model;
  CacheWavlm info;

  WavlmEncoder(const PrepareOptions& o, const model::ModelConfig& mc)
      : ctx(o.wavlm_on_cpu ? Context::cpu() : Context::vulkan()) {
    model = std::make_unique<model::WavLMModel>(model::WavLMModel::load(ctx, o.wavlm_dir));
    const model::WavLMConfig& w = model->config();
    check(w.sample_rate == mc.sample_rate,
          o.wavlm_dir.string() + ": WavLM expects " + std::to_string(w.sample_rate) +
              " Hz audio, the model reads " + std::to_string(mc.sample_rate) + " Hz");
    const int n = int(w.layers) + 1;
    info.hidden_state = o.wavlm_layer < 0 ? n + o.wavlm_layer : o.wavlm_layer;
    check(info.hidden_state >= 0 && info.hidden_state < n,
          o.wavlm_dir.string() + ": --wavlm-layer " + std::to_string(o.wavlm_layer) +
              " is not one of its " + std::to_string(n) + " hidden states");
    info.model = fs::absolute(o.wavlm_dir).lexically_normal().string();
    info.dim = int(w.hidden);
    info.layers = int(w.layers);
    info.rate = w.frame_rate();
  }
  // [frames, dim] at fps.
  std::vector<float> features(const std::vector<float>& samples, int64_t frames, double fps) {
    const Tensor h = model->hidden_state(ctx, samples, info.hidden_state);
    Tensor y = ctx.zeros({1, frames, info.dim});
    resample_forward(ctx, h.reshaped({1, h.dim(0), h.dim(1)}), info.rate, fps, y);
    ctx.run();
    return ctx.read(y);
  }
};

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

// A take's rows (motion, or features at the motion rate) as a copy that plays `speed` times as
// fast: copy frame k is source time k * speed, interpolated (slerp for rotations, linear for
// features, as kernels/resample). Features stretched this way keep their pitch, as a time
// stretch of the audio would.
int64_t scaled_frames(int64_t frames, double fps, double speed) {
  return resampled_length(frames, fps * speed, fps);
}

std::vector<float> scaled_rows(const std::vector<float>& rows, int64_t frames, int64_t cols,
                               double fps, double speed) {
  const int64_t n = scaled_frames(frames, fps, speed);
  std::vector<float> out(size_t(n * cols));
  resample_forward_cpu(rows.data(), 1, frames, n, cols, resample_ratio(fps * speed, fps, n),
                       out.data());
  return out;
}

motion::Motion scaled_motion(const motion::Motion& m, int64_t frames, double speed) {
  motion::Motion head = m;
  head.frames = int(frames);
  head.values.resize(size_t(frames) * size_t(m.skeleton.channel_count));
  head.frame_time = m.frame_time / speed;
  return motion::resample(head, m.fps());
}

std::string speed_str(double speed) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", speed);
  return b;
}

// One take decoded at the model rate: motion, audio features (+ WavLM rows), words and split.
struct DecodedTake {
  motion::Motion motion;
  std::string source, speaker;
  int index = 0;
  int64_t frames = 0, val_from = 0;
  double duration = 0;  // seconds, what untimed words spread over
  std::vector<float> audio, wavlm;
  std::vector<float> labels;  // [frames, kLabelColumns] (beat), else empty
  std::vector<io::Word> words;
};

// `smplx`: the body model of a beat2 dataset's takes, else null. `labels`: BEAT's per-frame
// annotations, zero where the take has no file of them.
DecodedTake decode_take(const Take& t, int index, const PrepareOptions& opt,
                        const model::ModelConfig& mc, WavlmEncoder* wavlm,
                        const motion::SmplxModel* smplx, bool labels) {
  DecodedTake d;
  d.motion = smplx ? motion::read_beat2_take(t.motion, *smplx) : motion::read_bvh(t.motion);
  d.motion = motion::at_rate(d.motion, opt.fps);
  check(d.motion.frames >= 8, t.motion.string() + ": fewer than 8 frames");
  const io::Audio a = model::load_model_audio(t.wav, mc);
  d.audio = model::audio_features(a.samples, mc);
  const int F = mc.mel_features();
  const int64_t Ta = int64_t(d.audio.size()) / F;
  d.frames = std::min<int64_t>(Ta, d.motion.frames);
  check(d.frames >= 8, t.wav.string() + ": shorter than 8 motion frames");
  d.audio.resize(size_t(d.frames * F));
  if (wavlm) {
    d.wavlm = wavlm->features(a.samples, Ta, opt.fps);
    d.wavlm.resize(size_t(d.frames * wavlm->info.dim));
  }
  if (!t.transcript.empty()) d.words = io::load_transcript(t.transcript);
  if (labels) {
    d.labels.assign(size_t(d.frames * kLabelColumns), 0.0f);
    const std::filesystem::path* files[kLabelColumns] = {&t.semantic, &t.emotion};
    for (int c = 0; c < kLabelColumns; ++c) {
      if (files[c]->empty()) continue;
      const std::vector<float> v =
          beat_frame_scores(*files[c], c == 0 ? '\t' : ',', d.frames, opt.fps);
      for (int64_t f = 0; f < d.frames; ++f) d.labels[size_t(f * kLabelColumns + c)] = v[size_t(f)];
    }
  }
  d.source = t.motion.string();
  d.index = index;
  d.speaker = t.speaker;
  d.duration = double(d.frames) / opt.fps;
  // Split: the last val_seconds, every val_every-th take whole, the last val_fraction, or the
  // dataset's own split (prepare_cache sets none of the others when it has one).
  d.val_from = d.frames;
  if (t.split == "val")
    d.val_from = 0;
  else if (opt.val_seconds > 0)
    d.val_from = std::max<int64_t>(0, d.frames - int64_t(std::llround(opt.val_seconds * opt.fps)));
  else if (opt.val_every > 0 && index % opt.val_every == opt.val_every - 1)
    d.val_from = 0;
  else if (opt.val_fraction > 0)
    d.val_from = d.frames - int64_t(std::llround(opt.val_fraction * double(d.frames)));
  return d;
}

// The take's clip at `speed` and its mirror. The take as recorded keeps its split; a faster or
// slower copy is made of the training part only, so no validation frame reaches training at
// another speed (none when the training part is under 8 frames).
std::vector<CacheClip> copies_at_speed(const DecodedTake& d, double speed,
                                       const PrepareOptions& opt, const model::ModelConfig& mc,
                                       TextEncoder* text, int F, int Dw) {
  const bool as_recorded = speed == 1.0;
  if (!as_recorded && d.val_from < 8) return {};
  const motion::Motion m = as_recorded ? d.motion : scaled_motion(d.motion, d.val_from, speed);
  const int64_t T = as_recorded
                        ? d.frames
                        : std::min<int64_t>(scaled_frames(d.val_from, opt.fps, speed), m.frames);
  std::vector<float> audio =
      as_recorded ? d.audio : scaled_rows(d.audio, d.val_from, F, opt.fps, speed);
  std::vector<float> high =
      as_recorded || Dw == 0 ? d.wavlm : scaled_rows(d.wavlm, d.val_from, Dw, opt.fps, speed);
  const int L = d.labels.empty() ? 0 : kLabelColumns;
  std::vector<float> labels =
      as_recorded || L == 0 ? d.labels : scaled_rows(d.labels, d.val_from, L, opt.fps, speed);
  audio.resize(size_t(T * F));
  high.resize(size_t(T * Dw));
  labels.resize(size_t(T * L));
  // Text embeddings per window, of the words spoken in its source time (mirrors share them).
  std::vector<float> emb;
  if (text) {
    for (int64_t s = 0; s + opt.text_window <= T; s += opt.text_stride) {
      const double t0 = s * speed / opt.fps, t1 = (s + opt.text_window) * speed / opt.fps;
      const std::string words = words_in(d.words, t0, t1, d.duration);
      // A window without words gets a zero row (no CLIP embedding is zero): no text term for it.
      std::vector<float> e =
          words.empty() ? std::vector<float>(text->dim, 0.0f) : text->embed(words);
      emb.insert(emb.end(), e.begin(), e.end());
    }
  }
  std::vector<CacheClip> out;
  for (int mirrored = 0; mirrored < (opt.mirror ? 2 : 1); ++mirrored) {
    const motion::Motion mm = mirrored ? motion::mirror(m) : m;
    const motion::FeatureClip enc =
        motion::encode_features(mm, root_options(mc), motion::FeatureLayout::Kind::Encoder);
    const motion::FeatureClip pred =
        motion::encode_features(mm, root_options(mc), motion::FeatureLayout::Kind::Prediction);
    CacheClip c;
    c.name = std::to_string(d.index) + (mirrored ? "_mirror" : "") +
             (as_recorded ? "" : "_x" + speed_str(speed));
    c.source = d.source;
    c.mirrored = mirrored;
    c.time_scale = speed;
    c.frames = T;
    c.val_from = as_recorded ? d.val_from : T;
    c.pose = std::vector<float>(enc.data.begin(), enc.data.begin() + T * enc.layout.dims);
    c.pred = std::vector<float>(pred.data.begin(), pred.data.begin() + T * pred.layout.dims);
    c.audio = audio;
    c.text = emb;
    c.wavlm = high;
    c.labels = labels;
    c.speaker = d.speaker;
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace

void check_time_scales(const std::vector<double>& scales) {
  check(!scales.empty(), "--time-scales: give at least one speed (1 = the take as recorded)");
  for (double s : scales)
    check(std::isfinite(s) && s >= 0.5 && s <= 2.0,
          "--time-scales: " + speed_str(s) + " is outside [0.5, 2] (a speed factor)");
  std::vector<double> sorted = scales;
  std::sort(sorted.begin(), sorted.end());
  check(std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end(),
        "--time-scales: a speed is repeated");
}

PrepareReport prepare_cache(const PrepareOptions& options, const model::ModelConfig& model_in) {
  PrepareOptions opt = options;
  model::ModelConfig mc = model_in;
  mc.fps = opt.fps;
  PrepareReport rep;
  check_time_scales(opt.time_scales);
  // Refused (or its place found unwritable) before any work; the dataset is an input.
  io::OutputDir out(opt.out, kCacheDir, opt.overwrite,
                    {opt.data, opt.clip_dir, opt.wavlm_dir, opt.smplx_model},
                    io::OutputDir::Resumable{opt.resume});
  const fs::path& tmp = out.temp();
  // The models load (and fail) before anything is written.
  std::unique_ptr<TextEncoder> text;
  if (!opt.clip_dir.empty()) text = std::make_unique<TextEncoder>(opt.clip_dir, opt.clip_tokenizer);
  const int E = text ? int(text->dim) : 0;
  std::unique_ptr<WavlmEncoder> wavlm;
  if (!opt.wavlm_dir.empty()) wavlm = std::make_unique<WavlmEncoder>(opt, mc);
  const int Dw = wavlm ? wavlm->info.dim : 0;
  TakeList found = find_takes(opt, rep.errors);
  std::vector<Take>& takes = found.takes;
  const bool own_split = opt.val_seconds <= 0 && opt.val_every <= 0 && opt.val_fraction <= 0;
  if (!own_split)
    for (Take& t : takes) t.split.clear();  // an option given overrides the dataset's file
  // The default split: the dataset's own, else whole takes when there are enough of them, else
  // the end of every take (one take split by whole files would have no validation at all).
  if (own_split && found.split.empty()) {
    if (takes.size() >= size_t(kDefaultValEvery))
      opt.val_every = kDefaultValEvery;
    else
      opt.val_fraction = kDefaultValFraction;
  }
  std::optional<motion::SmplxModel> smplx;
  if (found.layout == "beat2") smplx.emplace(opt.smplx_model);  // fails before any take is read
  // BEAT's per-frame annotations (semantic score, emotion) in every clip of a BEAT cache.
  const int L = found.layout == "beat" ? kLabelColumns : 0;
  char split[200];
  if (own_split && !found.split.empty())
    std::snprintf(split, sizeof split, "%s (%d test/additional take(s) left out)",
                  found.split.c_str(), found.left_out);
  else if (opt.val_seconds > 0)
    std::snprintf(split, sizeof split, "the last %g s of every take", opt.val_seconds);
  else if (opt.val_every > 0)
    std::snprintf(split, sizeof split, "every take whose index is %d mod %d", opt.val_every - 1,
                  opt.val_every);
  else
    std::snprintf(split, sizeof split, "the last %g %% of every take", 100 * opt.val_fraction);
  rep.split = split;
  rep.skipped = int(rep.errors.size());
  fs::create_directories(tmp / "clips");
  check(fs::is_directory(tmp / "clips"), tmp.string() + ": cannot create the cache folder");

  std::optional<motion::Skeleton> skeleton;
  std::optional<motion::StatsAccumulator> acc_in, acc_out;
  json clips = json::array();
  int Dp = 0, Dpred = 0;
  const int F = mc.mel_features();
  int take_index = 0, seen = 0;
  std::optional<io::Progress>
      progress;  // every take, skipped ones too; the per-take lines above it
  if (opt.verbose)
    progress.emplace(io::ProgressOptions{
        .label = "data prepare", .total = int64_t(takes.size()), .unit = "takes"});
  const auto start_statistics = [&](int J) {
    acc_in.emplace(motion::FeatureLayout::encoder(J));
    acc_out.emplace(motion::FeatureLayout::prediction(J));
    Dp = motion::FeatureLayout::encoder(J).dims;
    Dpred = motion::FeatureLayout::prediction(J).dims;
  };
  const auto entered = [&](const json& clip) {  // a clip is in the index and counted
    clips.push_back(clip);
    rep.frames += clip.at("frames").get<int64_t>();
    ++rep.clips;
  };
  const auto skipped = [&](const std::string& why) {
    rep.errors.push_back(why + " (skipped)");
    ++rep.skipped;
    if (progress) progress->message("data: " + why + " (skipped)");
  };

  // The journal of this preparation (train/prepare_journal.hpp): what a resumed one finished
  // enters the cache again from its files, in the same order, so the result is the same bytes.
  json header = {
      {"casg_prepare_journal", 1},
      {"fps", opt.fps},
      {"mirror", opt.mirror},
      {"time_scales", opt.time_scales},
      {"split", rep.split},
      {"clip", opt.clip_dir.string()},
      {"clip_tokenizer", opt.clip_tokenizer.string()},
      {"text", {opt.text_window, opt.text_stride}},
      {"wavlm", {opt.wavlm_dir.string(), opt.wavlm_layer, opt.wavlm_on_cpu}},
      {"layout", found.layout},
      {"smplx_model", opt.smplx_model.string()},
      {"speakers", opt.speakers},
      {"audio",
       {mc.sample_rate, mc.n_fft, mc.hop, mc.n_mels, mc.fmin, mc.fmax, mc.loudness_normalize}}};
  for (const Take& t : takes) header["takes"].push_back(t.motion.string());
  PrepareJournal journal(tmp, header, out.resumed());
  out.keep_partial();
  for (const PrepareJournal::Entry& e : journal.entries()) {
    check(e.take == size_t(seen) && e.take < takes.size() &&
              e.motion == takes[e.take].motion.string(),
          tmp.string() + ": its journal does not follow the takes: remove it to start again");
    if (!e.error.empty()) {
      skipped(e.error);
    } else {
      if (!skeleton) {
        skeleton = motion::read_bvh(tmp / "skeleton.bvh").skeleton;
        start_statistics(skeleton->size());
      }
      for (const json& c : e.clips) {
        const int64_t frames = c.at("frames").get<int64_t>(),
                      val_from = c.at("val_from").get<int64_t>();
        if (val_from >= 8) {
          const std::string base = (tmp / "clips" / c.at("name").get<std::string>()).string();
          acc_in->add(load_rows(base + ".pose.npy", frames, Dp).data(), int(val_from));
          acc_out->add(load_rows(base + ".pred.npy", frames, Dpred).data(), int(val_from));
        }
        entered(c);
      }
      ++rep.takes;
      ++take_index;
    }
    ++seen;
    if (progress) progress->update(seen, std::to_string(rep.clips) + " clips (resumed)");
  }
  // A take decoded with its copies made: the heavy part, which runs on the CPU threads a batch
  // of takes at a time (with CLIP or WavLM, whose contexts one thread uses, a take at a time).
  struct Prepared {
    DecodedTake d;
    std::vector<CacheClip> clips;
  };
  const auto prepare = [&](const Take& t, int index) {
    Prepared p;
    p.d = decode_take(t, index, opt, mc, wavlm.get(), smplx ? &*smplx : nullptr, L > 0);
    for (double speed : opt.time_scales)
      for (CacheClip& c : copies_at_speed(p.d, speed, opt, mc, text.get(), F, Dw))
        p.clips.push_back(std::move(c));
    return p;
  };
  // Then the takes enter the cache in order, one at a time, so it is the same whatever the
  // thread count. A take's index (its clips' names, the every-n-th split) counts the takes
  // before it that made it in: one decoded before an earlier take of its batch failed is
  // decoded again with the index it then has.
  const size_t lanes = text || wavlm ? 1 : size_t(cpu_threads());
  for (size_t first = size_t(seen); first < takes.size(); first += lanes) {
    const size_t n = std::min(lanes, takes.size() - first);
    std::vector<std::optional<Prepared>> batch(n);
    std::vector<std::string> failed(n);
    parallel_for(int64_t(n), [&](int64_t i) {
      try {
        batch[size_t(i)] = prepare(takes[first + size_t(i)], take_index + int(i));
      } catch (const std::exception& e) {
        failed[size_t(i)] = e.what();
      }
    });
    for (size_t i = 0; i < n; ++i) {
      const Take& t = takes[first + i];
      try {
        if (!failed[i].empty()) fail(failed[i]);
        if (batch[i]->d.index != take_index) batch[i] = prepare(t, take_index);
        const DecodedTake& d = batch[i]->d;
        const motion::Skeleton& sk = d.motion.skeleton;
        if (!skeleton) {
          motion::write_bvh(tmp / "skeleton.bvh", d.motion, 6);  // the first take's, frames and all
          skeleton = sk;
          start_statistics(sk.size());
        } else {
          bool same = skeleton->size() == sk.size();
          for (int j = 0; same && j < sk.size(); ++j)
            same = skeleton->joints[j].name == sk.joints[j].name;
          check(same, t.motion.string() + ": another skeleton than the first take's");
        }
        // The take's copies all made: only now do they enter the cache and its statistics.
        PrepareJournal::Entry entry{first + i, t.motion.string(), json::array(),
                                    "",        d.frames,          int64_t(d.words.size())};
        for (const CacheClip& c : batch[i]->clips) {
          if (c.val_from >= 8) {  // statistics from the training part only
            acc_in->add(c.pose.data(), int(c.val_from));
            acc_out->add(c.pred.data(), int(c.val_from));
          }
          write_clip(tmp / "clips", c, Dp, Dpred, F, E, Dw, L);
          entry.clips.push_back({{"name", c.name},
                                 {"source", c.source},
                                 {"speaker", c.speaker},
                                 {"frames", c.frames},
                                 {"mirrored", c.mirrored},
                                 {"time_scale", c.time_scale},
                                 {"val_from", c.val_from},
                                 {"text_windows", E ? int64_t(c.text.size()) / E : 0}});
        }
        journal.append(entry);
        for (const json& c : entry.clips) entered(c);
        ++rep.takes;
        ++take_index;
        if (progress)
          progress->message(
              "data: " + t.motion.string() + ": " + std::to_string(d.frames) + " frames" +
              (d.words.empty() ? "" : ", " + std::to_string(d.words.size()) + " words"));
      } catch (const std::exception& e) {
        skipped(e.what());
        journal.append({first + i, t.motion.string(), nullptr, e.what(), 0, 0});
      }
      batch[i].reset();  // a batch's takes leave memory as they enter the cache
      ++seen;
      if (progress) progress->update(seen, std::to_string(rep.clips) + " clips");
    }
  }
  if (progress) progress->finish(seen, std::to_string(rep.clips) + " clips");
  // Past here a failure is the dataset's, which resuming would meet again.
  if (rep.takes == 0 || acc_in->count() == 0) out.keep_partial(false);
  if (rep.takes == 0) {
    // One line, but with the first reason: --quiet must not hide why every take was refused.
    fail(opt.data.string() + ": no usable take (" +
         (found.layout == "beat2" ? "smplxflame_30 .npz + wave16k .wav" : ".bvh + .wav pair") +
         ") found; " + std::to_string(rep.skipped) + " file(s) skipped" +
         (rep.errors.empty() ? std::string() : " (first: " + rep.errors.front() + ")"));
  }

  if (acc_in->count() == 0) {
    fail(opt.data.string() + ": no training frames (every take is validation)");
  }
  motion::save_stats(tmp / "stats_input.json", acc_in->finish(motion::StdMode::Grouped, 1e-5));
  motion::save_stats(tmp / "stats_output.json",
                     acc_out->finish(motion::StdMode::PerDimension, 1e-5));
  json idx;
  idx["format"] = kCacheDir.format;
  idx["version"] = kCacheVersion;
  idx["fps"] = opt.fps;
  idx["sample_rate"] = mc.sample_rate;
  idx["audio"] = {{"n_fft", mc.n_fft},   {"hop", mc.hop},
                  {"n_mels", mc.n_mels}, {"fmin", mc.fmin},
                  {"fmax", mc.fmax},     {"loudness_normalize", mc.loudness_normalize}};
  idx["joints"] = skeleton->size();
  idx["pose_dims"] = Dp;
  idx["prediction_dims"] = Dpred;
  idx["audio_features"] = F;
  idx["text"] = {{"dim", E},
                 {"window", opt.text_window},
                 {"stride", opt.text_stride},
                 {"model", opt.clip_dir.string()}};
  if (wavlm)
    idx["wavlm"] = {{"model", wavlm->info.model},
                    {"dim", Dw},
                    {"hidden_state", wavlm->info.hidden_state},
                    {"layers", wavlm->info.layers},
                    {"rate", wavlm->info.rate}};
  else
    idx["wavlm"] = nullptr;
  idx["labels"] = L > 0 ? json(std::vector<std::string>{"semantic", "emotion"}) : json(nullptr);
  idx["clips"] = clips;
  idx["skipped"] = rep.errors;
  idx["split"] = rep.split;
  io::write_file_atomic(tmp / kCacheDir.marker, idx.dump(1));
  journal.remove();
  out.commit();  // replaces an old cache only now that the new one is whole
  return rep;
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
    c.n_fft = count(j.at("audio").at("n_fft"), "n_fft");
    c.hop = count(j.at("audio").at("hop"), "hop");
    c.n_mels = count(j.at("audio").at("n_mels"), "n_mels");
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
  same(cache.sample_rate == m.sample_rate, "sample_rate");
  same(cache.n_fft == m.n_fft && cache.hop == m.hop && cache.n_mels == m.n_mels,
       "audio parameters");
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

const float* window_text(const Cache& cache, const Window& w) {
  const int64_t E = cache.text_dim;
  if (E == 0) return nullptr;
  const ClipRows& text = cache.clips[size_t(w.clip)].text;
  const int64_t rows = int64_t(text.size()) / E;
  if (rows == 0) return nullptr;
  const float* row = text.data() + std::min(w.start / cache.text_stride, rows - 1) * E;
  return std::any_of(row, row + E, [](float v) { return v != 0.0f; }) ? row : nullptr;
}

std::vector<Window> spread_windows(const std::vector<Window>& windows, int64_t most) {
  const int64_t n = int64_t(windows.size());
  if (most <= 0 || most >= n) return windows;
  std::vector<Window> out;
  for (int64_t k = 0; k < most; ++k) out.push_back(windows[size_t(k * n / most)]);
  return out;
}

std::vector<Window> make_windows(const Cache& cache, int64_t length, int64_t stride,
                                 bool validation) {
  std::vector<Window> w;
  stride = std::max<int64_t>(stride, 1);
  for (size_t i = 0; i < cache.clips.size(); ++i) {
    const CacheClip& c = cache.clips[i];
    const int64_t lo = validation ? c.val_from : 0, hi = validation ? c.frames : c.val_from;
    for (int64_t s = lo; s + length <= hi; s += stride) w.push_back({int(i), s});
  }
  return w;
}

WindowSampler::WindowSampler(std::vector<Window> windows, uint64_t seed)
    : windows_(std::move(windows)), seed_(seed) {
  check(!windows_.empty(), "data: no training windows (clips shorter than the window?)");
  shuffle();
}

void WindowSampler::shuffle() {
  order_ = windows_;
  std::mt19937_64 rng(seed_ * 0x9E3779B97F4A7C15ull + uint64_t(epoch_));
  std::shuffle(order_.begin(), order_.end(), rng);
}

std::vector<Window> WindowSampler::next(int64_t batch) {
  std::vector<Window> out;
  while (int64_t(out.size()) < batch) {
    if (cursor_ >= int64_t(order_.size())) {
      ++epoch_;
      cursor_ = 0;
      shuffle();
    }
    out.push_back(order_[size_t(cursor_++)]);
  }
  return out;
}

void WindowSampler::seek(int64_t epoch, int64_t cursor) {
  check(epoch >= 0 && cursor >= 0 && cursor <= int64_t(order_.size()),
        "data position (epoch " + std::to_string(epoch) + ", cursor " + std::to_string(cursor) +
            ") is outside the " + std::to_string(order_.size()) +
            " training windows (a damaged checkpoint, or another cache's)");
  epoch_ = epoch;
  cursor_ = cursor;
  shuffle();
}

}  // namespace casg::train
