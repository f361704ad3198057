// Forward kinematics on a hand-made skeleton with answers worked out by hand.
#include <gtest/gtest.h>

#include "motion/kinematics.hpp"

using namespace casg::motion;

namespace {
const char* kArm =
    "HIERARCHY\n"
    "ROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation "
    "Xrotation\n"
    "\tJOINT Upper\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Xrotation Yrotation Zrotation\n"
    "\t\tJOINT Lower\n\t\t{\n\t\t\tOFFSET 5 0 0\n\t\t\tCHANNELS 3 Yrotation Xrotation Zrotation\n"
    "\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0 0 2\n\t\t\t}\n\t\t}\n\t}\n}\n"
    "MOTION\nFrames: 3\nFrame Time: 0.5\n"
    "0 0 0 0 0 0 0 0 0 0 0 0\n"
    "1 2 3 90 0 0 0 0 0 0 0 0\n"
    "0 0 0 0 0 0 0 0 90 90 0 0\n";

void expect_vec(const glm::dvec3& got, const glm::dvec3& want) {
  EXPECT_NEAR(got.x, want.x, 1e-12);
  EXPECT_NEAR(got.y, want.y, 1e-12);
  EXPECT_NEAR(got.z, want.z, 1e-12);
}
}  // namespace

TEST(MotionKinematics, HandMadeSkeleton) {
  const Motion m = parse_bvh(kArm, "arm.bvh");
  ASSERT_EQ(m.skeleton.size(), 3);
  EXPECT_EQ(m.skeleton.joints[1].rotation_order, EulerOrder::XYZ);
  EXPECT_EQ(m.skeleton.joints[2].rotation_order, EulerOrder::YXZ);
  const auto p = world_positions(m);
  // Rest pose: offsets add up.
  expect_vec(p[0], {0, 0, 0});
  expect_vec(p[1], {0, 10, 0});
  expect_vec(p[2], {5, 10, 0});
  // Root moved to (1,2,3) and turned 90 degrees about Z: +Y -> -X, +X -> +Y.
  expect_vec(p[3], {1, 2, 3});
  expect_vec(p[4], {1 - 10, 2, 3});
  expect_vec(p[5], {1 - 10, 2 + 5, 3});
  // Upper turned 90 about Z (its third channel): its child offset +X -> +Y.
  expect_vec(p[7], {0, 10, 0});
  expect_vec(p[8], {0, 15, 0});
}

TEST(MotionKinematics, SetLocalPoseRoundTripsAndUnwraps) {
  Motion m = parse_bvh(kArm, "arm.bvh");
  m.row(0)[3] = 170;  // Hips Z rotation at frame 0
  m.row(1)[3] = 190;  // the same as -170: written back it should stay near 170
  const Pose pose = local_pose(m, 1);
  set_local_pose(m, 1, pose);
  EXPECT_NEAR(m.row(1)[3], 190, 1e-9);
  EXPECT_NEAR(m.row(1)[0], 1, 1e-12);
}

// A motion cut in two and written chunk by chunk (a stream) gets the angles of the motion
// written at once: the second chunk, decoded on its own, starts in the principal range.
TEST(MotionKinematics, ContinueRotationsJoinsChunksAsOneMotion) {
  Motion whole = parse_bvh(kArm, "arm.bvh");
  for (int f = 0; f < 3; ++f) {
    whole.row(f)[3] = 100.0 + 130.0 * f;  // Hips Z: 100, 230, 360: unwrapped past 180
    whole.row(f)[6] = -150.0 - 100.0 * f;
  }
  Motion chunk = whole;  // frames 1-2 alone, as a fresh decode would write them
  chunk.frames = 2;
  chunk.values.assign(whole.values.begin() + whole.skeleton.channel_count, whole.values.end());
  chunk.row(0)[3] -= 360;
  chunk.row(1)[3] -= 360;
  chunk.row(0)[6] += 360;
  chunk.row(1)[6] += 720;  // within a chunk the rule is set_local_pose's: nearest the frame before
  chunk.row(1)[6] -= 360;
  continue_rotations(chunk, whole.row(0));
  for (int f = 0; f < 2; ++f)
    for (int c = 0; c < whole.skeleton.channel_count; ++c)
      EXPECT_NEAR(chunk.row(f)[c], whole.row(f + 1)[c], 1e-9) << f << " " << c;
  EXPECT_EQ(chunk.row(0)[0], whole.row(1)[0]);  // positions are not angles
}
