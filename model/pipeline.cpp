#include "model/pipeline.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "core/env.hpp"
#include "core/error.hpp"
#include "core/finite.hpp"
#include "kernels/concat.hpp"
#include "kernels/reparameterize.hpp"
#include "motion/features.hpp"
#include "motion/normalization.hpp"
#include "motion/resample.hpp"

namespace casg::model {

void check_audio_length(size_t n, const ModelConfig& c, const std::string& name) {
  check(n > 0, name + ": the audio is empty");
  check(n >= size_t(c.n_fft) && motion_frame_count(n, c) >= 2,
        name + ": the audio is too short (" + std::to_string(n) + " samples at " +
            std::to_string(c.sample_rate) + " Hz; at least " +
            std::to_string(
                std::max<int64_t>(c.n_fft, int64_t(std::ceil(1.5 * c.sample_rate / c.fps)))) +
            " needed)");
}

io::Audio prepare_model_audio(io::Audio a, const ModelConfig& c, const std::string& name) {
  check(!a.samples.empty(), name + ": the audio is empty");
  if (a.sample_rate != c.sample_rate) a = io::resample(a, c.sample_rate);
  if (c.loudness_normalize) io::normalize_loudness(a, c.loudness_lufs);
  check_audio_length(a.samples.size(), c, name);
  return a;
}

io::Audio load_model_audio(const std::filesystem::path& path, const ModelConfig& c) {
  return prepare_model_audio(io::load_audio(path), c, path.string());
}

namespace {

// Host features of a style clip: encoder layout at the model's rate, normalised with the input
// statistics, channel-major [Dp, Ts].
std::vector<float> style_features(const PackedModel& m, const motion::Motion& style,
                                  int64_t& frames) {
  const ModelConfig& c = m.model->config;
  motion::Motion clip = motion::at_rate(style, c.fps);
  check(clip.frames >= 2, "style: the reference clip has fewer than 2 frames");
  motion::RootOptions ro;
  ro.root_joint = c.root_joint;
  ro.direction_joint = c.direction_joint;
  motion::FeatureClip f = motion::encode_features(clip, ro, motion::FeatureLayout::Kind::Encoder);
  const int64_t Dp = c.pose_dims(), T = f.frames;
  motion::NormStats st;
  st.mean.assign(m.stats.begin(), m.stats.begin() + Dp);
  st.std.assign(m.stats.begin() + Dp, m.stats.begin() + 2 * Dp);
  motion::normalize(f.data.data(), f.frames, st);
  std::vector<float> out(static_cast<size_t>(Dp * T));
  for (int64_t t = 0; t < T; ++t)
    for (int64_t d = 0; d < Dp; ++d) out[d * T + t] = f.data[t * Dp + d];
  frames = T;
  return out;
}

// [1, F, count] rows r0 .. r0 + count of feats (Tf rows), indices clamped into [0, Tf).
std::vector<float> gather_window(const std::vector<float>& feats, int64_t row_base, int64_t Tf,
                                 int64_t F, int64_t r0, int64_t count) {
  std::vector<float> out(static_cast<size_t>(F * count));
  for (int64_t k = 0; k < count; ++k) {
    const int64_t r = std::clamp<int64_t>(r0 + k, 0, Tf - 1) - row_base;
    for (int64_t f = 0; f < F; ++f) out[f * count + k] = feats[r * F + f];
  }
  return out;
}

// Item b's frames [f0, f1) as they leave the generator, where every output (BVH, glTF, the C
// API's frames) starts: weights are checked finite at load and audio samples bounded, so a NaN
// here is refused naming the input and the frame before any writer sees it. `motion`'s rows
// start at frame `base` (a stream drops the frames it has written out).
GeneratedMotion extract(const std::vector<float>& motion, const ArDims& d, int64_t b, int64_t f0,
                        int64_t f1, const std::string& name, int64_t base = 0) {
  GeneratedMotion g;
  g.frames = f1 - f0;
  g.rows.resize(static_cast<size_t>(g.frames * d.Dpred));
  for (int64_t t = f0; t < f1; ++t)
    std::copy_n(motion.data() + ((t - base) * d.B + b) * d.Dm(), d.Dpred,
                g.rows.data() + (t - f0) * d.Dpred);
  const size_t bad = first_non_finite(g.rows);
  if (bad < g.rows.size())
    fail(name + ": the generated motion is not finite: frame " +
         std::to_string(f0 + int64_t(bad) / d.Dpred) + ", channel " +
         std::to_string(int64_t(bad) % d.Dpred) + " is " + non_finite_name(g.rows[bad]));
  return g;
}

}  // namespace

Tensor style_codes(Context& ctx, const PackedModel& m,
                   const std::vector<const motion::Motion*>& styles, const GenerateOptions& opt) {
  const ModelConfig& c = m.model->config;
  const int64_t S = c.style_dim, B = int64_t(styles.size());
  std::mt19937_64 rng(opt.seed);
  std::normal_distribution<float> normal;
  std::vector<Tensor> rows;
  for (const motion::Motion* style : styles) {
    Tensor z = ctx.zeros({1, S});
    if (!style) {
      z = ctx.from({1, S}, m.default_style);
    } else {
      check_same_skeleton(*m.model, style->skeleton, "style");
      int64_t Ts = 0;
      const std::vector<float> x = style_features(m, *style, Ts);
      Tensor xt = ctx.from({1, c.pose_dims(), Ts}, x), stats = ctx.zeros({1, 2 * S});
      gesture_encoder_forward(ctx, m.gesture, xt, stats);
      std::vector<float> eps(static_cast<size_t>(S), 0.0f);
      if (opt.temperature > 0)
        for (float& e : eps) e = normal(rng);
      Tensor et = ctx.from({1, S}, eps);
      reparameterize(ctx, stats, et, opt.temperature, z);
    }
    rows.push_back(z);
  }
  if (B == 1) return rows[0];
  Tensor z = ctx.zeros({B, S});
  concat(ctx, rows, 0, z);
  return z;
}

namespace {

// CASG_TIMING=1: generate()'s per-phase wall times on stderr (on Vulkan "record" is host
// recording time and "run" the one submission).
class PhaseClock {
 public:
  void operator()(const char* name) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    std::fprintf(stderr, "generate: %-10s %8.1f ms\n", name,
                 std::chrono::duration<double, std::milli>(now - last_).count());
    last_ = now;
  }

