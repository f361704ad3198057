// Issue 31 at the C API: a failed stream stays failed, and the entry points refuse what a careless
// caller passes them (NaN or inf, sizes beyond the input limit or past size_t, NULL pointers,
// zero lengths) with a status and a message naming the argument, before reading any of it.
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>

#include "tests/capi/capi_fixture.hpp"

using namespace casg;
using namespace casg::test;

namespace {

// Every later call on a failed stream returns CASG_ERROR_STATE with the first failure's message.
void expect_failed(casg_stream* s, const std::string& cause) {
  const std::vector<float> pcm = test::sine_audio(1.0, 16000, 1);
  std::string msg = message_of(CASG_ERROR_STATE, casg_stream_push(s, pcm.data(), pcm.size()));
  EXPECT_NE(msg.find("casg_stream_push: the stream failed before"), std::string::npos) << msg;
  EXPECT_NE(msg.find(cause), std::string::npos) << msg;
  casg_stream* both[] = {s};
  const float* chunks[] = {pcm.data()};
  const size_t sizes[] = {pcm.size()};
  msg = message_of(CASG_ERROR_STATE, casg_stream_push_batch(both, chunks, sizes, 1));
  EXPECT_NE(msg.find(cause), std::string::npos) << msg;
  msg = message_of(CASG_ERROR_STATE, casg_stream_finish(s));
  EXPECT_NE(msg.find(cause), std::string::npos) << msg;
  size_t n = 7;
  msg = message_of(CASG_ERROR_STATE, casg_stream_pending(s, &n));
  EXPECT_NE(msg.find(cause), std::string::npos) << msg;
  std::vector<float> out(100 * 1000);
  msg = message_of(CASG_ERROR_STATE, casg_stream_pull(s, out.data(), 100, &n));
  EXPECT_NE(msg.find(cause), std::string::npos) << msg;
  EXPECT_EQ(n, 0u);
}

}  // namespace

// A finish refused for too little audio used to leave the stream open: a push after it returned
// CASG_OK, as if more audio could follow the end.
TEST(CApiHostile, AStreamWhoseFinishFailedStaysFailed) {
  for (casg_backend b : {CASG_BACKEND_CPU, CASG_BACKEND_VULKAN}) {
    Ctx c(b);
    casg_stream* s = nullptr;
    ASSERT_EQ(casg_stream_begin(c.c, nullptr, &s), CASG_OK) << casg_last_error();
    const std::vector<float> few(100, 0.1f);
    ASSERT_EQ(casg_stream_push(s, few.data(), few.size()), CASG_OK) << casg_last_error();
    const std::string msg = message_of(CASG_ERROR_BAD_AUDIO, casg_stream_finish(s));
    EXPECT_NE(msg.find("too short"), std::string::npos) << msg;
    expect_failed(s, "too short");
    casg_stream_free(s);
  }
}

