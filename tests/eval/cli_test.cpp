// casg eval through the binary: the table, the JSON and the plot on the ZEGGS take, the
// baselines, and one clear error for each kind of bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "eval/controls.hpp"
#include "io/atomic_file.hpp"
#include "io/npy.hpp"
#include "tests/cli_run.hpp"
#include "tests/eval/eval_test_util.hpp"

namespace fs = std::filesystem;
using casg::test::CliRun;
using casg::test::zeggs;

namespace {

class EvalCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(CASG_BINARY)) FAIL() << "casg binary not built: " << CASG_BINARY;
    dir_ = fs::temp_directory_path() / ("casg_eval_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // The take's frames [first, end) as a BVH in the test folder.
  std::string cut(int first, int end, const std::string& name) const {
    casg::motion::write_bvh(
        path(name), casg::eval::cut_frames(casg::motion::read_bvh(zeggs("bvh")), first, end));
    return path(name);
  }
  fs::path dir_;
};

nlohmann::json read_json(const std::string& p) {
  return nlohmann::json::parse(casg::io::read_file(p));
}

// Exactly one line of output, naming `file`, and a non-zero exit.
void expect_one_line_error(const CliRun& r, const std::string& file, const std::string& what) {
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_NE(r.output.find(file), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(what), std::string::npos) << r.output;
}

}  // namespace

