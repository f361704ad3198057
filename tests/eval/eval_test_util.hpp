#pragma once
// Shared by the eval tests: the bundled ZEGGS take and small synthetic motions.
#include <cmath>
#include <string>

#include "motion/bvh.hpp"

namespace casg::test {

inline std::string zeggs(const std::string& ext) {
  return std::string(CASG_TEST_DATA) + "/../../data/zeggs/067_Speech_2_x_1_0." + ext;
}

// A chain of joints (root with 6 channels, the rest 3) named `names`, every frame still, 30 fps.
inline motion::Motion still_chain(const std::vector<std::string>& names, int frames) {
  std::string text = "HIERARCHY\n";
  for (size_t i = 0; i < names.size(); ++i) {
    text += std::string(i == 0 ? "ROOT " : "JOINT ") + names[i] + "\n{\nOFFSET 0 " +
            (i ? "10" : "0") + " 0\n";
    text += i == 0 ? "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
                   : "CHANNELS 3 Zrotation Yrotation Xrotation\n";
  }
  text += "End Site\n{\nOFFSET 0 10 0\n}\n";
  for (size_t i = 0; i < names.size(); ++i) text += "}\n";
  text += "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.0333333333333333\n";
  const size_t channels = 6 + 3 * (names.size() - 1);
  for (int f = 0; f < frames; ++f) {
    for (size_t c = 0; c < channels; ++c) text += "0 ";
    text += "\n";
  }
  return motion::parse_bvh(text, "synthetic.bvh");
}

}  // namespace casg::test
