#pragma once
// Frame-rate conversion of a BVH motion to any rate: local rotations are slerped (short way),
// translations interpolated linearly. Output frame i sits at time i / fps; the clip keeps its
// span ((frames - 1) / old fps), so 60 -> 30 keeps every second frame as it was.
#include "motion/bvh.hpp"

namespace casg::motion {

Motion resample(const Motion& motion, double fps);

}  // namespace casg::motion
