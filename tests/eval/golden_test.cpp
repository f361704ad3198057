// casg eval's metrics on the bundled ZEGGS take against tests/data/eval, written by
// tools/eval_reference.py from the reference code itself (PantoMatrix's BeatAlign, GAHR and
// frechet_distance, Bailando's kinetic features and FID, scipy's argrelextrema and sqrtm).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "eval/beat_align.hpp"
#include "eval/controls.hpp"
#include "eval/evaluate.hpp"
#include "eval/frechet.hpp"
#include "eval/joints.hpp"
#include "eval/kinetic.hpp"
#include "io/atomic_file.hpp"
#include "io/audio.hpp"
#include "io/npy.hpp"
#include "tests/eval/eval_test_util.hpp"

using namespace casg::eval;
using nlohmann::json;

namespace {

const std::string kDir = std::string(CASG_TEST_DATA) + "/eval/";

const json& golden() {
  static const json g = json::parse(casg::io::read_file(kDir + "zeggs_golden.json"));
  return g;
}

struct Take {
  std::vector<float> audio;
  casg::motion::Motion motion;
  Track track;
  std::vector<int> joints;
};

const Take& take() {
  static const Take t = [] {
    Take t;
    t.audio = casg::io::load_audio(casg::test::zeggs("wav")).samples;
    t.motion = casg::motion::read_bvh(casg::test::zeggs("bvh"));
    t.track = track_of(t.motion);
    t.joints = find_joints(t.motion.skeleton, {}, "zeggs");
    return t;
  }();
  return t;
}

// The evaluation of the take with itself as the motion under test and no reference.
const json& report() {
  static const json r = [] {
    ClipInput clip;
    clip.audio_path = casg::test::zeggs("wav");
    clip.motion_path = casg::test::zeggs("bvh");
    clip.audio = take().audio;
    clip.motion = take().motion;
    check_clip(clip, "");
    return evaluate_clip(clip, {}).report;
  }();
  return r;
}

Eigen::MatrixXd load(const std::string& name) {
  const casg::io::NpyArray a = casg::io::read_npy(kDir + name);
  Eigen::MatrixXd m(a.shape[0], a.shape[1]);
  for (Eigen::Index i = 0; i < m.size(); ++i) m(i / m.cols(), i % m.cols()) = a.data[size_t(i)];
  return m;
}

}  // namespace

TEST(Golden, ForwardKinematicsAgree) {
  const json& c = golden()["positions_check"];
  const int j = take().motion.skeleton.find(c["joint"].get<std::string>());
  const glm::dvec3 p = take().track.at(c["frame"].get<int>(), j);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(p[k], c["xyz_cm"][k].get<double>(), 1e-6);
}

TEST(Golden, EmageOnsetsBeatsAndScore) {
  const json& g = golden()["emage"];
  const Take& t = take();
  const std::vector<double> onsets = emage_onsets(t.audio, t.motion.frames, t.motion.fps());
  const auto want_onsets = g["onset_times"].get<std::vector<double>>();
  ASSERT_EQ(onsets.size(), want_onsets.size());
  for (size_t i = 0; i < onsets.size(); ++i) EXPECT_NEAR(onsets[i], want_onsets[i], 1e-12) << i;
  const std::vector<double> mmae = mean_joint_speeds(t.track, t.joints);
  for (size_t k = 0; k < mmae.size(); ++k)  // cm/s here, m/s in the golden
    EXPECT_NEAR(mmae[k] / 100, g["mmae"][k].get<double>(), 1e-9 * mmae[k]);
  for (bool corrected : {false, true}) {
    EmageOptions o;
    o.corrected = corrected;
    const EmageScore s = emage_beat_align(t.track, t.joints, mmae, onsets, o);
    const json& beats = g[corrected ? "beats_corrected" : "beats"];
    for (size_t k = 0; k < t.joints.size(); ++k)
      EXPECT_EQ(s.beats[k], beats[g["joints"][k].get<std::string>()].get<std::vector<int>>()) << k;
    EXPECT_NEAR(s.score, g[corrected ? "score_corrected" : "score"].get<double>(), 1e-12);
  }
}

