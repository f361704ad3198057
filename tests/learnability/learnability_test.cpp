// The learnability benchmark at CI size (issue 30; docs/EVAL.md "Timing score"): a tiny model
// trained on the committed synthetic set (tests/data/learnability) generates its held-out take,
// and `casg eval` scores it against the recording. The take's strokes start 50 ms after its
// stressed syllables, in a form drawn at random per phrase: a recipe that learns the timing and
// samples a form passes; one that averages the forms away times its strokes but shrinks them,
// and fails the speed ratio. Seeded, so the same on every run; about half a minute on 2 cores.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "io/atomic_file.hpp"
#include "tests/cli_run.hpp"

namespace fs = std::filesystem;
using casg::test::CliRun;
using casg::test::run_casg;

namespace {

// ---- The recipe under test: the main job's (docs/TRAINING.md "Generative heads, measured"). ----
// The token head, generated at the default temperature 0, measures timing +0.60 and speed 0.96x
// here (seeds 2 and 3 of training and generation: +0.66 / 0.89x, +0.30 / 1.01x; at temperature
// 1 much the same). The regression head (no options) measures timing +0.29 and speed 0.38x: the
// speed fails.
const std::string kTrainGenOptions = "--head tokens";  // extra `casg train gen` options
const std::string kGenerateOptions = "";               // extra `casg generate` options
// -----------------------------------------------------------------

// The pass marks (issue 30: "a timing score well above 0 and a speed ratio well above today's").
// The held-out take with its strokes at the right times in other forms (make_synthetic_gestures
// --form-seed 1 to 6: what a model that samples them right could make) scores timing +0.66 to
// +1.00 and speed 0.81x to 1.11x: one take has few phrases, so the forms drawn matter.
// The timing mark sits above chance (the delayed controls' spread on this 10 s take is 0.1 to
// 0.2) and below today's recipe, which times its strokes: a sampling recipe should keep that.
constexpr double kMinTimingMargin = 0.2;  // the recording itself: +1.07
constexpr double kMinSpeedRatio = 0.7, kMaxSpeedRatio = 1.5;

// The budget and the tiny model: a few seconds of training on the CPU backend.
// The SEM is the token head's tokenizer: 60 iterations give it codes worth drawing (at 20 the
// token head measured +0.31 / 0.66x).
const std::string kSemTraining = " --iterations 60 --batch 8";
const std::string kGenTraining = " --iterations 300 --batch 16 --window 64 --val-every 1000";
void make_tiny(nlohmann::json& config) {
  config["generator"]["hidden"] = 64;
  config["audio"]["channels"] = 16;
  config["audio"]["dim"] = 16;
  config["gesture_encoder"]["dim"] = 16;
  config["gesture_encoder"]["hidden"] = 32;
  config["sem"]["codes"] = 16;
  config["sem"]["hidden"] = 16;
  config["sem"]["latent"] = 8;
}

}  // namespace

TEST(Learnability, TinyModelTimesAndSizesTheHeldOutStrokes) {
  ASSERT_TRUE(fs::exists(CASG_BINARY)) << "casg binary not built: " << CASG_BINARY;
  const fs::path d =
      fs::temp_directory_path() / ("casg_learnability_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  const std::string data = std::string(CASG_TEST_DATA) + "/learnability";
  const std::string held = data + "/held_out/synthetic_000";
  auto p = [&](const char* name) { return (d / name).string(); };
  const std::string cpu = " --device cpu --seed 1 --quiet";

  CliRun r = run_casg("data prepare --data " + data + "/train --out " + p("cache") +
                      " --val-seconds 2 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("init --preset casg-small --skeleton " + data + "/train/synthetic_000.bvh --out " +
               p("init"));
  ASSERT_EQ(r.status, 0) << r.output;
  nlohmann::json config = nlohmann::json::parse(casg::io::read_file(p("init/config.json")));
  make_tiny(config);
  std::ofstream(p("tiny.json")) << config.dump(1);
  r = run_casg("train sem --cache " + p("cache") + " --out " + p("model") + " --config " +
               p("tiny.json") + cpu + kSemTraining);
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("train gen --cache " + p("cache") + " --model " + p("model") + cpu + kGenTraining +
               " " + kTrainGenOptions);
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("generate --model " + p("model") + " --audio " + held + ".wav --out " +
               p("gen.bvh") + " --device cpu --seed 1 " + kGenerateOptions);
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("eval --audio " + held + ".wav --motion " + p("gen.bvh") + " --reference " + held +
               ".bvh --json " + p("eval.json"));
  ASSERT_EQ(r.status, 0) << r.output;

  const nlohmann::json j = nlohmann::json::parse(casg::io::read_file(p("eval.json")));
  const double timing = j["timing"]["generated"]["margin"].get<double>();
  const double speed = j["stats"]["generated"]["speed_cm_s"].get<double>() /
                       j["stats"]["reference"]["speed_cm_s"].get<double>();
  std::printf("learnability: timing score %+.3f (recording %+.3f), speed ratio %.3f\n", timing,
              j["timing"]["reference"]["margin"].get<double>(), speed);
  EXPECT_GT(timing, kMinTimingMargin) << "the strokes are not timed by the speech";
  EXPECT_GT(speed, kMinSpeedRatio) << "the strokes shrink: the recipe averages their forms";
  EXPECT_LT(speed, kMaxSpeedRatio) << "the motion moves more than the recording";
  fs::remove_all(d);
}
