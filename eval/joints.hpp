#pragma once
// Which joints a metric reads, by name. The defaults are EMAGE's upper body (its SMPL-X ids 3, 6,
// 9, 12-21: spine1-3, neck, collars, head, shoulders, elbows, wrists) under the BEAT/ZEGGS
// skeleton's names and under SMPL-X's; --joints overrides them with any names.
#include <string>
#include <vector>

#include "motion/bvh.hpp"

namespace casg::eval {

// Spine, Spine2, Spine3, Neck, Right/LeftShoulder, Head, Right/LeftArm, Right/LeftForeArm,
// Right/LeftHand (the 75-joint BEAT / ZEGGS skeleton).
const std::vector<std::string>& beat_upper_body();
// spine1, spine2, spine3, neck, left/right_collar, head, left/right_shoulder, left/right_elbow,
// left/right_wrist.
const std::vector<std::string>& smplx_upper_body();

// The skeleton's indices of `names`; with `names` empty, the first default set whose every name
// the skeleton has. Fails naming `file` and the first missing joint.
std::vector<int> find_joints(const motion::Skeleton& skeleton,
                             const std::vector<std::string>& names, const std::string& file);

// "A,B,C" -> names (empty string: empty list, the defaults).
std::vector<std::string> parse_joint_list(const std::string& csv);

}  // namespace casg::eval
