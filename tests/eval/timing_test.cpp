// The timing score (eval/timing.hpp): the recording against itself, a time-shifted copy, an
// unrelated stretch of motion, a reference at another frame rate, controls that are constant,
// and input too short for it; then through evaluate_clip, as `casg eval` reports it.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "eval/evaluate.hpp"
#include "eval/joints.hpp"
#include "eval/timing.hpp"
#include "tests/eval/eval_test_util.hpp"

using namespace casg::eval;
using casg::test::zeggs;

namespace {

const casg::motion::Motion& take() {
  static const casg::motion::Motion m = casg::motion::read_bvh(zeggs("bvh"));
  return m;
}

const std::vector<int>& upper_body() {
  static const std::vector<int> j = find_joints(take().skeleton, {}, "take");
  return j;
}

// The margin and delayed spread of `motion` against `reference`, as evaluate.cpp forms them.
struct Scored {
  double score, margin, spread;
};
Scored timing(const Track& motion, const Track& reference) {
  const TimingEnvelopes e = timing_envelopes(motion, upper_body(), reference, upper_body());
  std::vector<double> delayed;
  for (const Control& c : controls(int(e.reference.size()), e.fps))
    if (c.delay > 0) delayed.push_back(envelope_correlation(e, &c.map));
  const double s = envelope_correlation(e, nullptr);
  const Margin m = alignment_margin(s, delayed);
  EXPECT_TRUE(std::isfinite(s) && std::isfinite(m.margin) && std::isfinite(m.std_delayed));
  return {s, m.margin, m.std_delayed};
}

}  // namespace

TEST(Timing, RecordingAgainstItselfScoresOneLessItsDelayedMean) {
  const Track t = track_of(take());
  const Scored s = timing(t, t);
  EXPECT_NEAR(s.score, 1.0, 1e-12);
  // The take's speed is not periodic: its delayed copies correlate little.
  EXPECT_GT(s.margin, 0.7);
  EXPECT_LT(s.margin, 1.0);
  EXPECT_GT(s.spread, 0.0);
}

TEST(Timing, AShiftedCopyScoresAsTheDelayedControlAndAFewFramesCostLittle) {
  const Track t = track_of(take());
  const TimingEnvelopes self = timing_envelopes(t, upper_body(), t, upper_body());
  for (int k : {15, 60, 90}) {  // 0.5, 2, 3 s: the delays of the controls
    const Scored s = timing(track_of(rolled(take(), k)), t);
    // The rolled motion's envelope is the rolled envelope but for the jump at the seam.
    const FrameMap map = delay_map(int(self.reference.size()), k);
    EXPECT_NEAR(s.score, envelope_correlation(self, &map), 0.05) << k;
    EXPECT_LT(s.score, 0.5) << k;
  }
  // 67 ms late is still well timed: the envelope is smoothed over 0.2 s.
  EXPECT_GT(timing(track_of(rolled(take(), 2)), t).score, 0.75);
}

TEST(Timing, UnrelatedMotionScoresNearZero) {
  // The take's first 30 s against its last 30 s, as if they were one clip's motion and recording.
  const Track a = track_of(cut_frames(take(), 0, 900)),
              b = track_of(cut_frames(take(), 1100, 2000));
  for (const Scored& s : {timing(a, b), timing(b, a)}) {
    // 30 s of speech correlate by chance by about 0.1 (the delayed controls' spread says how
    // much): the margin lies within that chance, the recording's own is 0.8.
    EXPECT_LT(std::abs(s.score), 0.2);
    EXPECT_LT(std::abs(s.margin), 2 * s.spread + 0.05) << s.score << " " << s.spread;
  }
}

TEST(Timing, AReferenceAtTwiceTheFrameRateIsResampled) {
  // The same positions at 60 fps (each frame, then the midpoint to the next).
  const Track t = track_of(take());
  Track fast = t;
  fast.fps = 2 * t.fps;
  fast.frames = 2 * t.frames - 1;
  fast.xyz.resize(size_t(fast.frames) * size_t(t.joints));
  for (int f = 0; f < fast.frames; ++f)
    for (int j = 0; j < t.joints; ++j)
      fast.xyz[size_t(f * t.joints + j)] =
          f % 2 ? 0.5 * (t.at(f / 2, j) + t.at(f / 2 + 1, j)) : t.at(f / 2, j);
  const TimingEnvelopes e = timing_envelopes(t, upper_body(), fast, upper_body());
  EXPECT_EQ(int(e.reference.size()), t.frames - 1);  // the time both cover
  EXPECT_GT(envelope_correlation(e, nullptr), 0.98);
}

TEST(Timing, ConstantEnvelopesCorrelateZero) {
  TimingEnvelopes e;
  e.motion.assign(300, 2.5);
  e.reference.resize(300);
  for (size_t t = 0; t < 300; ++t) e.reference[t] = std::sin(0.1 * double(t));
  EXPECT_EQ(envelope_correlation(e, nullptr), 0.0);
  std::swap(e.motion, e.reference);
  EXPECT_EQ(envelope_correlation(e, nullptr), 0.0);
  const FrameMap still = still_map(300);  // the motionless control of a moving motion
  EXPECT_EQ(envelope_correlation(e, &still), 0.0);
}

TEST(Timing, TooShortInputFails) {
  const Track t = track_of(take());
  const Track short_one = track_of(cut_frames(take(), 0, 230));  // 7.7 s
  EXPECT_FALSE(long_enough_for_timing(230, 30));
  EXPECT_TRUE(long_enough_for_timing(240, 30));
  for (const auto& [m, r] : {std::pair{&short_one, &t}, std::pair{&t, &short_one}}) {
    try {
      timing_envelopes(*m, upper_body(), *r, upper_body());
      ADD_FAILURE() << "a 7.7 s input was scored";
    } catch (const casg::Error& e) {
      EXPECT_EQ(e.what(), timing_too_short());
    }
  }
  EXPECT_THROW(speed_envelope(t, {}), casg::Error);
}

TEST(Timing, EvaluateClipReportsItWithAReferenceAndSkipsShortClips) {
  const ClipInput clip = load_clip(zeggs("wav"), zeggs("bvh"), zeggs("bvh"), "10:30");
  const nlohmann::json r = evaluate_clip(clip, {}).report;
  const nlohmann::json& g = r["timing"]["generated"];
  EXPECT_NEAR(g["score"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(g["margin"].get<double>(), 1.0 - g["delayed_mean"].get<double>(), 1e-12);
  EXPECT_EQ(g["delayed"].size(), control_delays().size());
  EXPECT_GT(g["delayed_std"].get<double>(), 0.0);
  EXPECT_EQ(g["motionless"].get<double>(), 0.0);
  EXPECT_EQ(r["timing"]["reference"], g);
  const nlohmann::json short_clip =
      evaluate_clip(load_clip(zeggs("wav"), zeggs("bvh"), zeggs("bvh"), "10:16"), {}).report;
  EXPECT_EQ(short_clip["timing"]["skipped"], timing_too_short());
  // No reference, nothing to time against.
  EXPECT_FALSE(evaluate_clip(load_clip(zeggs("wav"), zeggs("bvh"), "", "10:30"), {})
                   .report.contains("timing"));
}
