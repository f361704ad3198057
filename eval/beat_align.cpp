#include "eval/beat_align.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "audio/onsets.hpp"
#include "core/error.hpp"

namespace casg::eval {

double gahr(const std::vector<double>& motion_beats, const std::vector<double>& onsets,
            double sigma) {
  check(!onsets.empty(), "BeatAlign: no audio onsets in the scored window");
  double sum = 0;
  for (double b : onsets) {
    double nearest = std::numeric_limits<double>::infinity();
    for (double a : motion_beats) nearest = std::min(nearest, std::abs(a - b));
    sum += std::exp(-nearest * nearest / (2 * sigma * sigma));
  }
  return sum / double(onsets.size());
}

std::vector<int> relative_minima(const std::vector<double>& x, int order) {
  check(order >= 1, "relative_minima: order must be at least 1");
  const int n = int(x.size());
  std::vector<int> out;
  for (int i = 0; i < n; ++i) {
    bool is_min = true;
    for (int s = 1; s <= order && is_min; ++s)
      is_min = x[size_t(i)] < x[size_t(std::min(i + s, n - 1))] &&
               x[size_t(i)] < x[size_t(std::max(i - s, 0))];
    if (is_min) out.push_back(i);
  }
  return out;
}

namespace {

audio::OnsetParams emage_onset_params() {
  audio::OnsetParams p;
  p.sr = kBeatAudioRate;
  p.hop = 512;
  return p;
}

}  // namespace

std::vector<float> emage_audio_slice(const std::vector<float>& audio16k, int motion_frames,
                                     double fps, const EmageOptions& o) {
  // Python's int(16000 / 30 * n) and int(60 * 16000 / 30), in the same order of operations.
  const size_t cut =
      std::min(audio16k.size(), size_t(double(kBeatAudioRate) / fps * motion_frames));
  const size_t offset = size_t(double(o.mask) * kBeatAudioRate / fps);
  const size_t end = std::min(cut, audio16k.size() > offset ? audio16k.size() - offset : 0);
  check(end > offset, "BeatAlign (EMAGE): the audio is shorter than the " +
                          std::to_string(2 * o.mask) + " frames its protocol trims");
  return std::vector<float>(audio16k.begin() + long(offset), audio16k.begin() + long(end));
}

std::vector<float> emage_onset_strength(const std::vector<float>& slice) {
  return audio::onset_strength(slice, emage_onset_params());
}

std::vector<double> emage_onsets(const std::vector<float>& audio16k, int motion_frames, double fps,
                                 const EmageOptions& o) {
  const audio::OnsetParams p = emage_onset_params();
  const std::vector<float> env =
      emage_onset_strength(emage_audio_slice(audio16k, motion_frames, fps, o));
  std::vector<double> times;
  for (int f : audio::onset_detect(env, p.sr, p.hop)) times.push_back(double(f) * p.hop / p.sr);
  return times;
}

std::vector<double> mean_joint_speeds(const Track& track, const std::vector<int>& joints) {
  const auto speed = joint_speeds(track, joints);
  std::vector<double> mean(joints.size(), 0.0);
  for (const auto& row : speed)
    for (size_t k = 0; k < joints.size(); ++k) mean[k] += row[k];
  for (double& m : mean) m /= double(speed.size());
  return mean;
}

void check_emage_frames(int frames, const EmageOptions& o) {
  check(frames > 2 * o.mask, "BeatAlign (EMAGE): the motion has " + std::to_string(frames) +
                                 " frames, not more than the " + std::to_string(2 * o.mask) +
                                 " its protocol trims");
}

EmageScore emage_beat_align(const Track& track, const std::vector<int>& joints,
                            const std::vector<double>& mean_speed,
                            const std::vector<double>& onsets, const EmageOptions& o) {
  check(mean_speed.size() == joints.size(), "BeatAlign (EMAGE): one mean speed per joint");
  const int n = track.frames;
  check_emage_frames(n, o);
  const auto speed = joint_speeds(track, joints);
  EmageScore r;
  for (size_t k = 0; k < joints.size(); ++k) {
    const double norm = mean_speed[k] > 0 ? 1.0 / mean_speed[k] : 0.0;
    std::vector<double> v(static_cast<size_t>(n));
    for (int t = 0; t < n; ++t) v[size_t(t)] = speed[size_t(t)][k] * norm;
    const std::vector<double> slice(v.begin() + o.mask, v.end() - o.mask);
    std::vector<int> kept;
    std::vector<double> times;
    for (int c : relative_minima(slice, o.order)) {
      if (v[size_t(o.corrected ? c + o.mask : c)] > o.threshold) {
        kept.push_back(c);
        times.push_back(c / track.fps);
      }
    }
    r.per_joint.push_back(gahr(times, onsets, kBeatSigma));
    r.beats.push_back(std::move(kept));
  }
  double sum = 0;
  for (double s : r.per_joint) sum += s;
  r.score = sum / double(r.per_joint.size());
  return r;
}

Beat2022Audio beat2022_onsets(const std::vector<float>& audio16k, const Beat2022Options& o) {
  const size_t a = size_t(o.t_start * kBeatAudioRate),
               b = std::min(audio16k.size(), size_t(o.t_end * kBeatAudioRate));
  check(b > a, "BeatAlign (BEAT 2022): the audio is no longer than the " +
                   std::to_string(int(o.t_start)) + " s its protocol skips");
  const std::vector<float> slice(audio16k.begin() + long(a), audio16k.begin() + long(b));
  audio::OnsetParams p;
  p.sr = kBeatAudioRate;
  p.hop = 512;
  p.pad_mode = audio::PadMode::Reflect;
  p.fmax = 11025;
  audio::StrengthAndRms sr = audio::onset_strength_and_rms(slice, p);
  Beat2022Audio r;
  r.envelope = std::move(sr.envelope);
  r.onset_raw = audio::onset_detect(r.envelope, 22050, p.hop);  // sr not passed upstream
  r.onset_bt = audio::onset_backtrack(r.onset_raw, sr.rms);
  for (int f : r.onset_bt)
    r.times.push_back(double(f) * p.hop / 22050.0);  // frames_to_time defaults
  return r;
}

std::string channel_joint(const motion::Skeleton& skeleton, int channel) {
  for (const auto& j : skeleton.joints)
    if (j.first_channel <= channel && channel < j.first_channel + int(j.channels.size()))
      return j.name;
  return "";
}

Beat2022Score beat2022_beat_align(const motion::Motion& motion, const std::vector<double>& onsets,
                                  const Beat2022Options& o) {
  const double ratio = motion.fps() / o.pose_fps;
  const int stride = int(std::lround(ratio));
  check(stride >= 1 && std::abs(ratio - stride) < 1e-6,
        "BeatAlign (BEAT 2022): the motion's frame rate must be a multiple of 15 fps");
  const motion::Skeleton& s = motion.skeleton;
  check(s.channel_count >= o.slot + 3, "BeatAlign (BEAT 2022): the BVH rows have fewer than " +
                                           std::to_string(o.slot + 3) + " channels");
  Beat2022Score r;
  const int frames = (motion.frames + stride - 1) / stride;
  std::vector<double> vel;
  for (int t = 0; t + 1 < frames; ++t) {
    const double* x0 = motion.row(t * stride) + o.slot;
    const double* x1 = motion.row((t + 1) * stride) + o.slot;
    vel.push_back(std::sqrt((x1[0] - x0[0]) * (x1[0] - x0[0]) + (x1[1] - x0[1]) * (x1[1] - x0[1]) +
                            (x1[2] - x0[2]) * (x1[2] - x0[2])));
  }
  const size_t a = size_t(o.t_start * o.pose_fps),
               b = std::min(vel.size(), size_t(o.t_end * o.pose_fps));
  check(b > a, "BeatAlign (BEAT 2022): the motion is no longer than the " +
                   std::to_string(int(o.t_start)) + " s its protocol skips");
  r.minima =
      relative_minima(std::vector<double>(vel.begin() + long(a), vel.begin() + long(b)), o.order);
  std::vector<double> times;
  for (int m : r.minima) times.push_back(m / o.pose_fps);
  r.score = gahr(times, onsets, kBeatSigma);
  return r;
}

}  // namespace casg::eval