// An argument refused at a push changes nothing: the stream goes on and its frames are those
// of the good pushes alone.
TEST(CApiHostile, NonFiniteSamplesAreRefusedAndTheStreamGoesOn) {
  Ctx c(CASG_BACKEND_CPU);
  const std::vector<float> pcm = test::sine_audio(1.0, 16000, 3);
  casg_stream* s = nullptr;
  ASSERT_EQ(casg_stream_begin(c.c, nullptr, &s), CASG_OK) << casg_last_error();
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    std::vector<float> chunk(pcm.begin(), pcm.begin() + 500);
    chunk[499] = bad;
    const std::string msg =
        message_of(CASG_ERROR_INVALID_ARGUMENT, casg_stream_push(s, chunk.data(), chunk.size()));
    EXPECT_NE(msg.find("samples[499]"), std::string::npos) << msg;
  }
  ASSERT_EQ(casg_stream_push(s, pcm.data(), pcm.size()), CASG_OK) << casg_last_error();
  ASSERT_EQ(casg_stream_finish(s), CASG_OK) << casg_last_error();
  size_t n = 0;
  ASSERT_EQ(casg_stream_pending(s, &n), CASG_OK);
  std::vector<float> streamed(n * size_t(c.dims()));
  size_t got = 0;
  ASSERT_EQ(casg_stream_pull(s, streamed.data(), n, &got), CASG_OK);
  EXPECT_EQ(got, n);
  casg_stream_free(s);
  const std::vector<float> whole = c_generate(c.c, pcm, nullptr);
  ASSERT_EQ(whole.size(), streamed.size());
  for (size_t i = 0; i < whole.size(); ++i)
    ASSERT_NEAR(streamed[i], whole[i], 1e-4f * (1.0f + std::fabs(whole[i]))) << i;

  std::vector<float> nan_pcm = pcm;
  nan_pcm[17] = std::numeric_limits<float>::infinity();
  std::vector<float> out(1000 * size_t(c.dims()));
  const std::string msg =
      message_of(CASG_ERROR_INVALID_ARGUMENT,
                 casg_generate(c.c, nan_pcm.data(), nan_pcm.size(), nullptr, out.data(), 1000, &n));
  EXPECT_NE(msg.find("samples[17] is not finite"), std::string::npos) << msg;
  // Finite but absurd, as a float WAV's 1e30: load_audio's bound, not NaN frames with CASG_OK.
  nan_pcm[17] = 1e30f;
  const std::string huge =
      message_of(CASG_ERROR_INVALID_ARGUMENT,
                 casg_generate(c.c, nan_pcm.data(), nan_pcm.size(), nullptr, out.data(), 1000, &n));
  EXPECT_NE(huge.find("samples[17] is 1e+30, beyond +-1000"), std::string::npos) << huge;
}

// Frames handed back to be written as BVH are checked as samples are: a NaN or inf names its
// frame and column, where it used to become "nan" in the file.
TEST(CApiHostile, NonFiniteFramesAreRefused) {
  Ctx c(CASG_BACKEND_CPU);
  const size_t D = size_t(c.dims());
  std::vector<float> frames = c_generate(c.c, test::sine_audio(1.0, 16000, 4), nullptr);
  const size_t n = frames.size() / D;
  ASSERT_GE(n, 3u);
  frames[2 * D + 5] = std::numeric_limits<float>::quiet_NaN();
  char* bvh = reinterpret_cast<char*>(1);
  std::string msg =
      message_of(CASG_ERROR_INVALID_ARGUMENT, casg_frames_to_bvh(c.c, frames.data(), n, &bvh));
  EXPECT_NE(msg.find("casg_frames_to_bvh: frames: frame 2, channel 5 is nan"), std::string::npos)
      << msg;
  EXPECT_EQ(bvh, nullptr);
  frames[2 * D + 5] = 0;
  frames[1 * D] = -std::numeric_limits<float>::infinity();
  const std::string out = (tiny().dir.path() / "nonfinite.bvh").string();
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_write_bvh(c.c, frames.data(), n, out.c_str()));
  EXPECT_NE(msg.find("casg_write_bvh: frames: frame 1, channel 0 is -inf"), std::string::npos)
      << msg;
  EXPECT_FALSE(fs::exists(out));
}

