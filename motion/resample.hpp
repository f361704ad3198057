#pragma once
// Frame-rate conversion of a BVH motion to any rate: local rotations are slerped (short way),
// translations interpolated linearly. Output frame i sits at time i / fps; the clip keeps its
// span ((frames - 1) / old fps), so 60 -> 30 keeps every second frame as it was.
#include "motion/bvh.hpp"

namespace casg::motion {

Motion resample(const Motion& motion, double fps);

// Rates within this relative tolerance are the same rate: exporters write the Frame Time
// rounded (0.008333 for 1/120 s is 120.005 fps), and resampling by 0.004 % drops a frame.
constexpr double kSameRateTolerance = 5e-4;

// `motion` at `fps`: resampled when its rate differs by more than kSameRateTolerance, else
// the same frames with the frame time set to exactly 1 / fps.
Motion at_rate(const Motion& motion, double fps);

}  // namespace casg::motion