 private:
  bool enabled_ = env_flag("CASG_TIMING");
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

EncodedInputs encode_inputs(Context& ctx, const PackedModel& m,
                            const std::vector<GenerateInput>& in, const GenerateOptions& opt,
                            PhaseClock& phase) {
  const ModelConfig& c = m.model->config;
  check(!in.empty(), "generate: no inputs");
  check(!c.has_wavlm() || opt.wavlm,
        "generate: this model needs WavLM hidden states (config wavlm.path = " + c.wavlm_path +
            ") but no WavLM encoder was given");
  const int64_t B = int64_t(in.size()), F = c.mel_features(), pad = c.audio_pad();
  std::vector<std::vector<float>> feats(in.size());
  std::vector<int64_t> T(in.size());
  int64_t Tmax = 0;
  for (size_t b = 0; b < in.size(); ++b) {
    check_audio_length(in[b].samples.size(), c, in[b].name);
    feats[b] = audio_features(in[b].samples, c);
    normalize_audio_rows(m.audio, feats[b]);
    T[b] = int64_t(feats[b].size()) / F;
    Tmax = std::max(Tmax, T[b]);
  }
  // Features [B, F, Tmax + 2 pad]: each item replicate-padded (its own first / last frame).
  const int64_t Tw = Tmax + 2 * pad;
  std::vector<float> host(static_cast<size_t>(B * F * Tw));
  for (int64_t b = 0; b < B; ++b) {
    const std::vector<float> w = gather_window(feats[b], 0, T[b], F, -pad, Tw);
    std::copy(w.begin(), w.end(), host.begin() + b * F * Tw);
  }
  phase("front end");
  Tensor x = ctx.from({B, F, Tw}, host);
  Tensor lo = ctx.zeros({B, c.audio_dim, Tmax});
  audio_low_forward(ctx, m.audio, x, 0, lo);
  Tensor audio = lo;
  if (c.has_wavlm()) {
    std::vector<Tensor> highs;
    for (int64_t b = 0; b < B; ++b) {
      Tensor hid = (*opt.wavlm)(ctx, in[b].samples);
      check(hid.rank() == 2 && hid.dim(1) == c.wavlm_dim,
            in[b].name + ": WavLM hidden states " + shape_str(hid.shape()) + ", expected [T, " +
                std::to_string(c.wavlm_dim) + "]");
      Tensor hb = ctx.zeros({1, c.wavlm_embed, Tmax});
      audio_high_forward(ctx, m.audio, hid.reshaped({1, hid.dim(0), hid.dim(1)}), c.wavlm_rate,
                         c.fps, hb);
      highs.push_back(hb);
    }
    Tensor hi = highs[0];
    if (B > 1) {
      hi = ctx.zeros({B, c.wavlm_embed, Tmax});
      concat(ctx, highs, 0, hi);
    }
    audio = ctx.zeros({B, c.audio_embed_dims(), Tmax});
    concat(ctx, {lo, hi}, 1, audio);
  }
  std::vector<const motion::Motion*> styles;
  for (const auto& i : in) styles.push_back(i.style);
  Tensor z = style_codes(ctx, m, styles, opt);
  phase("encoders");
  return {audio, z, T};
}

}  // namespace

EncodedInputs encode_inputs(Context& ctx, const PackedModel& m,
                            const std::vector<GenerateInput>& in, const GenerateOptions& opt) {
  PhaseClock quiet_unless_timing;
  return encode_inputs(ctx, m, in, opt, quiet_unless_timing);
}

std::vector<GeneratedMotion> generate(Context& ctx, const PackedModel& m,
                                      const std::vector<GenerateInput>& in,
                                      const GenerateOptions& opt) {
  const ModelConfig& c = m.model->config;
  PhaseClock phase;
  const EncodedInputs e = encode_inputs(ctx, m, in, opt, phase);
  const int64_t B = int64_t(in.size()), Tmax = e.audio.dim(2);
  Tensor seed = ctx.zeros({B, c.pose_dims()});  // the mean pose (normalised 0)
  std::vector<float> lengths(e.frames.begin(), e.frames.end());
  ArSession s = ar_begin(ctx, m.generator, &m.sem, c, m.stats, lengths, e.z, seed, Tmax,
                         opt.sem && c.sem_enabled, opt.sem_weight, nullptr,
                         {opt.seed, opt.temperature, opt.top_k});
  ar_run(ctx, m.generator, &m.sem, s, e.audio);
  phase(ctx.is_cpu() ? "loop" : "record");
  ctx.run();
  phase("run");
  const std::vector<float> motion = ctx.read(s.buf.motion);
  std::vector<GeneratedMotion> out;
  for (int64_t b = 0; b < B; ++b)
    out.push_back(extract(motion, s.dims, b, 0, e.frames[size_t(b)], in[size_t(b)].name));
  return out;
}

motion::Motion to_bvh(const CasgModel& m, const GeneratedMotion& g) {
  const motion::FeatureLayout L = motion::FeatureLayout::prediction(m.config.joints);
  return motion::decode_features(g.rows.data(), int(g.frames), L, m.skeleton, 1.0 / m.config.fps,
                                 {}, true);
}

// ---- Streaming ----

StreamGenerator::StreamGenerator(Context& ctx, const PackedModel& m, const GenerateOptions& opt,
                                 const motion::Motion* style)
    : ctx_(ctx), m_(m), opt_(opt) {
  const ModelConfig& c = m.model->config;
  check(!c.has_wavlm(),
        "--stream: models with a WavLM branch cannot stream yet (WavLM needs the whole clip)");
  check(!c.loudness_normalize,
        "--stream: the model normalises loudness over the whole clip (audio.loudness_normalize); "
        "streaming needs it off");
  Tensor z = style_codes(ctx, m, {style}, opt);
  Tensor seed = ctx.zeros({1, c.pose_dims()});
  session_ =
      ar_begin(ctx, m.generator, &m.sem, c, m.stats, {1e9f}, z, seed, 256, opt.sem && c.sem_enabled,
               opt.sem_weight, nullptr, {opt.seed, opt.temperature, opt.top_k});
  // Nothing stays pending on ctx between calls: push_together records a stream's steps into
  // another context, which must find its initial state already made.
  ctx.run();
}

GeneratedMotion StreamGenerator::push(const float* samples, size_t n) {
  check(!finished_, "stream: push after finish");
  samples_.insert(samples_.end(), samples, samples + n);
  return advance(false);
}

GeneratedMotion StreamGenerator::finish() {
  check(!finished_, "stream: finished twice");
  check_audio_length(size_t(samples_in()), m_.model->config, "stream");
  GeneratedMotion g = advance(true);
  finished_ = true;
  return g;
}

GeneratedMotion StreamGenerator::advance(bool ended) {
  record(ctx_, ended);
  if (final_frames(ended) <= emitted_) {
    ctx_.run();
    return {};
  }
  return take_final(ctx_.read(session_.buf.motion), ended);
}

std::vector<GeneratedMotion> StreamGenerator::push_together(
    Context& ctx, const std::vector<StreamGenerator*>& streams,
    const std::vector<std::pair<const float*, size_t>>& chunks) {
  check(streams.size() == chunks.size(), "stream: push_together takes one chunk per stream");
  for (const StreamGenerator* s : streams) check(!s->finished_, "stream: push after finish");
  std::vector<const Tensor*> reads;
  std::vector<size_t> reading;  // the streams with frames to take, in reads' order
  for (size_t i = 0; i < streams.size(); ++i) {
    StreamGenerator& s = *streams[i];
    s.samples_.insert(s.samples_.end(), chunks[i].first, chunks[i].first + chunks[i].second);
    s.record(ctx, false);
    if (s.final_frames(false) > s.emitted_) {
      reads.push_back(&s.session_.buf.motion);
      reading.push_back(i);
    }
  }
  std::vector<GeneratedMotion> out(streams.size());
  if (reads.empty()) {
    ctx.run();
    return out;
  }
  const std::vector<std::vector<float>> motions = ctx.read(reads);
  for (size_t k = 0; k < reading.size(); ++k)
    out[reading[k]] = streams[reading[k]]->take_final(motions[k], false);
  return out;
}

void StreamGenerator::record(Context& rec, bool ended) {
  const ModelConfig& c = m_.model->config;
  const int64_t F = c.mel_features(), pad = c.audio_pad(), n = samples_in();
  // 1. STFT frames whose whole window has arrived (all of them at the end).
  const int64_t Tm_total = mel_frame_count(size_t(n), c);
  int64_t mel_ready =
      ended ? Tm_total
            : std::min<int64_t>(Tm_total, n >= c.n_fft / 2 ? (n - c.n_fft / 2) / c.hop + 1 : 0);
  if (n < c.n_fft / 2 && !ended) mel_ready = 0;
  if (mel_ready > mel_done_) {
    // sample_base_ is a whole number of hops, so the frames keep their place in the kept part.
    std::vector<float> rows =
        mel_energy_frames(samples_.data(), samples_.size(), mel_done_ - sample_base_ / c.hop,
                          mel_ready - mel_done_, c);
    mel_.insert(mel_.end(), rows.begin(), rows.end());
    mel_done_ = mel_ready;
  }
  // 2. Motion-rate feature rows whose two source rows are there.
  int64_t feat_ready;
  if (ended) {
    feat_ready = motion_frame_count(size_t(n), c);
  } else {
    const double ratio = (double(c.sample_rate) / c.hop) / c.fps;
    feat_ready = std::max<int64_t>(0, int64_t(std::floor((mel_done_ - 2) / ratio)) + 1);
    while (feat_ready > 0 && int64_t(std::floor((feat_ready - 1) * ratio + 1e-9)) + 1 >= mel_done_)
      --feat_ready;
    feat_ready = std::min(feat_ready, motion_frame_count(size_t(n), c) - 1);
  }
  if (feat_ready > feat_done_) {
    std::vector<float> rows =
        resample_rows(mel_, mel_done_, F, feat_done_, feat_ready, c, mel_base_);
    normalize_audio_rows(m_.audio, rows);
    feats_.insert(feats_.end(), rows.begin(), rows.end());
    feat_done_ = feat_ready;
  }
  // 3. Generated frames: those whose conv neighbourhood (+-pad rows) is there.
  const int64_t gen_ready = ended ? feat_done_ : std::max<int64_t>(0, feat_done_ - pad);
  const int64_t g0 = session_.done;
  if (gen_ready > g0) {
    const int64_t count = gen_ready - g0 + 2 * pad;
    const std::vector<float> w = gather_window(
        feats_, feat_base_, ended ? feat_done_ : int64_t(1) << 40, F, g0 - pad, count);
    Tensor x = rec.from({1, F, count}, w), audio = rec.zeros({1, c.audio_dim, gen_ready - g0});
    audio_low_forward(rec, m_.audio, x, 0, audio);
    ar_run(rec, m_.generator, &m_.sem, session_, audio);
  }
  forget_used();
}

void StreamGenerator::forget_used() {
  const ModelConfig& c = m_.model->config;
  const int64_t F = c.mel_features();
  // Samples: the next STFT frame's window starts n_fft / 2 before its centre, and at the end of
  // the stream its reflection of the samples past the end reaches one sample further back (a
  // hop of margin). The part dropped is a whole number of hops (record's frame numbering).
  const int64_t keep_sample =
      std::max<int64_t>(0, (mel_done_ - 1) * c.hop - c.n_fft / 2) / c.hop * c.hop;
  if (keep_sample > sample_base_) {
    samples_.erase(samples_.begin(), samples_.begin() + (keep_sample - sample_base_));
    sample_base_ = keep_sample;
  }
  // Mel rows: the next feature row interpolates rows floor(i * ratio) and the next; two rows
  // of margin for the ratio's rounding.
  const double ratio = (double(c.sample_rate) / c.hop) / c.fps;
  const int64_t keep_mel =
      std::clamp<int64_t>(int64_t(std::floor(feat_done_ * ratio)) - 2, mel_base_, mel_done_);
  mel_.erase(mel_.begin(), mel_.begin() + (keep_mel - mel_base_) * F);
  mel_base_ = keep_mel;
  // Feature rows: the next chunk's conv reads from audio_pad() rows before its first frame.
  const int64_t keep_feat =
      std::clamp<int64_t>(session_.done - c.audio_pad(), feat_base_, feat_done_);
  feats_.erase(feats_.begin(), feats_.begin() + (keep_feat - feat_base_) * F);
  feat_base_ = keep_feat;
}

// 4. Frames that SEM will not touch again.
int64_t StreamGenerator::final_frames(bool ended) const {
  return ended ? session_.done : sem_final_frames(session_);
}

GeneratedMotion StreamGenerator::take_final(const std::vector<float>& motion, bool ended) {
  const int64_t last = final_frames(ended);
  GeneratedMotion g =
      extract(motion, session_.dims, 0, emitted_, last, "the stream", session_.base);
  emitted_ = last;
  // Frames written out are not needed again, but the last one made: the next frame's root
  // integrates from it.
  session_.keep_from = std::max(session_.base, std::min(emitted_, session_.done - 1));
  return g;
}

}  // namespace casg::model
