// BVH reading and writing: awkward-but-valid files, the malformed corpus, the real sample.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "core/error.hpp"
#include "motion/bvh.hpp"

using namespace casg::motion;

namespace {
const std::string kData = std::string(CASG_TEST_DATA) + "/bvh/";
const std::string kSample = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.bvh";

std::string error_of(const std::string& file) {
  try {
    read_bvh(kData + file);
  } catch (const casg::Error& e) {
    return e.what();
  }
  return "(no error)";
}
}  // namespace

TEST(MotionBvh, ReadsCrlfTabsExponentsAndAnyChannelOrder) {
  const Motion m = read_bvh(kData + "crlf_exponents.bvh");
  ASSERT_EQ(m.skeleton.size(), 2);
  EXPECT_EQ(m.skeleton.channel_count, 9);
  EXPECT_EQ(m.frames, 2);
  EXPECT_DOUBLE_EQ(m.frame_time, 8.3333333e-3);
  EXPECT_DOUBLE_EQ(m.skeleton.joints[0].offset.y, 15.0);
  EXPECT_DOUBLE_EQ(m.skeleton.joints[1].offset.z, -0.25);
  EXPECT_TRUE(m.skeleton.joints[1].has_end_site);
  EXPECT_EQ(m.skeleton.joints[0].rotation_order, EulerOrder::XZY);
  EXPECT_FALSE(m.skeleton.joints[0].has_position());
  const Joint& child = m.skeleton.joints[1];
  EXPECT_EQ(child.rotation_order, EulerOrder::YXZ);
  EXPECT_EQ(child.position_index[0], 4);  // Xposition is the child's second channel
  EXPECT_EQ(child.position_index[2], 8);
  EXPECT_DOUBLE_EQ(m.row(0)[0], 10.0);
  EXPECT_DOUBLE_EQ(m.row(0)[1], -25.0);
  EXPECT_DOUBLE_EQ(m.row(0)[2], 3.0);
  // Written and read back: same skeleton, channel order and values.
  const Motion back = parse_bvh(format_bvh(m), "back.bvh");
  EXPECT_EQ(back.skeleton.joints[1].channels, child.channels);
  EXPECT_EQ(back.values, m.values);
  EXPECT_DOUBLE_EQ(back.frame_time, m.frame_time);
}

TEST(MotionBvh, MalformedCorpusGivesFileAndLine) {
  struct Case {
    const char* file;
    int line;
    const char* says;
  };
  const Case cases[] = {
      {"unknown_channel.bvh", 9, "unknown channel name 'Wrotation'"},
      {"partial_rotation.bvh", 9, "all three rotation channels"},
      {"wrong_value_count.bvh", 20, "frame 1 has 8 values, the skeleton has 9 channels"},
      {"non_numeric.bvh", 20, "'abc' is not a number"},
      {"too_few_frames.bvh", 21, "file ends after 2 frames, 'Frames:' says 3"},
      {"too_many_frames.bvh", 20, "more frame rows than 'Frames: 1'"},
      {"zero_frame_time.bvh", 18, "Frame Time: must be positive"},
      {"negative_frame_time.bvh", 18, "Frame Time: must be positive"},
      {"missing_brace.bvh", 15, "unbalanced braces: joint 'Hips' opened at line 2"},
      {"extra_brace.bvh", 16, "unbalanced braces: '}' without a matching '{'"},
      // Hostile headers: refused before the recursion or the allocation they ask for.
      {"deep_nesting.bvh", 1026, "joint 'J255' is nested more than 256 levels deep"},
      {"huge_frames_header.bvh", 9, "'Frames: 100000000' of 3 channels cannot fit in the"},
  };
  for (const Case& c : cases) {
    const std::string msg = error_of(c.file);
    const std::string where = kData + c.file + ":" + std::to_string(c.line) + ": ";
    EXPECT_EQ(msg.rfind(where, 0), 0u) << c.file << " -> " << msg;
    EXPECT_NE(msg.find(c.says), std::string::npos) << c.file << " -> " << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
  }
  EXPECT_EQ(error_of("good.bvh"), "(no error)");
  EXPECT_THROW(read_bvh(kData + "no_such_file.bvh"), casg::Error);
}

