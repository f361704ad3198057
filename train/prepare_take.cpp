#include "train/prepare_take.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/error.hpp"
#include "model/audio_encoder.hpp"
#include "model/pipeline.hpp"
#include "motion/features.hpp"
#include "motion/mirror.hpp"
#include "motion/resample.hpp"
#include "train/beat_labels.hpp"

namespace casg::train {

namespace fs = std::filesystem;

namespace {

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

// A take whose audio and motion differ by more than max(1 s, 5 %) of the longer is not one
// recording (a wrong pairing, or a file cut short): training on it would teach gestures out of
// time with the speech, so it is a bad take, skipped and listed. Within that tolerance both are
// cut to the shorter.
void check_lengths_match(const Take& t, int64_t audio_frames, int64_t motion_frames, double fps) {
  const int64_t longer = std::max(audio_frames, motion_frames);
  const double tolerance = std::max(fps, 0.05 * double(longer));
  if (double(std::abs(audio_frames - motion_frames)) <= tolerance) return;
  char b[160];
  std::snprintf(b, sizeof b, ": %.1f s of audio for %.1f s of motion in ",
                double(audio_frames) / fps, double(motion_frames) / fps);
  fail(t.wav.string() + b + t.motion.string() +
       ": the lengths differ by more than 1 s and 5 % (not one recording?)");
}

}  // namespace

DecodedTake decode_take(const Take& t, int index, const PrepareOptions& opt,
                        const model::ModelConfig& mc, WavlmEncoder* wavlm,
                        const motion::SmplxModel* smplx, bool labels) {
  DecodedTake d;
  d.motion = smplx ? motion::read_beat2_take(t.motion, *smplx) : motion::read_bvh(t.motion);
  d.motion = motion::at_rate(d.motion, opt.fps);
  check(d.motion.frames >= kMinTakeFrames,
        t.motion.string() + ": fewer than " + std::to_string(kMinTakeFrames) + " frames");
  const io::Audio a = model::load_model_audio(t.wav, mc);
  d.audio = model::audio_features(a.samples, mc);
  const int F = mc.mel_features();
  const int64_t Ta = int64_t(d.audio.size()) / F;
  check_lengths_match(t, Ta, d.motion.frames, opt.fps);
  d.frames = std::min<int64_t>(Ta, d.motion.frames);
  check(d.frames >= kMinTakeFrames,
        t.wav.string() + ": shorter than " + std::to_string(kMinTakeFrames) + " motion frames");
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

std::vector<CacheClip> copies_at_speed(const DecodedTake& d, double speed,
                                       const PrepareOptions& opt, const model::ModelConfig& mc,
                                       TextEncoder* text, int F, int Dw) {
  const bool as_recorded = speed == 1.0;
  if (!as_recorded && d.val_from < kMinTakeFrames) return {};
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

}  // namespace casg::train
