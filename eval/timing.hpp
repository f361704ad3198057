#pragma once
// The timing score (docs/EVAL.md "Timing score"): does the motion move when the recording
// moves? The upper body's speed envelope of the motion is correlated with the reference's at
// lag 0, and read against the same correlation with the motion delayed by the BeatAlign
// controls' 0.5-4 s (eval/controls.hpp); the margin is the lag-0 correlation minus the delayed
// ones' mean. The recording against itself scores 1 minus its delayed mean; motion that ignores
// the speech scores about 0. Unlike BeatAlign it needs no onset detector, only the recording.
#include <string>
#include <vector>

#include "eval/controls.hpp"
#include "eval/track.hpp"

namespace casg::eval {

// Seconds the envelope is smoothed over (a centred moving average): shorter than a stroke
// (half a second), longer than the frame-to-frame jitter the correlation should not reward.
inline constexpr double kEnvelopeSeconds = 0.2;

// Frames of `frames` at `fps` long enough to score: twice the longest control delay, so that a
// delayed copy is never mostly the motion itself wrapped round.
bool long_enough_for_timing(int frames, double fps);
// The same rule in words, for a report that skips the score.
std::string timing_too_short();

// The mean speed of `joints` per frame (joint_speeds), smoothed over kEnvelopeSeconds.
std::vector<double> speed_envelope(const Track& track, const std::vector<int>& joints);

struct TimingEnvelopes {
  std::vector<double> motion, reference;  // both on the motion's frames, the common duration
  double fps = 30;
};

// The two envelopes on the motion's frame times (the reference's resampled linearly when its
// frame rate differs), over the time both cover. Fails when that is not long_enough_for_timing.
TimingEnvelopes timing_envelopes(const Track& motion, const std::vector<int>& motion_joints,
                                 const Track& reference, const std::vector<int>& reference_joints);

// Pearson's correlation of the motion's envelope (through `map`, a control's frame map, when
// given) with the reference's; 0 where either is constant (a motionless control).
double envelope_correlation(const TimingEnvelopes& e, const FrameMap* map);

}  // namespace casg::eval