TEST(MotionBvh, SampleRoundTripIsExact) {
  if (!std::filesystem::exists(kSample)) FAIL() << "sample not found: " << kSample;
  const Motion m = read_bvh(kSample);
  EXPECT_EQ(m.skeleton.size(), 75);
  EXPECT_EQ(m.skeleton.channel_count, 6 + 74 * 3);
  EXPECT_EQ(m.frames, 2065);
  EXPECT_NEAR(m.fps(), 30.0, 1e-9);
  EXPECT_EQ(m.skeleton.joints[0].name, "Hips");
  EXPECT_EQ(m.skeleton.joints[0].rotation_order, EulerOrder::ZYX);
  const Motion back = parse_bvh(format_bvh(m), "back.bvh");
  ASSERT_EQ(back.skeleton.size(), m.skeleton.size());
  for (int j = 0; j < m.skeleton.size(); ++j) {
    EXPECT_EQ(back.skeleton.joints[j].name, m.skeleton.joints[j].name);
    EXPECT_EQ(back.skeleton.joints[j].parent, m.skeleton.joints[j].parent);
    EXPECT_EQ(back.skeleton.joints[j].offset, m.skeleton.joints[j].offset);
    EXPECT_EQ(back.skeleton.joints[j].channels, m.skeleton.joints[j].channels);
    EXPECT_EQ(back.skeleton.joints[j].has_end_site, m.skeleton.joints[j].has_end_site);
  }
  EXPECT_EQ(back.frame_time, m.frame_time);
  // Shortest round-trip printing gives back the very same doubles, including the values the
  // file prints with 16 digits.
  EXPECT_EQ(back.values, m.values);
  // Fixed 6 decimals: within half a unit of the sixth decimal.
  const Motion six = parse_bvh(format_bvh(m, 6), "six.bvh");
  double worst = 0;
  for (size_t i = 0; i < m.values.size(); ++i)
    worst = std::max(worst, std::abs(six.values[i] - m.values[i]));
  EXPECT_LE(worst, 5.0000001e-7);
}

// 10^4 + 1 sibling joints: refused, and fast (duplicate names are found by hash, not by a scan).
TEST(MotionBvh, TooManyJointsIsRefused) {
  std::string text = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 0\n";
  for (int i = 0; i < 10000; ++i)
    text += "JOINT J" + std::to_string(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 0\n}\n";
  const std::string tail = "}\nMOTION\nFrames: 0\nFrame Time: 0.0333333\n";
  try {
    parse_bvh(text + tail, "siblings.bvh");
    ADD_FAILURE() << "accepted";
  } catch (const casg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("siblings.bvh:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("more than 10000 joints"), std::string::npos) << e.what();
  }
  // One fewer is a skeleton.
  text = text.substr(0, text.rfind("JOINT J9999"));
  EXPECT_EQ(parse_bvh(text + tail, "siblings.bvh").skeleton.size(), 10000);
}

// --decimals 500 wrote past a 400-byte buffer (NULs in the file), 2147483647 overflowed
// decimals + 6: beyond kMaxBvhDecimals the writer refuses; up to it every number fits, DBL_MAX
// included. NaN or inf is never written: the frame, channel and joint are named.
TEST(MotionBvh, WriterRefusesWhatItCannotWriteBack) {
  Motion m = read_bvh(kSample);
  m.frames = 3;
  m.values.resize(size_t(3) * size_t(m.skeleton.channel_count));
  auto error_of = [&](int decimals) {
    try {
      format_bvh(m, decimals);
    } catch (const casg::Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  for (int d : {kMaxBvhDecimals + 1, 500, 1000, 2147483647})
    EXPECT_EQ(error_of(d), "decimals " + std::to_string(d) + ": a BVH is written with 0 to 17 " +
                               "decimals (or every digit, exactly)");
  m.values[0] = -1.7976931348623157e308;  // the longest fixed-point number there is
  const std::string text = format_bvh(m, kMaxBvhDecimals);
  EXPECT_EQ(text.find('\0'), std::string::npos);
  EXPECT_EQ(parse_bvh(text, "x").values[0], m.values[0]);
  m.values[size_t(2) * size_t(m.skeleton.channel_count) + 5] = std::nan("");
  const Joint& root = m.skeleton.joints[0];  // ZEGGS: 3 positions and 3 rotations
  ASSERT_EQ(root.channels.size(), 6u);
  const std::string msg = error_of(6);
  EXPECT_EQ(msg,
            "frame 2, channel 5 (" + root.name + " " + channel_name(root.channels[5]) + ") is nan");
  const auto out = std::filesystem::temp_directory_path() / "casg_nan_writer.bvh";
  try {
    write_bvh(out, m, 6);
    ADD_FAILURE() << "written";
  } catch (const casg::Error& e) {
    EXPECT_EQ(std::string(e.what()), out.string() + ": " + msg);
  }
  EXPECT_FALSE(std::filesystem::exists(out));
}
