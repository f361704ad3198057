// Frame-rate conversion: frame counts, exact source frames, 30 -> 60 -> 30 on the sample.
#include <gtest/gtest.h>

#include <filesystem>

#include "motion/kinematics.hpp"
#include "motion/resample.hpp"

using namespace casg::motion;

namespace {
const std::string kSample = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.bvh";

Motion ramp(int frames, double fps) {
  const std::string text =
      "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation "
      "Yrotation Xrotation\n"
      "JOINT Arm\n{\nOFFSET 10 0 0\nCHANNELS 3 Zrotation Yrotation "
      "Xrotation\n}\n}\nMOTION\nFrames: 0\nFrame Time: 1\n";
  Motion m = parse_bvh(text, "ramp.bvh");
  m.frames = frames;
  m.frame_time = 1.0 / fps;
  m.values.assign(size_t(frames) * m.skeleton.channel_count, 0.0);
  for (int f = 0; f < frames; ++f) {
    m.row(f)[0] = f * 2.0;   // x moves 2 a frame
    m.row(f)[6] = f * 10.0;  // Arm turns 10 degrees about Z a frame
  }
  return m;
}
}  // namespace

TEST(MotionResample, FrameCountsForCommonRates) {
  EXPECT_EQ(resample(ramp(121, 60), 30).frames, 61);   // 60 -> 30
  EXPECT_EQ(resample(ramp(241, 120), 30).frames, 61);  // 120 -> 30
  EXPECT_EQ(resample(ramp(31, 30), 20).frames, 21);    // 30 -> 20
  EXPECT_NEAR(resample(ramp(31, 30), 20).fps(), 20.0, 1e-12);
}

TEST(MotionResample, InterpolatesBetweenFrames) {
  const Motion m = resample(ramp(31, 30), 20);  // output frame 1 = source frame 1.5
  EXPECT_NEAR(m.row(1)[0], 3.0, 1e-12);         // linear position
  EXPECT_NEAR(m.row(1)[6], 15.0, 1e-9);         // slerp about one axis = linear angle
  EXPECT_NEAR(m.row(2)[6], 30.0, 1e-12);        // source frame 3 copied as it is
  // 60 -> 30 keeps every second frame untouched.
  const Motion src = ramp(121, 60), half = resample(src, 30);
  for (int f = 0; f < half.frames; ++f) EXPECT_EQ(half.row(f)[6], src.row(2 * f)[6]);
}

TEST(MotionResample, SampleThirtySixtyThirtyWithin0p05cm) {
  if (!std::filesystem::exists(kSample)) FAIL() << "sample not found";
  const Motion m = read_bvh(kSample);
  const Motion up = resample(m, 60);
  EXPECT_EQ(up.frames, 2 * 2065 - 1);
  const Motion back = resample(up, 30);
  ASSERT_EQ(back.frames, m.frames);
  const auto a = world_positions(m), b = world_positions(back);
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, glm::length(a[i] - b[i]));
  EXPECT_LT(worst, 0.05);
  // The in-between frames are halfway slerps: each local rotation is half the angle from both
  // neighbours (the short way round).
  const int J = m.skeleton.size();
  auto angle = [](const glm::dquat& p, const glm::dquat& q) {
    return 2 * std::acos(std::min(1.0, std::abs(glm::dot(p, q))));
  };
  for (int f = 1; f < up.frames; f += 2) {
    const Pose pa = local_pose(up, f - 1), mid = local_pose(up, f), pb = local_pose(up, f + 1);
    for (int j = 0; j < J; ++j) {
      const double whole = angle(pa.rotation[j], pb.rotation[j]);
      ASSERT_NEAR(angle(pa.rotation[j], mid.rotation[j]), whole / 2, 1e-6) << f << " " << j;
      ASSERT_NEAR(angle(mid.rotation[j], pb.rotation[j]), whole / 2, 1e-6) << f << " " << j;
    }
  }
}

// A header's rounded Frame Time is the same rate: 1064 frames written at 0.008333 s stay 1064
// at 120 fps (resampling by the 0.004 % difference would drop one), with the exact frame time.
TEST(MotionResample, RoundedFrameTimeIsTheSameRate) {
  Motion m = ramp(1064, 120);
  m.frame_time = 0.008333;
  const Motion same = at_rate(m, 120);
  EXPECT_EQ(same.frames, 1064);
  EXPECT_EQ(same.values, m.values);
  EXPECT_DOUBLE_EQ(same.frame_time, 1.0 / 120);
  EXPECT_EQ(resample(m, 120).frames, 1063);  // what a plain resample would do
  // Another rate is still resampled.
  EXPECT_EQ(at_rate(m, 60).frames, resample(m, 60).frames);
  EXPECT_LT(at_rate(m, 60).frames, 540);
}
