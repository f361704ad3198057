// BeatAlign's pieces on cases whose answer is known by construction.
#include <gtest/gtest.h>

#include <cmath>

#include "audio/onsets.hpp"
#include "core/error.hpp"
#include "eval/beat_align.hpp"
#include "eval/controls.hpp"
#include "tests/eval/eval_test_util.hpp"

using namespace casg::eval;

namespace {

// A track whose every joint's EMAGE speed is a - b cos(2 pi (t - c) / period), with its minima
// exactly on frames c + k period: x(t) = a t - b' sin(w (t - c)) makes the central difference
// (x(t+1) - x(t-1)) / 2 = a - b' sin(w) cos(w (t - c)).
Track periodic_track(int frames, int joints, int period, int phase) {
  Track t;
  t.fps = 30;
  t.frames = frames;
  t.joints = joints;
  const double w = 2 * M_PI / period, b = 0.5 / std::sin(w);
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < joints; ++j)
      t.xyz.push_back({(1.0 * f - b * std::sin(w * (f - phase))) / 30.0, 0, 0});
  return t;
}

}  // namespace

TEST(Gahr, EachOnsetScoresItsNearestBeat) {
  EXPECT_DOUBLE_EQ(gahr({1, 2, 3}, {1, 2, 3}, 0.3), 1.0);
  EXPECT_NEAR(gahr({0}, {1}, 0.3), std::exp(-1 / 0.18), 1e-15);
  // Mean over the onsets, not the beats: one onset on a beat, one 0.3 s from it.
  EXPECT_NEAR(gahr({5, 7, 9, 11}, {5, 5.3}, 0.3), (1 + std::exp(-0.5)) / 2, 1e-12);
  EXPECT_EQ(gahr({}, {1, 2}, 0.3), 0.0);
  EXPECT_THROW(gahr({1}, {}, 0.3), casg::Error);
}

TEST(RelativeMinima, MatchesArgrelextremaClip) {
  // Strict: a plateau is no minimum; the ends never qualify (mode 'clip' compares them with
  // themselves).
  EXPECT_EQ(relative_minima({0, 1, 0, 1, 1, 0.5, 0.5, 1, 0}, 1), (std::vector<int>{2}));
  EXPECT_EQ(relative_minima({3, 2, 1, 2, 3, 2.5, 2, 2.5, 3}, 2), (std::vector<int>{2, 6}));
  // Order 2 near the edge: index 1 is compared with x[0] twice (clipped).
  EXPECT_EQ(relative_minima({2, 1, 3, 4}, 2), (std::vector<int>{1}));
  EXPECT_TRUE(relative_minima({1}, 7).empty());
  EXPECT_TRUE(relative_minima({}, 7).empty());
}

TEST(EmageBeatAlign, BeatsOnOnsetsScoreOneAndOneSecondAwayScoresExp) {
  const int frames = 600, period = 120, phase = 5;
  const Track t = periodic_track(frames, 3, period, phase);
  const std::vector<int> joints{0, 1, 2};
  const std::vector<double> mean = mean_joint_speeds(t, joints);
  std::vector<double> on_beats, late;
  for (int f = phase; f < frames; f += period)
    if (f > 60 && f < frames - 60) {
      on_beats.push_back((f - 60) / 30.0);  // slice-relative, as EMAGE's times are
      late.push_back((f - 60) / 30.0 + 1.0);
    }
  const EmageScore s = emage_beat_align(t, joints, mean, on_beats);
  EXPECT_NEAR(s.score, 1.0, 1e-12);
  for (const auto& b : s.beats) EXPECT_EQ(b.size(), on_beats.size());
  EXPECT_NEAR(emage_beat_align(t, joints, mean, late).score, std::exp(-1 / 0.18), 1e-12);
}

TEST(EmageBeatAlign, TheMaskIsReadSixtyFramesEarlyAsWritten) {
  // Speed minima at 100 + 120k; the mask is read at the slice-relative frame, i.e. at frame
  // 100 + 120k - 60, a speed maximum (1.5 against a mean of 1) in the as-written flavour; the
  // corrected flavour reads the beat itself (0.5). A threshold of 0.6 separates them.
  const Track t = periodic_track(600, 1, 120, 100);
  EmageOptions o;
  o.threshold = 0.6;  // above the minima (0.5), below the maxima (1.5)
  std::vector<double> onsets{(100 - 60) / 30.0};
  const EmageScore as_written = emage_beat_align(t, {0}, {1.0}, onsets, o);
  o.corrected = true;
  const EmageScore corrected = emage_beat_align(t, {0}, {1.0}, onsets, o);
  EXPECT_FALSE(as_written.beats[0].empty());
  EXPECT_TRUE(corrected.beats[0].empty());
}

