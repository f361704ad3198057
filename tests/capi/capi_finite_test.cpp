// The C API writes no NaN: caller frames holding one are refused by casg_frames_to_bvh and
// casg_write_bvh (they returned CASG_OK with "nan" in the text), naming the frame and channel.
#include "tests/capi/capi_fixture.hpp"

namespace casg::test {
namespace {

TEST(CApi, NonFiniteFramesAreRefusedAsBvh) {
  Ctx c(CASG_BACKEND_CPU);
  const size_t dims = size_t(c.dims());
  std::vector<float> frames(3 * dims, 0.0f);
  const auto pcm = test::sine_audio(1.0, 16000, 1);
  size_t n = 0;
  std::vector<float> real(200 * dims);
  ASSERT_EQ(casg_generate(c.c, pcm.data(), pcm.size(), nullptr, real.data(), 200, &n), CASG_OK)
      << casg_last_error();
  ASSERT_GE(n, 3u);
  std::copy_n(real.begin(), frames.size(), frames.begin());
  char* text = nullptr;
  ASSERT_EQ(casg_frames_to_bvh(c.c, frames.data(), 3, &text), CASG_OK) << casg_last_error();
  casg_free_buffer(text);
  frames[2 * dims + 4] = std::nanf("");
  std::string msg =
      message_of(CASG_ERROR_INVALID_ARGUMENT, casg_frames_to_bvh(c.c, frames.data(), 3, &text));
  EXPECT_EQ(msg, "casg_frames_to_bvh: frames: frame 2, channel 4 is nan");
  EXPECT_EQ(text, nullptr);
  const fs::path out = tiny().dir.path() / "nan.bvh";
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_write_bvh(c.c, frames.data(), 3, out.c_str()));
  EXPECT_EQ(msg, "casg_write_bvh: frames: frame 2, channel 4 is nan");
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace casg::test
