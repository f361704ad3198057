#pragma once
// BeatAlign (beat consistency) as the two reference codes compute it, quirks included
// (docs/EVAL.md; ../shared/reference/METRICS.md sections 0-2 cite the lines):
//   EMAGE (2024)  PantoMatrix scripts/EMAGE_2024: 13 upper-body joints, world-position speed
//                 normalised per joint, minima of order 7 above 0.3, 2 s trimmed at both ends,
//                 onsets by librosa.onset_detect at 16 kHz.
//   BEAT (2022)   PantoMatrix scripts/BEAT_2022: one Euler-channel triplet of the BVH row at
//                 15 fps, minima of order 2, onsets backtracked to the RMS minimum and turned to
//                 seconds at 22050 Hz although the audio is 16 kHz.
#include <string>
#include <vector>

#include "eval/track.hpp"
#include "motion/bvh.hpp"

namespace casg::eval {

constexpr double kBeatSigma = 0.3;  // seconds, both flavours
constexpr int kBeatAudioRate = 16000;

// PantoMatrix's GAHR(a = motion beats, b = audio onsets, sigma), seconds: the mean over the
// onsets of exp(-d^2 / 2 sigma^2), d the distance from the onset to its nearest motion beat. No
// motion beats: 0. No onsets: an error (upstream divides by zero).
double gahr(const std::vector<double>& motion_beats, const std::vector<double>& onsets,
            double sigma);

// scipy.signal.argrelextrema(x, np.less, order)[0] (mode 'clip'): i is kept when x[i] is below
// every x[i +- s], s = 1..order, indices clipped to the ends, so the first and last samples never
// qualify.
std::vector<int> relative_minima(const std::vector<double>& x, int order);

// ---- EMAGE (2024) ---------------------------------------------------------------------------

struct EmageOptions {
  int mask = 60;           // frames dropped at each end (2 s at 30 fps)
  int order = 7;           // argrelextrema order
  double threshold = 0.3;  // normalised speed a beat must exceed
  // false: as written, a beat at slice-relative frame j is kept when the speed at frame j (60
  // frames early) exceeds the threshold; true: the speed at the beat itself.
  bool corrected = false;
};

// Audio onsets of EMAGE's test (emage_trainer.py 771-774): the audio cut to the motion's n
// frames, then [mask / fps, len(audio) - mask / fps) seconds of it (the end index uses the whole
// audio's length), onset_detect(sr 16000, hop 512, units 'time'). Seconds from the slice start.
std::vector<double> emage_onsets(const std::vector<float>& audio16k, int motion_frames, double fps,
                                 const EmageOptions& o = {});
// The audio those onsets are detected in, and the onset strength over it (what --plot draws).
std::vector<float> emage_audio_slice(const std::vector<float>& audio16k, int motion_frames,
                                     double fps, const EmageOptions& o = {});
std::vector<float> emage_onset_strength(const std::vector<float>& slice);

struct EmageScore {
  double score = 0;                     // mean over the joints
  std::vector<double> per_joint;        // GAHR of each joint
  std::vector<std::vector<int>> beats;  // per joint, frames from the slice start
};
// `mean_speed[k]`: joint k's mean speed over the reference motion (EMAGE's mmae); a joint whose
// mean speed is 0 has no beats. Fails when the motion has no more than 2 * mask frames.
EmageScore emage_beat_align(const Track& track, const std::vector<int>& joints,
                            const std::vector<double>& mean_speed,
                            const std::vector<double>& onsets, const EmageOptions& o = {});
// Fails unless a motion of `frames` frames outlasts the 2 * mask frames the protocol trims.
void check_emage_frames(int frames, const EmageOptions& o = {});
// Mean speed of each joint over every frame (the mmae statistic).
std::vector<double> mean_joint_speeds(const Track& track, const std::vector<int>& joints);

// ---- BEAT (2022) ----------------------------------------------------------------------------

struct Beat2022Options {
  double t_start = 10, t_end = 500;  // seconds scored (test.py 152-153)
  double pose_fps = 15;
  int order = 2;
  int slot = 36;  // first of the three row channels read as "right_wrist" (metric.py load_pose)
};

struct Beat2022Audio {
  std::vector<float> envelope;           // onset strength of the slice
  std::vector<int> onset_raw, onset_bt;  // frames; onset_bt backtracked to the RMS minimum
  std::vector<double> times;             // onset_bt * 512 / 22050 (as written)
};
// librosa 0.8.0 (BEAT's pin): reflect padding, mel fmax fixed at 11025 Hz; onset_detect with sr
// left at its default 22050 for the peak-picking windows. Fails when the audio is no longer
// than t_start.
Beat2022Audio beat2022_onsets(const std::vector<float>& audio16k, const Beat2022Options& o = {});

struct Beat2022Score {
  double score = 0;
  std::vector<int> minima;  // 15 fps frames from t_start
};
// The name of the joint whose channels hold row channel `channel` ("" when none does).
std::string channel_joint(const motion::Skeleton& skeleton, int channel);
// The motion's BVH rows at pose_fps (every k-th frame; the frame rate must be a multiple of it).
Beat2022Score beat2022_beat_align(const motion::Motion& motion, const std::vector<double>& onsets,
                                  const Beat2022Options& o = {});

}  // namespace casg::eval
