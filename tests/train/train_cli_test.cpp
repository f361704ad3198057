// The training commands end to end through the binary, with the WavLM branch: data prepare
// --wavlm -> train sem -> train gen -> generate, and the errors a user meets on the way.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "motion/bvh.hpp"
#include "tests/cli_run.hpp"
#include "tests/train/synthetic_data.hpp"

namespace fs = std::filesystem;
using casg::test::CliRun;
using casg::test::run_casg;

TEST(TrainCli, WavlmBranchFromPrepareToGenerate) {
  const fs::path d = fs::temp_directory_path() / ("casg_train_cli_" + std::to_string(::getpid()));
  fs::remove_all(d);
  casg::train_fixture::write_synthetic_dataset(d / "data");
  const std::string wavlm = std::string(CASG_TEST_DATA) + "/model/wavlm_base";
  auto p = [&](const char* name) { return (d / name).string(); };

  CliRun r = run_casg("data prepare --data " + p("data") + " --out " + p("cache") + " --val-seconds 0.8 --wavlm " +
                      wavlm + " --device cpu --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(d / "cache/clips/0.wavlm.npy"));
  const std::string common = " --cache " + p("cache") + " --device cpu --iterations 3 --batch 4 --quiet";
  r = run_casg("train sem --out " + p("model") + common);
  ASSERT_EQ(r.status, 0) << r.output;
  // The model took the cache's WavLM branch: 32 wide, hidden state 2 of the 2-layer test model.
  const auto cfg = nlohmann::json::parse(std::ifstream(d / "model/config.json"));
  ASSERT_TRUE(cfg.contains("wavlm") && !cfg["wavlm"].is_null()) << cfg.dump();
  EXPECT_EQ(cfg["wavlm"]["dim"], 32);
  EXPECT_EQ(cfg["wavlm"]["layer"], 2);
  EXPECT_EQ(cfg["wavlm"]["rate"], 800.0);
  r = run_casg("train gen --model " + p("model") + common + " --window 16 --stride 16");
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("generate --model " + p("model") + " --audio " + p("data/spk1/a.wav") + " --out " + p("a.bvh") +
               " --device cpu");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output.find("untrained"), std::string::npos) << r.output;
  EXPECT_EQ(casg::motion::read_bvh(d / "a.bvh").frames, 90);

  // A WavLM-branch model cannot train on a cache without WavLM features.
  r = run_casg("data prepare --data " + p("data") + " --out " + p("plain") + " --val-seconds 0.8 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("train gen --model " + p("model") + " --cache " + p("plain") + " --device cpu --iterations 1 --quiet");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("--wavlm"), std::string::npos) << r.output;
  // A WavLM directory that is not one: one line naming it, no cache left behind.
  r = run_casg("data prepare --data " + p("data") + " --out " + p("bad") + " --wavlm " + p("nowhere") + " --quiet");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("nowhere"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "bad"));
  EXPECT_FALSE(fs::exists(d / "bad.tmp"));
  fs::remove_all(d);
}
