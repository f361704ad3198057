#include "eval/joints.hpp"

#include "core/error.hpp"

namespace casg::eval {

const std::vector<std::string>& beat_upper_body() {
  static const std::vector<std::string> names{
      "Spine",    "Spine2",  "Spine3",       "Neck",        "RightShoulder", "LeftShoulder", "Head",
      "RightArm", "LeftArm", "RightForeArm", "LeftForeArm", "RightHand",     "LeftHand"};
  return names;
}

const std::vector<std::string>& smplx_upper_body() {
  static const std::vector<std::string> names{
      "spine1",       "spine2",     "spine3",        "neck",           "left_collar",
      "right_collar", "head",       "left_shoulder", "right_shoulder", "left_elbow",
      "right_elbow",  "left_wrist", "right_wrist"};
  return names;
}

namespace {

bool has_all(const motion::Skeleton& s, const std::vector<std::string>& names) {
  for (const auto& n : names)
    if (s.find(n) < 0) return false;
  return true;
}

}  // namespace

std::vector<int> find_joints(const motion::Skeleton& skeleton,
                             const std::vector<std::string>& names, const std::string& file) {
  std::vector<std::string> want = names;
  if (want.empty()) {
    if (has_all(skeleton, beat_upper_body()))
      want = beat_upper_body();
    else if (has_all(skeleton, smplx_upper_body()))
      want = smplx_upper_body();
    else
      fail(file +
           ": the skeleton has neither the BEAT/ZEGGS nor the SMPL-X upper-body joint "
           "names; name the joints to score with --joints");
  }
  std::vector<int> idx;
  for (const auto& n : want) {
    const int j = skeleton.find(n);
    check(j >= 0, file + ": no joint named '" + n + "'");
    idx.push_back(j);
  }
  return idx;
}

std::vector<std::string> parse_joint_list(const std::string& csv) {
  std::vector<std::string> out;
  std::string cur;
  for (size_t i = 0; i <= csv.size(); ++i) {
    if (i == csv.size() || csv[i] == ',') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else if (csv[i] != ' ') {
      cur += csv[i];
    }
  }
  return out;
}

}  // namespace casg::eval
