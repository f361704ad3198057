#include "eval/evaluate.hpp"

#include <cmath>
#include <cstdio>
#include <map>

#include "core/error.hpp"
#include "eval/beat_align.hpp"
#include "eval/controls.hpp"
#include "eval/frechet.hpp"
#include "eval/joints.hpp"
#include "eval/kinetic.hpp"
#include "eval/motion_stats.hpp"
#include "eval/timing.hpp"

namespace casg::eval {

using nlohmann::json;

namespace {

// The score of a motion (frame map: identity) and of each of its controls.
json score_with_controls(const std::function<double(const FrameMap*)>& score, int frames,
                         double fps) {
  json j;
  const double s = score(nullptr);
  j["score"] = s;
  std::vector<double> delayed;
  for (const Control& c : controls(frames, fps)) {
    const double v = score(&c.map);
    if (c.delay > 0) {
      j["delayed"][c.name] = v;
      delayed.push_back(v);
    } else {
      j[c.name] = v;
    }
  }
  const Margin mg = alignment_margin(s, delayed);
  j["delayed_mean"] = mg.mean_delayed;
  j["delayed_std"] = mg.std_delayed;
  j["margin"] = mg.margin;
  return j;
}

// Runs f, prefixing any error with the file it concerns.
template <class F>
auto blaming(const std::string& file, F f) {
  try {
    return f();
  } catch (const Error& e) {
    fail(file + ": " + e.what());
  }
}

// One motion under evaluation: the segment of it, its joint positions and scored joints, and
// the mean joint speeds EMAGE normalises it by.
struct Scored {
  motion::Motion part;
  Track track;
  std::string path;
  std::vector<int> joints;
  std::vector<double> mean_speed;
};

const char* const kRoles[] = {"generated", "reference"};

json stats_json(const MotionStats& s) {
  return {{"speed_cm_s", s.speed},
          {"jerk_cm_s3", s.jerk},
          {"root_drift_m", s.root_drift},
          {"frozen_fraction", s.frozen},
          {"frozen_longest_s", s.frozen_longest},
          {"l1div", s.l1div}};
}

// BeatAlign, EMAGE, for each motion against the onsets of its length.
json emage_json(const std::vector<Scored>& motions, const std::vector<std::vector<double>>& onsets,
                bool corrected) {
  EmageOptions eo;
  eo.corrected = corrected;
  json j;
  for (size_t k = 0; k < motions.size(); ++k) {
    const Scored& s = motions[k];
    j[kRoles[k]] = blaming(s.path, [&] {
      return score_with_controls(
          [&](const FrameMap* map) {
            return emage_beat_align(map ? remap(s.track, *map) : s.track, s.joints, s.mean_speed,
                                    onsets[k], eo)
                .score;
          },
          s.part.frames, s.part.fps());
    });
  }
  j["onsets"] = onsets[0].size();
  j["scored_frames"] = motions[0].part.frames - 2 * eo.mask;
  return j;
}

// The timing score of each motion against the reference (the reference's own: against
// itself); skipped, and said so, on clips too short for it.
json timing_json(const std::vector<Scored>& motions) {
  const Scored& ref = motions.back();
  json j;
  for (const Scored& s : motions)
    if (!long_enough_for_timing(s.part.frames, s.part.fps())) {
      j["skipped"] = timing_too_short();
      return j;
    }
  for (size_t k = 0; k < motions.size(); ++k) {
    const Scored& s = motions[k];
    j[kRoles[k]] = blaming(s.path, [&] {
      const TimingEnvelopes e = timing_envelopes(s.track, s.joints, ref.track, ref.joints);
      return score_with_controls([&](const FrameMap* map) { return envelope_correlation(e, map); },
                                 int(e.reference.size()), e.fps);
    });
  }
  return j;
}

// BeatAlign, BEAT 2022: skipped (and said so) on clips no longer than its 10 s lead-in.
json beat2022_json(const std::vector<Scored>& motions, const std::vector<float>& audio,
                   const std::string& audio_path) {
  const Beat2022Options bo;
  json j;
  if (double(audio.size()) / kBeatAudioRate <= bo.t_start ||
      motions[0].part.duration() <= bo.t_start + 1) {
    j["skipped"] = "the clip is not longer than the 10 s the BEAT 2022 protocol skips";
    return j;
  }
  const Beat2022Audio onsets = blaming(audio_path, [&] { return beat2022_onsets(audio, bo); });
  j["onsets"] = onsets.times.size();
  if (onsets.times.empty()) {
    j["skipped"] = "no audio onsets after the 10 s the BEAT 2022 protocol skips";
    return j;
  }
  j["note"] = "onset frames turned to seconds at 22050 Hz for 16 kHz audio, as BEAT's code does";
  for (size_t k = 0; k < motions.size(); ++k) {
    const Scored& s = motions[k];
    j[kRoles[k]] = blaming(s.path, [&] {
      return score_with_controls(
          [&](const FrameMap* map) {
            return beat2022_beat_align(map ? remap(s.part, *map) : s.part, onsets.times, bo).score;
          },
          s.part.frames, s.part.fps());
    });
    j[kRoles[k]]["joint"] = channel_joint(s.part.skeleton, bo.slot);
  }
  return j;
}

// A Fréchet distance with each set's diversity (mean pairwise distance) and size: FGD on the
// extractor's codes as they are, FID_k / Div_k on kinetic features standardised by the reference's.
json frechet_json(const Eigen::MatrixXd& generated, const Eigen::MatrixXd& reference) {
  return {{"value", frechet_distance(generated, reference)},
          {"div_generated", mean_pairwise_distance(generated)},
          {"div_reference", mean_pairwise_distance(reference)},
          {"windows", {generated.rows(), reference.rows()}}};
}

json fid_k_json(Eigen::MatrixXd generated, Eigen::MatrixXd reference) {
  normalize_by_reference(reference, generated);
  return frechet_json(generated, reference);
}

}  // namespace

ClipResult evaluate_clip(const ClipInput& clip, const EvalOptions& o) {
  ClipResult out;
  json& r = out.report;
  r["audio"] = clip.audio_path;
  r["motion"] = clip.motion_path;
  if (clip.reference) r["reference"] = clip.reference_path;
  r["segment"] = {clip.start, clip.end};

  // The motion under test, then the reference. EMAGE's mean speeds come from the whole
  // reference when there is one (EMAGE takes them from its training set), else from the whole
  // motion under test.
  std::vector<std::pair<const motion::Motion*, std::string>> sources{
      {&clip.motion, clip.motion_path}};
  if (clip.reference) sources.emplace_back(&*clip.reference, clip.reference_path);
  std::vector<Scored> motions;
  for (const auto& [m, path] : sources) {
    const auto [first, end] = segment_frames(clip, *m);
    Scored s{cut_frames(*m, first, end), {}, path, find_joints(m->skeleton, o.joints, path), {}};
    s.track = track_of(s.part);
    const auto& [norm_motion, norm_path] = sources.back();
    s.mean_speed = mean_joint_speeds(track_of(*norm_motion),
                                     find_joints(norm_motion->skeleton, o.joints, norm_path));
    blaming(path, [&] { check_emage_frames(s.part.frames); });
    motions.push_back(std::move(s));
  }
  r["frames"] = motions[0].part.frames;
  r["fps"] = motions[0].part.fps();
  for (int j : motions[0].joints)
    r["joints"].push_back(clip.motion.skeleton.joints[size_t(j)].name);

  const size_t a0 = size_t(std::lround(clip.start * kBeatAudioRate));
  const size_t a1 = std::min(clip.audio.size(), size_t(std::lround(clip.end * kBeatAudioRate)));
  const std::vector<float> audio(clip.audio.begin() + long(a0), clip.audio.begin() + long(a1));

  // EMAGE's onsets depend on the motion's length only: detected once per length.
  std::map<std::pair<int, double>, std::vector<double>> by_length;
  std::vector<std::vector<double>> onsets;
  for (const Scored& s : motions) {
    auto& found = by_length[{s.part.frames, s.part.fps()}];
    if (found.empty())
      found = blaming(clip.audio_path,
                      [&] { return emage_onsets(audio, s.part.frames, s.part.fps()); });
    onsets.push_back(found);
  }
  r["beat_align"]["emage"] = emage_json(motions, onsets, false);
  r["beat_align"]["emage_corrected"] = emage_json(motions, onsets, true);
  r["beat_align"]["beat2022"] = beat2022_json(motions, audio, clip.audio_path);
  if (clip.reference) r["timing"] = timing_json(motions);

  // Motion statistics, kinetic features and FGD windows.
  std::vector<Eigen::MatrixXd> kinetic, embedded;
  for (size_t k = 0; k < motions.size(); ++k) {
    const Scored& s = motions[k];
    const Track& t = s.track;
    r["stats"][kRoles[k]] =
        stats_json(blaming(s.path, [&] { return motion_stats(t, s.joints, o.to_cm); }));
    if (o.boundary_period > 0) {
      const int first = segment_frames(clip, clip.motion).first;
      r["stats"][kRoles[k]]["boundary_accel_ratio"] = blaming(s.path, [&] {
        return boundary_acceleration_ratio(t, s.joints, o.boundary_period, first);
      });
    }
    const int window = int(std::lround(o.kinetic_window * t.fps)),
              stride = int(std::lround(o.kinetic_stride * t.fps));
    kinetic.push_back(blaming(
        s.path, [&] { return kinetic_windows(t, s.joints, window, stride, o.to_cm / 100); }));
    if (o.embed) embedded.push_back(o.embed(s.part, 0, s.part.frames, s.path));
  }
  out.kinetic_generated = kinetic[0];
  if (o.embed) out.fgd_generated = embedded[0];
  if (clip.reference) {
    out.kinetic_reference = kinetic[1];
    r["fid_k"] = fid_k_json(kinetic[0], kinetic[1]);
    if (o.embed) {
      out.fgd_reference = embedded[1];
      r["fgd"] = frechet_json(embedded[0], embedded[1]);
    }
  }
  return out;
}

namespace {

Eigen::MatrixXd stacked(const std::vector<ClipResult>& clips, Eigen::MatrixXd ClipResult::*field) {
  Eigen::Index rows = 0, cols = 0;
  for (const auto& c : clips) rows += (c.*field).rows(), cols = std::max(cols, (c.*field).cols());
  Eigen::MatrixXd out(rows, cols);
  Eigen::Index at = 0;
  for (const auto& c : clips) {
    check((c.*field).cols() == cols || (c.*field).rows() == 0,
          "the clips' feature widths differ: score them separately");
    out.middleRows(at, (c.*field).rows()) = c.*field;
    at += (c.*field).rows();
  }
  return out;
}

// The (weighted) mean of every number at the same place in the clips' reports.
json mean_numbers(const std::vector<const json*>& items, const std::vector<double>& weights) {
  const json& first = *items[0];
  if (first.is_number()) {
    double sum = 0, wsum = 0;
    for (size_t i = 0; i < items.size(); ++i) {
      if (!items[i]->is_number()) return nullptr;
      sum += weights[i] * items[i]->get<double>();
      wsum += weights[i];
    }
    return wsum > 0 ? json(sum / wsum) : json(nullptr);
  }
  if (!first.is_object()) return nullptr;
  json out = json::object();
  for (const auto& [key, value] : first.items()) {
    std::vector<const json*> sub;
    for (const json* it : items) {
      if (!it->is_object() || !it->contains(key)) break;
      sub.push_back(&(*it)[key]);
    }
    if (sub.size() != items.size()) continue;
    json m = mean_numbers(sub, weights);
    if (!m.is_null()) out[key] = m;
  }
  return out.empty() ? json(nullptr) : out;
}

}  // namespace

json mean_of(const std::vector<ClipResult>& clips) {
  check(!clips.empty(), "no clips to average");
  std::vector<const json*> reports;
  std::vector<double> ones, frames;
  for (const auto& c : clips) {
    reports.push_back(&c.report);
    ones.push_back(1);
    frames.push_back(c.report["beat_align"]["emage"].value("scored_frames", 0.0));
  }
  json mean = mean_numbers(reports, ones);
  for (const char* flavour : {"emage", "emage_corrected"}) {
    std::vector<const json*> sub;
    for (const auto& c : clips) sub.push_back(&c.report["beat_align"][flavour]);
    mean["beat_align"][flavour] = mean_numbers(sub, frames);
  }
  mean["clips"] = clips.size();
  const bool with_reference = clips[0].kinetic_reference.rows() > 0;
  for (const auto& c : clips)
    check((c.kinetic_reference.rows() > 0) == with_reference,
          "either every clip of a list has a reference or none");
  if (with_reference) {
    mean["fid_k"] = fid_k_json(stacked(clips, &ClipResult::kinetic_generated),
                               stacked(clips, &ClipResult::kinetic_reference));
    if (clips[0].fgd_reference.rows() > 0)
      mean["fgd"] = frechet_json(stacked(clips, &ClipResult::fgd_generated),
                                 stacked(clips, &ClipResult::fgd_reference));
  }
  return mean;
}

}  // namespace casg::eval
