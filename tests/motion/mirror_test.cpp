// Mirroring: partners by name, a symmetric hand-made skeleton mirrors exactly, twice = identity.
#include <gtest/gtest.h>

#include <filesystem>

#include "motion/kinematics.hpp"
#include "motion/mirror.hpp"

using namespace casg::motion;

namespace {
const std::string kSample = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.bvh";
const char* kBody =
    "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation "
    "Xrotation Yrotation\n"
    "JOINT LeftArm\n{\nOFFSET 10 20 0\nCHANNELS 3 Zrotation Yrotation Xrotation\nEnd "
    "Site\n{\nOFFSET 10 0 0\n}\n}\n"
    "JOINT RightArm\n{\nOFFSET -10 20 0\nCHANNELS 3 Zrotation Yrotation Xrotation\nEnd "
    "Site\n{\nOFFSET -10 0 0\n}\n}\n"
    "JOINT Head\n{\nOFFSET 0 30 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n}\n}\n"
    "MOTION\nFrames: 2\nFrame Time: 0.1\n"
    "5 90 -3 10 20 30 40 -50 60 -70 80 -15 1 2 3\n"
    "0 0 0 0 0 0 90 0 0 0 0 0 0 0 0\n";
}  // namespace

TEST(MotionMirror, PartnersByName) {
  const Motion m = parse_bvh(kBody, "body.bvh");
  const auto p = mirror_partners(m.skeleton);
  EXPECT_EQ(p, (std::vector<int>{0, 2, 1, 3}));
  EXPECT_EQ(mirror_partners(m.skeleton, {{"LeftArm", "Head"}})[1], 3);
  EXPECT_THROW(mirror_partners(m.skeleton, {{"LeftArm", "Nope"}}), std::exception);
}

TEST(MotionMirror, SymmetricSkeletonMirrorsWorldPositions) {
  const Motion m = parse_bvh(kBody, "body.bvh");
  const Motion mm = mirror(m);
  const auto a = world_positions(m), b = world_positions(mm);
  const int partner[] = {0, 2, 1, 3};
  for (int f = 0; f < m.frames; ++f)
    for (int j = 0; j < 4; ++j) {
      const glm::dvec3 want = a[f * 4 + partner[j]] * glm::dvec3(-1, 1, 1);
      EXPECT_NEAR(glm::length(b[f * 4 + j] - want), 0.0, 1e-9) << f << " " << j;
    }
}

TEST(MotionMirror, TwiceIsIdentityOnTheSample) {
  if (!std::filesystem::exists(kSample)) FAIL() << "sample not found";
  const Motion m = read_bvh(kSample);
  const Motion twice = mirror(mirror(m));
  const auto a = world_positions(m), b = world_positions(twice);
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, glm::length(a[i] - b[i]));
  EXPECT_LT(worst, 1e-6);
  // Every local rotation too (Euler values may differ by whole turns or be the other Euler
  // set of the same rotation, which BVH cannot tell apart).
  double worst_dot = 1;
  for (int f = 0; f < m.frames; ++f) {
    const Pose pa = local_pose(m, f), pb = local_pose(twice, f);
    for (int j = 0; j < m.skeleton.size(); ++j)
      worst_dot = std::min(worst_dot, std::abs(glm::dot(pa.rotation[j], pb.rotation[j])));
  }
  EXPECT_GT(worst_dot, 1 - 1e-12);
}
