// The adversarial term end to end through the binary: train gen --adversarial writes the
// discriminator into the model folder's training state, not into model.safetensors; generate
// runs on that model without the file; the option's bad values are refused naming it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "motion/bvh.hpp"
#include "tests/cli_run.hpp"
#include "tests/train/synthetic_data.hpp"

namespace fs = std::filesystem;
using casg::test::CliRun;
using casg::test::run_casg;

TEST(AdversaryCli, TrainsWritesItsStateApartAndGenerateNeedsNone) {
  const fs::path d =
      fs::temp_directory_path() / ("casg_adversary_cli_" + std::to_string(::getpid()));
  fs::remove_all(d);
  casg::train_fixture::write_synthetic_dataset(d / "data");
  auto p = [&](const char* name) { return (d / name).string(); };
  CliRun r = run_casg("data prepare --data " + p("data") + " --out " + p("cache") +
                      " --val-seconds 0.8 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string common = " --cache " + p("cache") + " --device cpu --batch 4 --quiet";
  r = run_casg("train sem --out " + p("model") + common + " --iterations 2");
  ASSERT_EQ(r.status, 0) << r.output;

  // Bad weights: one line naming the option, nothing trained.
  for (const char* bad : {"-1", "nan", "inf", "abc"}) {
    r = run_casg("train gen --model " + p("model") + common + " --iterations 1 --adversarial " +
                 bad);
    EXPECT_NE(r.status, 0) << bad;
    EXPECT_NE(r.output.find("--adversarial"), std::string::npos) << bad << ": " << r.output;
  }
  r = run_casg("train gen --model " + p("model") + common +
               " --iterations 1 --window 16 --adversarial 0.5");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("--adversarial needs windows of at least 29 frames"), std::string::npos)
      << r.output;
  r = run_casg("train gen --model " + p("model") + common +
               " --iterations 1 --window 32 --head mdn --adversarial 0.5");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("--adversarial needs the regression head"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(d / "model/train_state"));

  r = run_casg("train gen --model " + p("model") + common +
               " --iterations 3 --window 32 --stride 8 --adversarial 0.5 --log " + p("gen.jsonl"));
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path state = d / "model/train_state/discriminator.safetensors";
  EXPECT_TRUE(fs::exists(state));
  std::ifstream log(d / "gen.jsonl");
  const std::string lines((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(lines.find("\"adv_d\""), std::string::npos) << lines;
  EXPECT_NE(lines.find("\"adv_g\""), std::string::npos) << lines;
  std::ifstream weights(d / "model/model.safetensors", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(weights)),
                          std::istreambuf_iterator<char>());
  EXPECT_EQ(bytes.find("discriminator"), std::string::npos);

  // generate neither reads nor needs the training state.
  fs::remove_all(d / "model/train_state");
  r = run_casg("generate --model " + p("model") + " --audio " + p("data/spk1/a.wav") + " --out " +
               p("a.bvh") + " --device cpu");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(casg::motion::read_bvh(d / "a.bvh").frames, 90);
  fs::remove_all(d);
}