TEST(Golden, EmageControlsThroughEvaluate) {
  const json& g = golden()["emage"];
  const json& r = report()["beat_align"]["emage"]["generated"];
  EXPECT_NEAR(r["score"].get<double>(), g["score"].get<double>(), 1e-12);
  for (const auto& [delay, score] : g["delayed"].items())
    EXPECT_NEAR(r["delayed"][delay].get<double>(), score.get<double>(), 1e-12) << delay;
  EXPECT_NEAR(r["reversed"].get<double>(), g["reversed"].get<double>(), 1e-12);
  EXPECT_EQ(r["motionless"].get<double>(), 0.0);
  EXPECT_NEAR(report()["beat_align"]["emage_corrected"]["generated"]["score"].get<double>(),
              g["score_corrected"].get<double>(), 1e-12);
}

TEST(Golden, Beat2022OnsetsMinimaAndScore) {
  const json& g = golden()["beat2022"];
  const Take& t = take();
  const Beat2022Audio a = beat2022_onsets(t.audio);
  EXPECT_EQ(a.onset_raw, g["onset_raw"].get<std::vector<int>>());
  EXPECT_EQ(a.onset_bt, g["onset_bt_rms"].get<std::vector<int>>());
  const Beat2022Score s = beat2022_beat_align(t.motion, a.times);
  EXPECT_EQ(s.minima, g["pose_minima"].get<std::vector<int>>());
  EXPECT_EQ(channel_joint(t.motion.skeleton, 36), g["slot_joint"].get<std::string>());
  const json& r = report()["beat_align"]["beat2022"]["generated"];
  EXPECT_NEAR(r["score"].get<double>(), g["score"].get<double>(), 1e-12);
  for (const auto& [delay, score] : g["delayed"].items())
    EXPECT_NEAR(r["delayed"][delay].get<double>(), score.get<double>(), 1e-12) << delay;
  EXPECT_NEAR(r["reversed"].get<double>(), g["reversed"].get<double>(), 1e-12);
}

TEST(Golden, KineticFeaturesAndFidK) {
  const json& g = golden()["kinetic"];
  const Take& t = take();
  const Eigen::MatrixXd ref = kinetic_windows(t.track, t.joints, g["window"], g["stride"], 0.01);
  ASSERT_EQ(ref.rows(), g["windows"].get<int>());
  const auto first = g["features_first_window"].get<std::vector<double>>();
  // Bailando stores the features as float32.
  for (size_t c = 0; c < first.size(); ++c)
    EXPECT_NEAR(ref(0, Eigen::Index(c)), first[c], 1e-6 * std::abs(first[c]) + 1e-12) << c;
  const Eigen::MatrixXd gen0 = kinetic_windows(track_of(rolled(t.motion, g["shift_frames"])),
                                               t.joints, g["window"], g["stride"], 0.01);
  Eigen::MatrixXd r = ref, gen = gen0;
  normalize_by_reference(r, gen);
  EXPECT_NEAR(frechet_distance(gen, r), g["fid_k_delayed60"].get<double>(),
              1e-4 * g["fid_k_delayed60"].get<double>());
  EXPECT_NEAR(mean_pairwise_distance(r), g["div_k_reference"].get<double>(),
              1e-5 * g["div_k_reference"].get<double>());
  EXPECT_NEAR(mean_pairwise_distance(gen), g["div_k_delayed60"].get<double>(),
              1e-5 * g["div_k_delayed60"].get<double>());
}

TEST(Golden, FrechetMatchesScipySqrtm) {
  const json g = json::parse(casg::io::read_file(kDir + "frechet_golden.json"));
  for (const char* name : {"well", "rank"}) {
    const json& c = g["cases"][name];
    const double d = frechet_distance(load(c["a"]), load(c["b"]));
    EXPECT_NEAR(d, c["distance"].get<double>(), 1e-6 * c["distance"].get<double>()) << name;
  }
  const json& same = g["cases"]["same"];
  EXPECT_NEAR(frechet_distance(load(same["a"]), load(same["b"])), 0.0, 1e-9);
}

TEST(ZeggsControls, RecordedMotionBeatsItsDelayedCopies) {
  // The recording follows its own speech: its EMAGE score is above the mean of its delayed
  // copies, and a still clip scores 0 in both flavours.
  const json& r = report()["beat_align"];
  EXPECT_GT(r["emage"]["generated"]["margin"].get<double>(), 0.0);
  EXPECT_GT(r["emage_corrected"]["generated"]["margin"].get<double>(), 0.0);
  EXPECT_EQ(r["beat2022"]["generated"]["motionless"].get<double>(), 0.0);
}
