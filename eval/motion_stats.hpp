#pragma once
// How much and how smoothly a clip moves, printed for the generated motion beside the
// reference: the numbers that show over-smoothing, jitter, drift and freezing at a glance.
#include <vector>

#include "eval/track.hpp"

namespace casg::eval {

struct MotionStats {
  double speed = 0;  // cm/s: mean over the joints and frames of |p[t+1] - p[t]| * fps
  double jerk = 0;  // cm/s^3: GENEA's jerk (np.diff n = 3, L2 per joint, * fps^3), mean over joints
  double root_drift =
      0;              // m: ground-plane distance of the root joint between the first and last frame
  double frozen = 0;  // fraction of frames t >= 1 whose every joint lies within 1 cm of frame t - 1
  double frozen_longest =
      0;             // s: the longest run of such frames (a stretch where the motion stops)
  double l1div = 0;  // BEAT / EMAGE L1 diversity: sum |R - mean_t R| / frames, R = the joints'
                     // positions relative to the root, metres (not divided by the width)
};

// `to_cm` scales the track's units to centimetres (1 for a BVH in cm).
MotionStats motion_stats(const Track& track, const std::vector<int>& joints, double to_cm);

// How much a periodic process (the SEM's windows) jerks the motion at its boundaries: the mean
// acceleration |p[t+1] − 2 p[t] + p[t−1]| over the joints at the frames on either side of a
// boundary (absolute frame first + t ≡ 0 or −1 mod period) over its mean at every other frame.
// 1: no trace of the boundaries; the old SEM's canned clips gave 20.
double boundary_acceleration_ratio(const Track& track, const std::vector<int>& joints, int period,
                                   int first);

}  // namespace casg::eval