TEST(EmageBeatAlign, StillMotionScoresZeroAndShortMotionIsRefused) {
  Track still = periodic_track(300, 1, 60, 0);
  for (auto& p : still.xyz) p = {0, 0, 0};
  EXPECT_EQ(emage_beat_align(still, {0}, {1.0}, {1.0, 2.0}).score, 0.0);
  EXPECT_EQ(emage_beat_align(still, {0}, {0.0}, {1.0}).score,
            0.0);  // zero mean speed: no beats, no NaN
  Track shorter = periodic_track(120, 1, 60, 0);
  EXPECT_THROW(emage_beat_align(shorter, {0}, {1.0}, {1.0}), casg::Error);
}

TEST(EmageOnsets, SliceFollowsTheProtocol) {
  // 10 s of audio, 9 s of motion: the slice is [2 s, min(9 s, 10 s - 2 s)) = 6 s.
  const std::vector<float> audio(160000, 0.0f);
  EXPECT_EQ(emage_audio_slice(audio, 270, 30).size(), size_t(6 * 16000));
  EXPECT_EQ(emage_audio_slice(audio, 300, 30).size(), size_t(6 * 16000));
  EXPECT_EQ(emage_audio_slice(std::vector<float>(200000), 300, 30).size(), size_t(8 * 16000));
  EXPECT_THROW(emage_audio_slice(std::vector<float>(60000), 300, 30), casg::Error);
  EXPECT_TRUE(emage_onsets(audio, 300, 30).empty());  // silence has no onsets
}

TEST(Beat2022, ReadsChannels36To38AtFifteenFps) {
  // 12 joints: J0 has 6 channels, J1.. 3 each from channel 6: channel 36 starts J11.
  std::vector<std::string> names;
  for (int i = 0; i < 12; ++i) names.push_back("J" + std::to_string(i));
  casg::motion::Motion m = casg::test::still_chain(names, 30 * 14);
  EXPECT_EQ(channel_joint(m.skeleton, 36), "J11");
  // Channel 36 steps by 1 degree on even frames (so 15 fps frames see a step every frame),
  // except around 15 fps frames 150 + 10k, where it slows: minima there.
  double angle = 0;
  for (int f = 0; f < m.frames; f += 2) {
    const int t15 = f / 2;
    const bool slow = t15 >= 150 && (t15 - 150) % 10 == 5;
    angle += slow ? 0.2 : 1.0;
    m.row(f)[36] = angle;
    if (f + 1 < m.frames) m.row(f + 1)[36] = angle + 7;  // odd frames are never read
  }
  std::vector<double> onsets{5 / 15.0, 15 / 15.0};
  const Beat2022Score s = beat2022_beat_align(m, onsets);
  ASSERT_FALSE(s.minima.empty());
  // vel[t] = x[t+1] - x[t]: the slow step into 15 fps frame 155 is vel[154], slice index 4.
  EXPECT_EQ(s.minima[0], 4);
  EXPECT_EQ(s.minima[1], 14);
  EXPECT_THROW(beat2022_beat_align(casg::test::still_chain(names, 30 * 9), onsets), casg::Error);
}

TEST(OnsetBacktrack, MovesEachOnsetToThePrecedingMinimum) {
  const std::vector<float> energy{3, 2, 1, 2, 3, 3, 2, 2, 3, 1};
  // Minima: frame 0, 2 and 7 (frame 6 is not: 2 < energy[7] = 2 fails).
  EXPECT_EQ(casg::audio::onset_backtrack({1, 4, 8, 9}, energy), (std::vector<int>{0, 2, 7, 7}));
}

TEST(Controls, FrameMapsRollReverseAndHoldStill) {
  casg::motion::Motion m = casg::test::still_chain({"A", "B"}, 5);
  for (int f = 0; f < 5; ++f) m.row(f)[0] = f;
  EXPECT_EQ(rolled(m, 2).row(0)[0], 3);  // np.roll: frame t shows t - k
  EXPECT_EQ(rolled(m, 2).row(2)[0], 0);
  EXPECT_EQ(rolled(m, -1).row(4)[0], 0);
  EXPECT_EQ(remap(m, reverse_map(5)).row(0)[0], 4);
  EXPECT_EQ(remap(m, still_map(5)).row(4)[0], 0);
  EXPECT_EQ(cut_frames(m, 1, 3).frames, 2);
  EXPECT_EQ(cut_frames(m, 1, 3).row(1)[0], 2);
  // The same map moves joint positions exactly as it moves the rows they come from.
  const Track t = remap(track_of(m), delay_map(5, 2));
  EXPECT_EQ(t.at(0, 0), track_of(rolled(m, 2)).at(0, 0));
  const std::vector<Control> c = controls(300, 30);
  ASSERT_EQ(c.size(), control_delays().size() + 2);
  EXPECT_EQ(c[0].map[15], 0);  // 0.5 s = 15 frames
  EXPECT_EQ(c.back().name, "motionless");
  const Margin g = alignment_margin(0.5, {0.2, 0.4});
  EXPECT_NEAR(g.mean_delayed, 0.3, 1e-15);
  EXPECT_NEAR(g.std_delayed, 0.1, 1e-15);
  EXPECT_NEAR(g.margin, 0.2, 1e-15);
}
