#pragma once
// Left/right mirroring across the character's sagittal plane (x -> -x in BVH space): each
// joint takes its partner's mirrored local rotation and translation; joints without a partner
// mirror in place. Offsets are kept, so the result is exact for a symmetric skeleton (ZEGGS,
// BEAT). Mirroring twice gives the original motion back.
#include <string>
#include <utility>
#include <vector>

#include "motion/bvh.hpp"

namespace casg::motion {

// Partner of every joint (itself when none). Without explicit pairs, names are paired by
// swapping "Left"<->"Right", "left"<->"right", a leading "L"/"R" before '_' or an upper-case
// letter ("LArm", "L_Arm"), or a trailing "_L"/"_R". Explicit pairs must name real joints.
std::vector<int> mirror_partners(
    const Skeleton& skeleton, const std::vector<std::pair<std::string, std::string>>& pairs = {});

Motion mirror(const Motion& motion, const std::vector<int>& partners);
inline Motion mirror(const Motion& motion) {
  return mirror(motion, mirror_partners(motion.skeleton));
}

}  // namespace casg::motion