// Sizes no caller's buffer can hold (beyond the input limit, or whose bytes overflow size_t) are
// refused before a value is read: they used to be read until the process crashed.
TEST(CApiHostile, AbsurdSizesAreRefusedBeforeAnyRead) {
  Ctx c(CASG_BACKEND_CPU);
  const std::vector<float> pcm = test::sine_audio(1.0, 16000, 5);
  std::vector<float> out(10 * size_t(c.dims()));
  const size_t huge = std::numeric_limits<size_t>::max() / 2;  // x 4 bytes overflows size_t
  casg_stream* s = nullptr;
  ASSERT_EQ(casg_stream_begin(c.c, nullptr, &s), CASG_OK) << casg_last_error();
  std::string msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_stream_push(s, pcm.data(), huge));
  EXPECT_NE(msg.find("is more than the input limit"), std::string::npos) << msg;
  ASSERT_EQ(casg_stream_push(s, pcm.data(), pcm.size()), CASG_OK) << casg_last_error();
  casg_stream_free(s);
  size_t n = 0;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT,
                   casg_generate(c.c, pcm.data(), huge, nullptr, out.data(), huge, &n));
  EXPECT_NE(msg.find("casg_generate: samples"), std::string::npos) << msg;
  EXPECT_NE(msg.find("input limit"), std::string::npos) << msg;
  char* bvh = nullptr;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_frames_to_bvh(c.c, out.data(), huge, &bvh));
  EXPECT_NE(msg.find("casg_frames_to_bvh: frames"), std::string::npos) << msg;
  EXPECT_NE(msg.find("input limit"), std::string::npos) << msg;
  casg_batch_item item{pcm.data(), huge, nullptr, out.data(), huge, 0};
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_generate_batch(c.c, &item, 1, nullptr));
  EXPECT_NE(msg.find("items[0].samples"), std::string::npos) << msg;
}

// NULL pointers with a non-zero length, and zero lengths where nothing can be made of them.
TEST(CApiHostile, NullPointersAndZeroLengthsAreNamed) {
  Ctx c(CASG_BACKEND_CPU);
  const std::vector<float> pcm = test::sine_audio(1.0, 16000, 6);
  std::vector<float> out(100 * size_t(c.dims()));
  size_t n = 0;
  std::string msg = message_of(CASG_ERROR_INVALID_ARGUMENT,
                               casg_generate(c.c, nullptr, 16000, nullptr, out.data(), 100, &n));
  EXPECT_NE(msg.find("casg_generate: samples is NULL"), std::string::npos) << msg;
  msg = message_of(CASG_ERROR_BAD_AUDIO,
                   casg_generate(c.c, pcm.data(), 0, nullptr, out.data(), 100, &n));
  EXPECT_NE(msg.find("empty"), std::string::npos) << msg;
  char* bvh = nullptr;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_frames_to_bvh(c.c, out.data(), 0, &bvh));
  EXPECT_NE(msg.find("casg_frames_to_bvh: n_frames is 0"), std::string::npos) << msg;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_frames_to_bvh(c.c, nullptr, 3, &bvh));
  EXPECT_NE(msg.find("casg_frames_to_bvh: frames is NULL"), std::string::npos) << msg;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_frames_to_bvh(nullptr, out.data(), 3, &bvh));
  EXPECT_NE(msg.find("ctx is NULL"), std::string::npos) << msg;

  casg_stream* s = nullptr;
  ASSERT_EQ(casg_stream_begin(c.c, nullptr, &s), CASG_OK) << casg_last_error();
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_stream_push(s, nullptr, 5));
  EXPECT_NE(msg.find("casg_stream_push: samples is NULL"), std::string::npos) << msg;
  EXPECT_EQ(casg_stream_push(s, nullptr, 0), CASG_OK) << casg_last_error();  // documented
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_stream_pull(s, nullptr, 5, &n));
  EXPECT_NE(msg.find("frames is NULL"), std::string::npos) << msg;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_stream_pending(s, nullptr));
  EXPECT_NE(msg.find("n_frames is NULL"), std::string::npos) << msg;
  // None of these failed the stream: it still takes audio and finishes.
  ASSERT_EQ(casg_stream_push(s, pcm.data(), pcm.size()), CASG_OK) << casg_last_error();
  ASSERT_EQ(casg_stream_finish(s), CASG_OK) << casg_last_error();
  casg_stream_free(s);
  msg =
      message_of(CASG_ERROR_INVALID_ARGUMENT, casg_stream_push_batch(nullptr, nullptr, nullptr, 0));
  EXPECT_NE(msg.find("n_streams is 0"), std::string::npos) << msg;
}