TEST_F(EvalCli, TakeAgainstItselfTableJsonAndPlot) {
  const CliRun r = casg::test::run_casg("eval --audio " + zeggs("wav") + " --motion " +
                                        zeggs("bvh") + " --reference " + zeggs("bvh") + " --json " +
                                        path("r.json") + " --plot " + path("r.png"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("EMAGE 2024, generated"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("BEAT 2022, reference"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("here RightForeArm"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("Timing (speed envelope), generated    1.000"), std::string::npos)
      << r.output;
  const nlohmann::json j = read_json(path("r.json"));
  EXPECT_NEAR(j["timing"]["generated"]["score"].get<double>(), 1.0, 1e-12);
  EXPECT_GT(j["beat_align"]["emage"]["generated"]["margin"].get<double>(), 0.0);
  EXPECT_EQ(j["beat_align"]["emage"]["generated"]["score"],
            j["beat_align"]["emage"]["reference"]["score"]);
  EXPECT_NEAR(j["fid_k"]["value"].get<double>(), 0.0, 1e-6);
  EXPECT_GT(j["stats"]["reference"]["speed_cm_s"].get<double>(), 1.0);
  std::ifstream png(path("r.png"), std::ios::binary);
  char magic[4] = {};
  png.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
}

TEST_F(EvalCli, BaselinesAndSegment) {
  const std::string base = "eval --audio " + zeggs("wav") + " --reference " + zeggs("bvh");
  CliRun r = casg::test::run_casg(base + " --baseline mean-pose --json " + path("m.json"));
  ASSERT_EQ(r.status, 0) << r.output;
  nlohmann::json j = read_json(path("m.json"));
  EXPECT_EQ(j["beat_align"]["emage"]["generated"]["score"].get<double>(), 0.0);
  EXPECT_LT(j["stats"]["generated"]["speed_cm_s"].get<double>(), 1e-9);
  EXPECT_EQ(j["stats"]["generated"]["frozen_fraction"].get<double>(), 1.0);
  r = casg::test::run_casg(base +
                           " --baseline reference-delayed --delay 2 --segment 56.8:68.8 --json " +
                           path("d.json"));
  ASSERT_EQ(r.status, 0) << r.output;
  j = read_json(path("d.json"));
  EXPECT_EQ(j["frames"].get<int>(), 360);
  // 12 s delayed by 2 s: the timing score is the recording's own at 2 s, far below its 1.
  EXPECT_NEAR(j["timing"]["generated"]["score"].get<double>(),
              j["timing"]["reference"]["delayed"]["2"].get<double>(), 0.05);
  EXPECT_LT(j["timing"]["generated"]["margin"].get<double>(),
            j["timing"]["reference"]["margin"].get<double>() - 0.5);
  EXPECT_GT(j["fid_k"]["value"].get<double>(), 0.0);
  r = casg::test::run_casg(base + " --baseline random-clip --seed 3");
  EXPECT_EQ(r.status, 0) << r.output;
  expect_one_line_error(casg::test::run_casg(base + " --baseline nothing"), "nothing",
                        "expected mean-pose");
}

TEST_F(EvalCli, ListPrintsRowsAndTheMean) {
  {
    std::ofstream list(path("clips.txt"));
    list << "# audio motion reference\n"
         << zeggs("wav") << " " << zeggs("bvh") << " " << zeggs("bvh") << "\n"
         << zeggs("wav") << "  " << zeggs("bvh") << "\t" << zeggs("bvh") << "\n";
  }
  const CliRun r =
      casg::test::run_casg("eval --list " + path("clips.txt") + " --json " + path("l.json"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("mean of 2 clips"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("eval 2/2 clips, "), std::string::npos)
      << r.output;  // the reporter's last line
  const nlohmann::json j = read_json(path("l.json"));
  ASSERT_EQ(j["clips"].size(), 2u);
  EXPECT_NEAR(j["mean"]["beat_align"]["emage"]["generated"]["score"].get<double>(),
              j["clips"][0]["beat_align"]["emage"]["generated"]["score"].get<double>(), 1e-12);
  EXPECT_NE(r.output.find("timing"), std::string::npos) << r.output;
  EXPECT_NEAR(j["mean"]["timing"]["generated"]["margin"].get<double>(),
              j["clips"][0]["timing"]["generated"]["margin"].get<double>(), 1e-12);
  EXPECT_EQ(j["mean"]["fid_k"]["windows"][0].get<int>(),
            2 * j["clips"][0]["fid_k"]["windows"][0].get<int>());
}

TEST_F(EvalCli, BadInputGetsOneLineNamingTheFile) {
  // Audio and motion of different lengths.
  const std::string part = cut(0, 600, "part.bvh");
  expect_one_line_error(casg::test::run_casg("eval --audio " + zeggs("wav") + " --motion " + part),
                        "part.bvh", "lasts 20");
  // Fewer frames than EMAGE's masks (3.1 s of speech, 93 frames).
  const std::string speech = std::string(CASG_TEST_DATA) + "/audio/speech_16k.wav";
  const std::string tiny = cut(0, 93, "tiny.bvh");
  expect_one_line_error(casg::test::run_casg("eval --audio " + speech + " --motion " + tiny),
                        "tiny.bvh", "not more than the 120");
  // A skeleton without the named joints.
  expect_one_line_error(casg::test::run_casg("eval --audio " + zeggs("wav") + " --motion " +
                                             zeggs("bvh") + " --joints Head,Tail"),
                        "067_Speech_2_x_1_0.bvh", "no joint named 'Tail'");
  // NaN in a feature file.
  const float good[] = {1, 2, 3, 4, 5, 6}, bad[] = {1, 2, std::nanf(""), 4, 5, 6};
  casg::io::write_npy(path("a.npy"), {3, 2}, good);
  // As another tool could write it: write_npy itself refuses NaN.
  casg::io::write_file_atomic(
      path("nan.npy"),
      casg::io::npy_bytes({3, 2}, "<f4", 4, {reinterpret_cast<const char*>(bad), sizeof bad}));
  expect_one_line_error(
      casg::test::run_casg("eval frechet " + path("a.npy") + " " + path("nan.npy")), "nan.npy",
      "not finite");
  // A list line with one path.
  {
    std::ofstream list(path("bad.txt"));
    list << zeggs("wav") << "\n";
  }
  expect_one_line_error(casg::test::run_casg("eval --list " + path("bad.txt")), "bad.txt:1",
                        "expected");
  expect_one_line_error(casg::test::run_casg("eval --audio " + zeggs("wav") + " --motion " +
                                             zeggs("bvh") + " --segment 5:2"),
                        "--segment", "START < END");
}

TEST_F(EvalCli, FrechetOfTwoFeatureFiles) {
  const float a[] = {0, 2, 0, 2}, b[] = {3, 9, 3, 9};  // one feature, four samples each
  casg::io::write_npy(path("a.npy"), {4, 1}, a);
  casg::io::write_npy(path("b.npy"), {4, 1}, b);
  const CliRun r = casg::test::run_casg("eval frechet " + path("a.npy") + " " + path("b.npy"));
  ASSERT_EQ(r.status, 0) << r.output;
  // mean 1 vs 6, std sqrt(4/3) vs 3 sqrt(4/3): 25 + (4/3) (3 - 1)^2
  EXPECT_NEAR(std::stod(r.output), 25 + 16.0 / 3, 1e-6);
}

// --boundaries adds the acceleration at window boundaries over elsewhere: near 1 for the
// recording, whose motion knows nothing of 32-frame windows.
TEST_F(EvalCli, BoundariesReportTheAccelerationRatio) {
  const CliRun r =
      casg::test::run_casg("eval --audio " + zeggs("wav") + " --motion " + zeggs("bvh") +
                           " --segment 10:40 --boundaries 32 --json " + path("b.json"));
  ASSERT_EQ(r.status, 0) << r.output;
  const double ratio =
      read_json(path("b.json"))["stats"]["generated"]["boundary_accel_ratio"].get<double>();
  EXPECT_GT(ratio, 0.5);
  EXPECT_LT(ratio, 1.5);
  EXPECT_NE(casg::test::run_casg("eval --audio " + zeggs("wav") + " --motion " + zeggs("bvh") +
                                 " --boundaries 1")
                .status,
            0);
}

// `eval sem` refuses a folder that is not a cache in one line, after the model loads.
TEST_F(EvalCli, SemNeedsACache) {
  ASSERT_EQ(casg::test::run_casg("init --preset casg-small --skeleton " + zeggs("bvh") +
                                 " --seed 1 --out " + path("m"))
                .status,
            0);
  expect_one_line_error(
      casg::test::run_casg("eval sem --model " + path("m") + " --cache " + path("nowhere")),
      "nowhere/index.json", "missing");
}
