// Feature layouts, root integration, and the real sample through features and back.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "core/error.hpp"
#include "motion/features.hpp"

using namespace casg::motion;

namespace {
const std::string kSample = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.bvh";

double max_world_error(const Motion& a, const Motion& b) {
  const auto pa = world_positions(a), pb = world_positions(b);
  EXPECT_EQ(pa.size(), pb.size());
  double worst = 0;
  for (size_t i = 0; i < pa.size() && i < pb.size(); ++i)
    worst = std::max(worst, glm::length(pa[i] - pb[i]));
  return worst;
}
}  // namespace

TEST(MotionFeatures, LayoutsTileTheVector) {
  for (auto layout : {FeatureLayout::encoder(75), FeatureLayout::prediction(75)}) {
    int next = 0;
    for (const FeatureGroup& g : layout.groups()) {
      EXPECT_EQ(g.offset, next) << g.name;
      next += g.size;
    }
    EXPECT_EQ(next, layout.dims);
  }
  EXPECT_EQ(FeatureLayout::encoder(75).dims, 1131);
  EXPECT_EQ(FeatureLayout::prediction(75).dims, 1140);
  EXPECT_EQ(FeatureLayout::encoder(75).rotations, 6 + 225);
  EXPECT_EQ(FeatureLayout::for_dims(1140, 75).kind, FeatureLayout::Kind::Prediction);
  EXPECT_THROW(FeatureLayout::for_dims(1000, 75), std::exception);
}

TEST(MotionFeatures, IntegrateRootInvertsTheEncoderVelocities) {
  RootState a;
  a.position = {3, 0, 4};
  a.rotation = glm::angleAxis(0.7, glm::dvec3(0, 1, 0));
  RootState b;
  b.position = {3.5, 0, 4.2};
  b.rotation = glm::angleAxis(0.75, glm::dvec3(0, 1, 0));
  const double dt = 1.0 / 30;
  const glm::dquat inv = glm::inverse(a.rotation);
  const RootState c =
      integrate_root(a, inv * (b.position - a.position) / dt, quat_log(inv * b.rotation) / dt, dt);
  EXPECT_NEAR(glm::length(c.position - b.position), 0, 1e-12);
  EXPECT_GT(std::abs(glm::dot(c.rotation, b.rotation)), 1 - 1e-14);
  // Velocity is in the previous root's space: forward (+Z local) at yaw 90 moves along +X.
  RootState d;
  d.rotation = glm::angleAxis(glm::radians(90.0), glm::dvec3(0, 1, 0));
  EXPECT_NEAR(integrate_root(d, {0, 0, 30}, {0, 0, 0}, dt).position.x, 1.0, 1e-12);
}

TEST(MotionFeatures, SampleRoundTripWithin0p05cm) {
  if (!std::filesystem::exists(kSample)) FAIL() << "sample not found";
  const Motion m = read_bvh(kSample);
  for (auto kind : {FeatureLayout::Kind::Encoder, FeatureLayout::Kind::Prediction}) {
    const FeatureClip clip = encode_features(m, {}, kind);
    ASSERT_EQ(clip.frames, 2065);
    EXPECT_EQ(clip.root_joint, "Spine2");
    // Root at frame 0 is Spine2 on the ground.
    EXPECT_EQ(clip.start.position.y, 0.0);
    const Motion back = decode_features(clip, m.skeleton);
    EXPECT_LT(max_world_error(m, back), 0.05) << clip.layout.name();
  }
  // Root from the Hips instead of Spine2 also round-trips.
  RootOptions hips;
  hips.root_joint = "Hips";
  const FeatureClip clip = encode_features(m, hips);
  EXPECT_LT(max_world_error(m, decode_features(clip, m.skeleton)), 0.05);
}

TEST(MotionFeatures, PredictionRootIsUsedWhenPresent) {
  if (!std::filesystem::exists(kSample)) FAIL() << "sample not found";
  Motion m = read_bvh(kSample);
  m.frames = 60;
  m.values.resize(60 * m.skeleton.channel_count);
  FeatureClip clip = encode_features(m, {}, FeatureLayout::Kind::Prediction);
  // Spoil the velocities: a decoder that used them would drift.
  for (int f = 0; f < clip.frames; ++f)
    clip.data[f * clip.layout.dims + clip.layout.root_velocity] += 100;
  EXPECT_LT(max_world_error(m, decode_features(clip.data.data(), clip.frames, clip.layout,
                                               m.skeleton, clip.frame_time)),
            0.05);
}

// A rotation's two axes zero or parallel span no rotation: decoding refuses it naming the frame
// and the joint (it used to decode into NaN channels). A position beyond float32 is refused by
// the encoder instead of written as inf.
TEST(MotionFeatures, DegenerateRotationsAndPositionsBeyondFloatAreRefused) {
  Motion m = read_bvh(kSample);
  m.frames = 5;
  m.values.resize(size_t(5) * size_t(m.skeleton.channel_count));
  const FeatureClip clip = encode_features(m, {}, FeatureLayout::Kind::Prediction);
  auto decode_error = [&](const FeatureClip& c) {
    try {
      decode_features(c.data.data(), c.frames, c.layout, m.skeleton, c.frame_time);
    } catch (const casg::Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  FeatureClip zero = clip;
  std::fill_n(zero.data.begin() + 3 * clip.layout.dims + clip.layout.rotation(2), 6, 0.0f);
  EXPECT_EQ(decode_error(zero), "frame 3, joint " + m.skeleton.joints[2].name +
                                    ": the rotation's two axes are zero, parallel or not finite");
  FeatureClip parallel = clip;
  std::fill_n(parallel.data.begin() + clip.layout.root_rotation, 6, 1e30f);
  EXPECT_EQ(decode_error(parallel),
            "frame 0, the root: the rotation's two axes are zero, parallel or not finite");
  EXPECT_EQ(decode_error(clip), "(no error)");

  m.values[size_t(2) * size_t(m.skeleton.channel_count)] = 1e308;  // root Xposition, frame 2
  try {
    encode_features(m);
    ADD_FAILURE() << "encoded";
  } catch (const casg::Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("features: frame ", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("inf"), std::string::npos) << e.what();
  }
}
