#include "motion/mirror.hpp"

#include <cctype>

#include "core/error.hpp"
#include "motion/kinematics.hpp"

namespace casg::motion {

namespace {

// The other side's name, or "" when the name carries no side.
std::string swapped_name(const std::string& n) {
  for (auto [a, b] : {std::pair<const char*, const char*>{"Left", "Right"},
                      {"Right", "Left"},
                      {"left", "right"},
                      {"right", "left"}}) {
    const size_t at = n.find(a);
    if (at != std::string::npos) return n.substr(0, at) + b + n.substr(at + std::string(a).size());
  }
  if (n.size() >= 2 && (n[0] == 'L' || n[0] == 'R') &&
      (n[1] == '_' || std::isupper(static_cast<unsigned char>(n[1]))))
    return std::string(1, n[0] == 'L' ? 'R' : 'L') + n.substr(1);
  if (n.size() >= 2 && n[n.size() - 2] == '_' && (n.back() == 'L' || n.back() == 'R'))
    return n.substr(0, n.size() - 1) + (n.back() == 'L' ? "R" : "L");
  return "";
}

}  // namespace

std::vector<int> mirror_partners(const Skeleton& sk,
                                 const std::vector<std::pair<std::string, std::string>>& pairs) {
  std::vector<int> partner(sk.size());
  for (int j = 0; j < sk.size(); ++j) partner[j] = j;
  if (pairs.empty()) {
    for (int j = 0; j < sk.size(); ++j) {
      const int other = sk.find(swapped_name(sk.joints[j].name));
      if (other >= 0) partner[j] = other;
    }
  } else {
    for (const auto& [a, b] : pairs) {
      const int ja = sk.find(a), jb = sk.find(b);
      check(ja >= 0, "mirror pair: no joint named '" + a + "'");
      check(jb >= 0, "mirror pair: no joint named '" + b + "'");
      partner[ja] = jb;
      partner[jb] = ja;
    }
  }
  for (int j = 0; j < sk.size(); ++j)
    check(partner[partner[j]] == j,
          "mirror pairs: joint '" + sk.joints[j].name + "' is paired inconsistently");
  return partner;
}

Motion mirror(const Motion& in, const std::vector<int>& partner) {
  const int J = in.skeleton.size();
  check(static_cast<int>(partner.size()) == J, "mirror: partner list does not match the skeleton");
  Motion out = in;
  for (int f = 0; f < in.frames; ++f) {
    const Pose src = local_pose(in, f);
    Pose dst;
    dst.resize(J);
    for (int j = 0; j < J; ++j) {
      const int p = partner[j];
      // Reflection M = diag(-1, 1, 1): M R M for rotations is (w, x, -y, -z) on quaternions.
      const glm::dquat& q = src.rotation[p];
      dst.rotation[j] = glm::dquat(q.w, q.x, -q.y, -q.z);
      dst.position[j] = src.position[p] * glm::dvec3(-1, 1, 1);
    }
    set_local_pose(out, f, dst);
  }
  return out;
}

}  // namespace casg::motion
