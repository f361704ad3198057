// glTF export, read back by Assimp's own glTF 2 importer (an independent reader of the file):
// the joint tree, and every joint's local rotation and translation at every frame, equal what
// the BVH gives through motion/kinematics (to float precision), for the real ZEGGS take and for
// a file with unusual channel orders.
#include <gtest/gtest.h>

#include <assimp/scene.h>
#include <assimp/Importer.hpp>

#include <filesystem>
#include <string>

#include "core/error.hpp"
#include "motion/bvh.hpp"
#include "motion/gltf.hpp"
#include "motion/kinematics.hpp"

using namespace casg::motion;

namespace {

const std::string kSample = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.bvh";

const aiNodeAnim* channel_of(const aiAnimation& anim, const std::string& name) {
  for (unsigned c = 0; c < anim.mNumChannels; ++c)
    if (name == anim.mChannels[c]->mNodeName.C_Str()) return anim.mChannels[c];
  return nullptr;
}

void expect_round_trip(const Motion& m, double metres_per_unit) {
  const std::string glb = format_glb(m, metres_per_unit);
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFileFromMemory(glb.data(), glb.size(), 0, "glb");
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  ASSERT_EQ(scene->mNumAnimations, 1u);
  const aiAnimation& anim = *scene->mAnimations[0];
  const double seconds_per_tick = 1.0 / (anim.mTicksPerSecond > 0 ? anim.mTicksPerSecond : 1.0);

  for (int j = 0; j < m.skeleton.size(); ++j) {
    const Joint& joint = m.skeleton.joints[size_t(j)];
    const aiNode* node = scene->mRootNode->FindNode(joint.name.c_str());
    ASSERT_NE(node, nullptr) << joint.name;
    if (joint.parent >= 0) {
      ASSERT_NE(node->mParent, nullptr);
      EXPECT_EQ(std::string(node->mParent->mName.C_Str()),
                m.skeleton.joints[size_t(joint.parent)].name);
    }
    if (joint.has_end_site) {
      EXPECT_NE(node->FindNode((joint.name + "_end").c_str()), nullptr) << joint.name;
    }
  }
  const float tol = 2e-6f;
  for (int f = 0; f < m.frames; ++f) {
    const Pose pose = local_pose(m, f);
    for (int j = 0; j < m.skeleton.size(); ++j) {
      const std::string& name = m.skeleton.joints[size_t(j)].name;
      const aiNodeAnim* ch = channel_of(anim, name);
      ASSERT_NE(ch, nullptr) << name;
      ASSERT_EQ(ch->mNumRotationKeys, unsigned(m.frames)) << name;
      ASSERT_EQ(ch->mNumPositionKeys, unsigned(m.frames)) << name;
      EXPECT_NEAR(ch->mRotationKeys[f].mTime * seconds_per_tick, f * m.frame_time, 1e-5)
          << name << " frame " << f;
      const aiQuaternion& got = ch->mRotationKeys[f].mValue;
      const glm::dquat& want = pose.rotation[size_t(j)];
      // q and -q are the same rotation.
      const double dot = got.w * want.w + got.x * want.x + got.y * want.y + got.z * want.z;
      EXPECT_NEAR(std::abs(dot), 1.0, tol) << name << " frame " << f;
      const aiVector3D& p = ch->mPositionKeys[f].mValue;
      const glm::dvec3 want_p = pose.position[size_t(j)] * metres_per_unit;
      const double scale = 1.0 + glm::length(want_p);
      EXPECT_NEAR(p.x, want_p.x, 1e-6 * scale) << name << " frame " << f;
      EXPECT_NEAR(p.y, want_p.y, 1e-6 * scale) << name << " frame " << f;
      EXPECT_NEAR(p.z, want_p.z, 1e-6 * scale) << name << " frame " << f;
    }
    if (::testing::Test::HasFailure()) return;
  }
}

}  // namespace

TEST(MotionGltf, TheZeggsTakeReadsBackJointForJointFrameForFrame) {
  Motion m = read_bvh(kSample);
  m.frames = std::min(m.frames, 300);  // ten seconds: every joint, every channel order the take has
  m.values.resize(size_t(m.frames) * size_t(m.skeleton.channel_count));
  expect_round_trip(m, 0.01);
}

TEST(MotionGltf, AnyChannelOrderAndPositionChannelsOnInnerJoints) {
  const Motion m = parse_bvh(
      "HIERARCHY\nROOT a\n{\n OFFSET 1 2 3\n CHANNELS 6 Xposition Yposition Zposition Xrotation "
      "Zrotation Yrotation\n"
      " JOINT b\n {\n  OFFSET 0 10 0\n  CHANNELS 6 Yrotation Xposition Xrotation Yposition "
      "Zposition Zrotation\n"
      "  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\n"
      "MOTION\nFrames: 3\nFrame Time: 0.04\n"
      "1 2 3 10 20 30 45 4 -60 5 6 170\n"
      "0 0 0 -90 89 1 0 0 0 0 0 0\n"
      "7 8 9 179 -179 90 -45 1 2 3 4 5\n",
      "orders.bvh");
  expect_round_trip(m, 1.0);
}

TEST(MotionGltf, EmptyMotionIsRefused) {
  Motion m = read_bvh(kSample);
  m.frames = 0;
  m.values.clear();
  EXPECT_THROW(format_glb(m, 0.01), casg::Error);
}
