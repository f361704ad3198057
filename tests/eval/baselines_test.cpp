// The reference-delayed baseline's shift: circular, reduced in double so no delay overflows it.
#include "eval/baselines.hpp"

#include <gtest/gtest.h>

#include <string>

#include "core/error.hpp"

namespace casg::eval {
namespace {

const std::string kSample = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.bvh";

motion::Motion short_reference(int frames) {
  motion::Motion m = motion::read_bvh(kSample);
  m.frames = frames;
  m.values.resize(size_t(frames) * size_t(m.skeleton.channel_count));
  return m;
}

TEST(Baselines, DelayIsCircularForAnyFiniteDelay) {
  const motion::Motion ref = short_reference(7);
  const double frame = ref.frame_time;
  const motion::Motion one = make_baseline("reference-delayed", ref, frame, 4, 1);
  EXPECT_EQ(one.values.size(), ref.values.size());
  EXPECT_EQ(std::vector<double>(one.row(1), one.row(2)),
            std::vector<double>(ref.row(0), ref.row(1)));
  // Seven frames more is the same roll; a delay of about 1e300 s is some roll, not an overflow.
  EXPECT_EQ(make_baseline("reference-delayed", ref, 8 * frame, 4, 1).values, one.values);
  EXPECT_EQ(make_baseline("reference-delayed", ref, 1e300, 4, 1).values.size(), ref.values.size());
}

TEST(Baselines, ADelayBeyondADoubleOfFramesIsRefused) {
  const motion::Motion ref = short_reference(7);
  try {
    make_baseline("reference-delayed", ref, 1e308, 4, 1);  // 1e308 s x 30 fps overflows
    ADD_FAILURE() << "scored";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "--delay 1e+308: more frames than a double holds");
  }
}

}  // namespace
}  // namespace casg::eval
